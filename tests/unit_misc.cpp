// Unit tests of the small parts: histogram statistics, half conversion, hashes, errors, output files,
// the plan.
#include <Imath/half.h>
#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <vector>

#include "failure.h"
#include "half_bits.h"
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

// half_bits (F16C where the CPU has it) gives Imath::half's bits for every finite float in range: normal
// and subnormal halves, exact ties (round to even), overflow to infinity, signed zeros; one float in
// 2^12 of the whole 32-bit range, plus every float within 2 ulps of each half and of each midpoint.
TEST(HalfBits, MatchImathOnEveryKindOfValue) {
  std::vector<float> values = {0.0f, -0.0f, 65504.0f, 65519.99f, 65520.0f, 1e30f, -1e30f, 5.96e-8f, 2.98e-8f, 6.1e-5f};
  for (std::uint64_t bits = 0; bits < (std::uint64_t(1) << 32); bits += 4096) {
    const float f = std::bit_cast<float>(std::uint32_t(bits));
    if (std::isfinite(f)) values.push_back(f);
  }
  for (std::uint32_t h = 0; h < 0x7c00; ++h) {
    Imath::half a;
    a.setBits(std::uint16_t(h));
    Imath::half b;
    b.setBits(std::uint16_t(h + 1));
    const float mid = 0.5f * (float(a) + float(b));  // exact: a tie between two halves
    for (float v : {float(a), mid})
      for (int d = -2; d <= 2; ++d) {
        const float f = std::bit_cast<float>(std::uint32_t(std::int64_t(std::bit_cast<std::uint32_t>(v)) + d));
        if (!std::isfinite(f)) continue;  // past the largest half's midpoint with infinity
        values.push_back(f);
        values.push_back(-f);
      }
  }
  int wrong = 0;
  for (float f : values)
    if (half_bits(f) != Imath::half(f).bits() && ++wrong <= 5)
      ADD_FAILURE() << "half_bits(" << f << ") = " << half_bits(f) << ", Imath " << Imath::half(f).bits();
  EXPECT_EQ(wrong, 0);
  // The strided form: channels of texels.
  const float texels[] = {1.0f, 0.5f, 0.333333f, 9.0f, -2.0f, 1e-6f, 65504.0f, 9.0f};
  std::uint16_t out[6];
  half_bits(texels, 4, 3, 2, out);
  for (int i = 0; i < 2; ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(out[3 * i + c], Imath::half(texels[4 * i + c]).bits()) << i << " " << c;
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
