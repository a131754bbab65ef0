// Unit tests of the small parts: histogram statistics, hashes, errors, output files, the plan.
#include <gtest/gtest.h>

#include "failure.h"
#include "hash.h"
#include "height_normal.h"
#include "output_file.h"
#include "plan.h"
#include "test_support.h"

namespace kiln {
namespace {

TEST(AngleHistogram, MeanMaxAndP99) {
  AngleHistogram h;
  // 1000 angles: 990 of 0.01 and 10 of 0.5 -> p99 = 0.01 (990 = 99%), max 0.5.
  for (int i = 0; i < 990; ++i) h.add(0.01f);
  for (int i = 0; i < 10; ++i) h.add(0.5f);
  AngleStats s = h.stats();
  EXPECT_EQ(s.count, 1000u);
  EXPECT_NEAR(s.p99_deg, 0.01, 1e-5);
  EXPECT_FLOAT_EQ(float(s.max_deg), 0.5f);
  EXPECT_NEAR(s.mean_deg, (990 * 0.01 + 10 * 0.5) / 1000, 1e-6);
  // One more large value pushes p99 up to the large values.
  for (int i = 0; i < 2; ++i) h.add(0.5f);
  EXPECT_NEAR(h.stats().p99_deg, 0.5, 1e-3);
}

TEST(AngleHistogram, HalfBitsAndMerge) {
  AngleHistogram a, b;
  a.add_half_bits(0x3c00);  // 1.0
  b.add_half_bits(0x4000);  // 2.0
  b.add_half_bits(0x8000);  // -0 counts as 0
  a.merge(b);
  AngleStats s = a.stats();
  EXPECT_EQ(s.count, 3u);
  EXPECT_DOUBLE_EQ(s.max_deg, 2.0);
  EXPECT_DOUBLE_EQ(s.mean_deg, 1.0);
  EXPECT_DOUBLE_EQ(s.p99_deg, 2.0);
}

TEST(Hash, FileAndBytesAgreeAndDiffer) {
  test::TempDir dir;
  const std::string text = "kiln height bytes";
  ASSERT_TRUE(write_file_atomically(dir / "a.bin", text));
  const std::string h = hash_file(dir / "a.bin");
  EXPECT_EQ(h, hash_bytes(text.data(), text.size()));
  EXPECT_EQ(h.rfind("xxh3-128:", 0), 0u);
  EXPECT_EQ(h.size(), 9u + 32u);
  EXPECT_NE(h, hash_bytes(text.data(), text.size() - 1));
}

TEST(ErrorDescribe, NamesTheFileFirst) {
  Error e{ErrorCode::input, "rock_h.png", "does not exist; check the path"};
  EXPECT_EQ(e.describe(), "rock_h.png: does not exist; check the path");
  e.file.clear();
  EXPECT_EQ(e.describe(), "does not exist; check the path");
}

TEST(OutputFile, InvisibleUntilCommitted) {
  test::TempDir dir;
  {
    OutputFile f(dir / "out.exr");
    f.write_at(0, "abc", 3);
    EXPECT_TRUE(dir.entries().empty());  // O_TMPFILE: no name at all until commit
    f.commit();
  }
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.exr"});
  EXPECT_EQ(test::read_file(dir / "out.exr"), "abc");
}

TEST(OutputFile, DiscardedWithoutCommitAndOldFileKept) {
  test::TempDir dir;
  ASSERT_TRUE(write_file_atomically(dir / "out.exr", "old"));
  {
    OutputFile f(dir / "out.exr");
    f.write_at(0, "new data", 8);
  }  // not committed: e.g. the bake failed
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.exr"});
  EXPECT_EQ(test::read_file(dir / "out.exr"), "old");
}

TEST(OutputFile, MissingFolderIsAnOutputError) {
  test::TempDir dir;
  try {
    OutputFile f(dir / "missing" / "out.exr");
    FAIL() << "expected a failure";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().code, ErrorCode::output);
    EXPECT_NE(f.error().message.find("does not exist"), std::string::npos);
  }
}

TEST(Plan, UnitQuadRunsNoMeshTangentOrRasterStage) {
  BakeRequest r;
  r.height_path = "h.png";
  r.normal_ts_path = "n.exr";
  for (const PlannedStage& s : plan_bake(r)) {
    if (s.name == "mesh" || s.name == "tangents" || s.name == "uv_raster") {
      EXPECT_FALSE(s.run) << s.name;
      EXPECT_FALSE(s.reason.empty()) << s.name;
    }
    if (s.name == "height_normal") {
      EXPECT_TRUE(s.run);
    }
  }
}

}  // namespace
}  // namespace kiln
