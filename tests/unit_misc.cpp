// Unit tests of the small parts: histogram statistics, half conversion, hashes, errors, output files,
// the EXR writer, the plan.
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfIntAttribute.h>
#include <ImfStringAttribute.h>
#include <Imath/half.h>
#include <gtest/gtest.h>

#include <bit>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "exr_writer.h"
#include "failure.h"
#include "half_bits.h"
#include "hash.h"
#include "height_normal.h"
#include "kiln/kiln.h"
#include "output_file.h"
#include "plan.h"
#include "shaders.h"
#include "solid_layout.h"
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
  // Every value again through the forms that convert eight or four at a time: dense (with a tail that is
  // not a multiple of eight), and texels of four channels at a stride of seven floats.
  values.resize(values.size() - values.size() % 8 - 3);  // a tail of five after the runs of eight
  std::vector<std::uint16_t> dense(values.size());
  half_bits(values.data(), 1, 1, values.size(), dense.data());
  const std::size_t count = values.size() / 7;
  std::vector<std::uint16_t> four(4 * count);
  half_bits(values.data(), 7, 4, count, four.data());
  wrong = 0;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (dense[i] != Imath::half(values[i]).bits() && ++wrong <= 5) ADD_FAILURE() << "dense " << values[i];
  for (std::size_t i = 0; i < count; ++i)
    for (std::size_t c = 0; c < 4; ++c)
      if (four[4 * i + c] != Imath::half(values[7 * i + c]).bits() && ++wrong <= 5) ADD_FAILURE() << "four " << values[7 * i + c];
  EXPECT_EQ(wrong, 0);
}

// One module a built-in pattern, atlas and volume, each smaller than one holding every pattern would be
// (the turbulence atlas module has noise's code, the ramp's has none of it); none for user patterns.
TEST(SolidShaders, OneModuleAPattern) {
  for (bool volume : {false, true}) {
    for (int pattern = KILN_PATTERN_NOISE; pattern <= KILN_PATTERN_RAMP; ++pattern)
      EXPECT_FALSE(solid_shader_code(volume, pattern).empty()) << volume << " " << pattern;
    EXPECT_TRUE(solid_shader_code(volume, KILN_PATTERN_USER).empty());
    EXPECT_TRUE(solid_shader_code(volume, -1).empty());
    EXPECT_LT(solid_shader_code(volume, KILN_PATTERN_RAMP).size(), solid_shader_code(volume, KILN_PATTERN_TURBULENCE).size());
    EXPECT_NE(solid_shader_code(volume, KILN_PATTERN_RINGS).data(), solid_shader_code(volume, KILN_PATTERN_STRIPES).data());
  }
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

// An EXR written in uneven bands from interleaved float texels with a spare float each (the maps'
// layout), read back with OpenEXR: every value, the channel names and the attributes, for the core
// library's uncompressed path, its zip and zips chunks compressed by libdeflate (in one batch and in a
// batch a chunk; a 1-texel-wide image's chunks are too small to compress and are stored raw), and the
// OutputFile's compressed path (piz), in float and half.
TEST(ExrWriter, EveryValueAndAttributeReadsBack) {
  test::TempDir dir;
  const std::vector<std::string> channels = {"R", "G", "B", "A"};  // the file sorts them: A B G R
  const std::size_t stride = channels.size() + 1;
  struct Case {
    int w, h;
    std::size_t batch_bytes;
  };
  const Case sizes[] = {{37, 23, std::size_t(4) << 20}, {37, 40, 1}, {1, 5, 1}};
  const Compression compressions[] = {Compression::none, Compression::zip, Compression::zips, Compression::piz};
  std::uint64_t uncompressed_bytes[2] = {0, 0};  // of the size's none file, float and half
  for (std::size_t k = 0; k < std::size(sizes) * std::size(compressions); ++k) {
    const Case size = sizes[k / std::size(compressions)];
    const Compression compression = compressions[k % std::size(compressions)];
    const int w = size.w, h = size.h;
    std::vector<float> texels(std::size_t(w) * h * stride);
    for (std::size_t i = 0; i < texels.size(); ++i)
      texels[i] = float(int(i % 4099) - 2000) * 0.37f + 0.001f * float(i % 7);
    for (PixelFormat format : {PixelFormat::float32, PixelFormat::half}) {
      SCOPED_TRACE(std::string(exr_compression_name(compression)) + (format == PixelFormat::half ? " half " : " float ") +
                   std::to_string(w) + "x" + std::to_string(h) + " batches of " + std::to_string(size.batch_bytes));
      const std::filesystem::path path = dir / "t.exr";
      ExrLayout layout;
      layout.width = w;
      layout.height = h;
      layout.channels = channels;
      layout.format = format;
      layout.compression = compression;
      layout.zip_batch_bytes = size.batch_bytes;
      layout.attributes = {{ExrAttribute::Kind::string, "kiln:map", "test", 0.0f, 0},
                           {ExrAttribute::Kind::int32, "kiln:samples", {}, 0.0f, 9},
                           {ExrAttribute::Kind::float32, "kiln:scale", {}, 0.25f, 0}};
      {
        ExrWriter writer(path, layout);
        const std::size_t row = std::size_t(w) * stride;
        int y = 0;
        for (int band : {1, 7, 2, 13, 17}) {
          band = std::min(band, h - y);
          if (band == 0) break;
          writer.write_float_rows(y, band, texels.data() + std::size_t(y) * row, stride * 4, row * 4);
          y += band;
        }
        ASSERT_EQ(y, h);
        const std::uint64_t bytes = writer.finish();
        EXPECT_EQ(bytes, std::filesystem::file_size(path));
        // A zips chunk of one texel (8 or 16 bytes) does not compress: stored raw, it is as large as an
        // uncompressed one (one line a chunk too), and so is the header.
        if (compression == Compression::none) uncompressed_bytes[format == PixelFormat::half] = bytes;
        if (w == 1 && compression == Compression::zips) {
          EXPECT_EQ(bytes, uncompressed_bytes[format == PixelFormat::half]);
        }
        if (compression == Compression::none) {  // the values, a line's y and size, the offset table, the header
          EXPECT_GT(bytes, std::uint64_t(w) * h * channels.size() * (format == PixelFormat::half ? 2 : 4) + 16u * h);
        }
      }
      Imf::InputFile in(path.c_str());
      const Imf::Header& header = in.header();
      const Imf::Compression want = compression == Compression::none   ? Imf::NO_COMPRESSION
                                    : compression == Compression::zip  ? Imf::ZIP_COMPRESSION
                                    : compression == Compression::zips ? Imf::ZIPS_COMPRESSION
                                                                       : Imf::PIZ_COMPRESSION;
      EXPECT_EQ(header.compression(), want);
      std::vector<std::string> names;
      for (auto c = header.channels().begin(); c != header.channels().end(); ++c) {
        names.push_back(c.name());
        EXPECT_EQ(c.channel().type, format == PixelFormat::half ? Imf::HALF : Imf::FLOAT);
      }
      EXPECT_EQ(names, (std::vector<std::string>{"A", "B", "G", "R"}));
      ASSERT_NE(header.findTypedAttribute<Imf::StringAttribute>("kiln:map"), nullptr);
      EXPECT_EQ(header.typedAttribute<Imf::StringAttribute>("kiln:map").value(), "test");
      EXPECT_EQ(header.typedAttribute<Imf::IntAttribute>("kiln:samples").value(), 9);
      EXPECT_EQ(header.typedAttribute<Imf::FloatAttribute>("kiln:scale").value(), 0.25f);
      const Imath::Box2i window = header.dataWindow();
      EXPECT_EQ(window.max.x - window.min.x + 1, w);
      EXPECT_EQ(window.max.y - window.min.y + 1, h);
      std::vector<float> back(std::size_t(w) * h * channels.size());
      Imf::FrameBuffer frame;
      for (std::size_t c = 0; c < channels.size(); ++c)
        frame.insert(channels[c], Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(back.data() + c), channels.size() * 4,
                                             std::size_t(w) * channels.size() * 4));
      in.setFrameBuffer(frame);
      in.readPixels(0, h - 1);
      std::size_t wrong = 0;
      for (std::size_t t = 0; t < std::size_t(w) * h; ++t)
        for (std::size_t c = 0; c < channels.size(); ++c) {
          const float v = texels[t * stride + c];
          const float expected = format == PixelFormat::half ? float(Imath::half(v)) : v;
          wrong += std::memcmp(&back[t * channels.size() + c], &expected, 4) != 0;
        }
      EXPECT_EQ(wrong, 0u);
    }
  }
}

// Rows out of order, a file finished early or abandoned: an error, and no file.
TEST(ExrWriter, MisuseFailsAndLeavesNoFile) {
  test::TempDir dir;
  for (Compression compression : {Compression::none, Compression::zip, Compression::piz}) {
    ExrLayout layout;
    layout.width = 4;
    layout.height = 3;
    layout.channels = {"Y"};
    layout.format = PixelFormat::float32;
    layout.compression = compression;
    const std::vector<float> row(4, 1.0f);
    {
      ExrWriter writer(dir / "t.exr", layout);
      EXPECT_THROW(writer.write_rows(1, 1, row.data(), 4, 16), Failure);
      writer.write_rows(0, 1, row.data(), 4, 16);
      EXPECT_THROW(writer.finish(), Failure);
    }
    {
      ExrWriter writer(dir / "t.exr", layout);
      writer.write_rows(0, 1, row.data(), 4, 16);
    }  // abandoned
    EXPECT_TRUE(dir.entries().empty());
  }
}

// The loader's driver choice: left to the user whenever one of its variables is set; otherwise Mesa's
// render-node drivers are skipped exactly on machines without a render node, and lavapipe never is.
TEST(VulkanDrivers, SkippedOnlyWithoutRenderNodesAndNoChoiceMade) {
  const char* variables[] = {"VK_ICD_FILENAMES", "VK_DRIVER_FILES", "VK_ADD_DRIVER_FILES", "VK_LOADER_DRIVERS_SELECT",
                             "VK_LOADER_DRIVERS_DISABLE"};
  std::vector<std::optional<std::string>> saved;
  for (const char* v : variables) {
    const char* value = std::getenv(v);
    saved.push_back(value ? std::optional<std::string>(value) : std::nullopt);
    ::unsetenv(v);
  }
  for (const char* v : variables) {
    ::setenv(v, "chosen", 1);
    EXPECT_FALSE(skip_vulkan_drivers_without_devices()) << v;
    EXPECT_EQ(std::string(std::getenv(v)), "chosen") << v;
    ::unsetenv(v);
  }
  bool render_node = false;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/dri", ec))
    render_node |= e.path().filename().string().starts_with("renderD");
  EXPECT_EQ(skip_vulkan_drivers_without_devices(), !render_node);
  const char* disabled = std::getenv("VK_LOADER_DRIVERS_DISABLE");
  if (render_node) {
    EXPECT_EQ(disabled, nullptr);
  } else {
    ASSERT_NE(disabled, nullptr);
    const std::string globs = disabled;
    EXPECT_NE(globs.find("intel_icd.*"), std::string::npos);
    EXPECT_NE(globs.find("radeon_icd.*"), std::string::npos);
    EXPECT_EQ(globs.find("lvp"), std::string::npos);
    EXPECT_EQ(globs.find("nvidia"), std::string::npos);
  }
  for (std::size_t i = 0; i < saved.size(); ++i) {
    if (saved[i]) ::setenv(variables[i], saved[i]->c_str(), 1);
    else ::unsetenv(variables[i]);
  }
}

// A ScopedCommit holds its files' renames: none is in place until commit(), all are after it, in order;
// a scope left without commit() removes them and leaves the older files.
TEST(ScopedCommit, AllOrNothing) {
  test::TempDir dir;
  ASSERT_TRUE(write_file_atomically(dir / "a.exr", "old a"));
  ASSERT_TRUE(write_file_atomically(dir / "b.exr", "old b"));
  {
    ScopedCommit scope;
    EXPECT_TRUE(ScopedCommit::active());
    for (const char* name : {"a.exr", "b.exr"}) {
      OutputFile f(dir / name);
      f.write_at(0, "new", 3);
      f.commit();
      EXPECT_EQ(f.size(), 3u);
    }
    EXPECT_EQ(test::read_file(dir / "a.exr"), "old a");  // finished, not in place
    EXPECT_EQ(test::read_file(dir / "b.exr"), "old b");
    EXPECT_EQ(dir.entries().size(), 2u);  // finished files have no name until the scope commits
  }  // a failure: no commit()
  EXPECT_FALSE(ScopedCommit::active());
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.exr", "b.exr"}));
  EXPECT_EQ(test::read_file(dir / "a.exr"), "old a");
  EXPECT_EQ(test::read_file(dir / "b.exr"), "old b");
  {
    ScopedCommit scope;
    for (const char* name : {"a.exr", "c.exr"}) {
      OutputFile f(dir / name);
      f.write_at(0, name, 5);
      f.commit();
    }
    scope.commit();
    EXPECT_FALSE(ScopedCommit::active());
  }
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.exr", "b.exr", "c.exr"}));
  EXPECT_EQ(test::read_file(dir / "a.exr"), "a.exr");
  EXPECT_EQ(test::read_file(dir / "c.exr"), "c.exr");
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
