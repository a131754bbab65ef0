// 16-bit PNG output: exact values and text attributes back through OpenImageIO, no colour or time
// chunks, the same bytes every time, and nothing left behind by a failed, abandoned or killed write.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <random>

#include "failure.h"
#include "png_writer.h"
#include "test_support.h"

namespace kiln {
namespace {

using test::TempDir;

// Random 16-bit texels with 4 values per texel (RGBA), the extremes included.
std::vector<std::uint16_t> random_texels(int w, int h, unsigned seed) {
  std::mt19937 random(seed);
  std::vector<std::uint16_t> v(std::size_t(w) * h * 4);
  for (std::uint16_t& x : v) x = std::uint16_t(random());
  v[0] = 0;
  v[1] = 65535;
  return v;
}

PngLayout layout_of(int w, int h, int channels) {
  PngLayout l;
  l.width = w;
  l.height = h;
  l.channels = channels;
  l.attributes = {{"kiln:map", "normal"}, {"kiln:space", "tangent"}, {"kiln:inputs", "height=höhe.png xxh3-128:0"}};
  return l;
}

// The PNG's chunk types in file order (PNG §5.3).
std::vector<std::string> chunk_types(const std::string& png) {
  std::vector<std::string> types;
  for (std::size_t at = 8; at + 8 <= png.size();) {
    const auto* p = reinterpret_cast<const unsigned char*>(png.data() + at);
    const std::size_t length = std::size_t(p[0]) << 24 | std::size_t(p[1]) << 16 | std::size_t(p[2]) << 8 | p[3];
    types.push_back(png.substr(at + 4, 4));
    at += 12 + length;
  }
  return types;
}

// Reads a PNG with OpenImageIO as uint16, straight alpha, and its spec.
std::vector<std::uint16_t> read_u16(const std::filesystem::path& path, OIIO::ImageSpec& spec) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // NOTES.md: otherwise RGBA comes back premultiplied
  auto in = OIIO::ImageInput::open(path.string(), &config);
  EXPECT_TRUE(in) << OIIO::geterror();
  if (!in) return {};
  spec = in->spec();
  std::vector<std::uint16_t> v(std::size_t(spec.width) * spec.height * spec.nchannels);
  EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT16, v.data())) << in->geterror();
  return v;
}

TEST(PngWriter, RoundTripsExactValuesAndAttributesThroughOpenImageIO) {
  TempDir dir;
  const int w = 37, h = 23;
  const std::vector<std::uint16_t> rgba = random_texels(w, h, 7);
  for (int channels : {3, 4}) {
    const auto path = dir / ("out" + std::to_string(channels) + ".png");
    PngWriter writer(path, layout_of(w, h, channels));
    // In three bands, RGB taken out of RGBA texels (texel stride 8 bytes).
    const std::size_t row_stride = std::size_t(w) * 8;
    writer.write_rows(0, 10, rgba.data(), 8, row_stride);
    writer.write_rows(10, 1, rgba.data() + 10 * w * 4, 8, row_stride);
    writer.write_rows(11, 12, rgba.data() + 11 * w * 4, 8, row_stride);
    const std::uint64_t size = writer.finish();
    EXPECT_EQ(size, std::filesystem::file_size(path));

    OIIO::ImageSpec spec;
    const std::vector<std::uint16_t> back = read_u16(path, spec);
    ASSERT_EQ(spec.width, w);
    ASSERT_EQ(spec.height, h);
    ASSERT_EQ(spec.nchannels, channels);
    EXPECT_EQ(spec.format, OIIO::TypeDesc::UINT16);
    for (std::size_t t = 0; t < std::size_t(w) * h; ++t)
      for (int c = 0; c < channels; ++c) ASSERT_EQ(back[t * channels + c], rgba[t * 4 + c]) << t << " " << c;
    EXPECT_EQ(spec.get_string_attribute("kiln:map"), "normal");
    EXPECT_EQ(spec.get_string_attribute("kiln:space"), "tangent");
    EXPECT_EQ(spec.get_string_attribute("kiln:inputs"), "height=höhe.png xxh3-128:0");  // iTXt, UTF-8

    // Data, not colour: no gAMA, cHRM, sRGB, iCCP or cICP; no tIME. Text before the image data.
    const std::vector<std::string> types = chunk_types(test::read_file(path));
    const std::vector<std::string> expected = {"IHDR", "tEXt", "tEXt", "iTXt", "IDAT"};
    ASSERT_GE(types.size(), expected.size() + 1);
    EXPECT_EQ(std::vector<std::string>(types.begin(), types.begin() + 5), expected);
    EXPECT_EQ(types.back(), "IEND");
    for (const std::string& t : types) EXPECT_TRUE(t == "IHDR" || t == "tEXt" || t == "iTXt" || t == "IDAT" || t == "IEND") << t;
  }
}

TEST(PngWriter, SameTexelsGiveTheSameBytesInMemoryAndInTheFile) {
  TempDir dir;
  const int w = 64, h = 48;
  const std::vector<std::uint16_t> rgba = random_texels(w, h, 3);
  const PngLayout layout = layout_of(w, h, 3);
  const std::vector<std::uint8_t> a = encode_png16(layout, rgba.data(), 8, std::size_t(w) * 8);
  const std::vector<std::uint8_t> b = encode_png16(layout, rgba.data(), 8, std::size_t(w) * 8);
  EXPECT_EQ(a, b);
  PngWriter writer(dir / "out.png", layout);
  for (int y = 0; y < h; y += 16) writer.write_rows(y, 16, rgba.data() + std::size_t(y) * w * 4, 8, std::size_t(w) * 8);
  writer.finish();
  const std::string file = test::read_file(dir / "out.png");
  EXPECT_EQ(std::vector<std::uint8_t>(file.begin(), file.end()), a);
  // Packed RGB input (stride 6) gives the same file as RGB taken from RGBA.
  std::vector<std::uint16_t> rgb;
  for (std::size_t t = 0; t < std::size_t(w) * h; ++t) rgb.insert(rgb.end(), &rgba[t * 4], &rgba[t * 4] + 3);
  EXPECT_EQ(encode_png16(layout, rgb.data(), 6, std::size_t(w) * 6), a);
  // Every filter and level decodes to the same texels.
  for (PngFilter f : {PngFilter::none, PngFilter::up, PngFilter::average, PngFilter::paeth, PngFilter::adaptive}) {
    PngLayout l = layout;
    l.filter = f;
    l.compression_level = 6;
    const std::vector<std::uint8_t> bytes = encode_png16(l, rgb.data(), 6, std::size_t(w) * 6);
    std::ofstream(dir / "f.png", std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    OIIO::ImageSpec spec;
    EXPECT_EQ(read_u16(dir / "f.png", spec), rgb) << to_string(f);
  }
}

TEST(PngWriter, AbandonedOrRefusedWritesLeaveNoFile) {
  TempDir dir;
  const std::vector<std::uint16_t> rgba = random_texels(16, 16, 1);
  {
    PngWriter writer(dir / "abandoned.png", layout_of(16, 16, 3));
    writer.write_rows(0, 8, rgba.data(), 8, 16 * 8);
  }  // no finish()
  {
    PngWriter writer(dir / "unordered.png", layout_of(16, 16, 3));
    writer.write_rows(0, 8, rgba.data(), 8, 16 * 8);
    EXPECT_THROW(writer.write_rows(9, 2, rgba.data(), 8, 16 * 8), Failure);
    EXPECT_THROW(writer.finish(), Failure);  // rows missing
  }
  PngLayout five = layout_of(16, 16, 5);
  EXPECT_THROW(PngWriter(dir / "five.png", five), Failure);
  PngLayout key = layout_of(16, 16, 3);
  key.attributes.push_back({" bad key", "x"});
  EXPECT_THROW(PngWriter(dir / "key.png", key), Failure);
  try {
    PngWriter(dir / "missing" / "out.png", layout_of(16, 16, 3));
    ADD_FAILURE() << "a missing folder was accepted";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().code, ErrorCode::output);
  }
  EXPECT_TRUE(dir.entries().empty()) << dir.entries().front();
}

// A write that fails inside libpng's output callback (here: the file size limit, as a full disk would)
// reports the output error, and the older file under that name is untouched.
TEST(PngWriter, AFailedWriteKeepsTheOlderFile) {
  TempDir dir;
  std::ofstream(dir / "out.png") << "older";
  const int w = 1200, h = 1200;  // random texels: ~8 MiB that do not compress, past the 4 MiB write size
  const std::vector<std::uint16_t> rgba = random_texels(w, h, 5);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  auto* old_handler = signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 1 << 20;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  std::optional<Error> error;
  try {
    PngWriter writer(dir / "out.png", layout_of(w, h, 3));
    writer.write_rows(0, h, rgba.data(), 8, std::size_t(w) * 8);
    writer.finish();
  } catch (const Failure& f) {
    error = f.error();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  signal(SIGXFSZ, old_handler);
  ASSERT_TRUE(error);
  EXPECT_EQ(error->code, ErrorCode::output) << error->describe();
  EXPECT_EQ(test::read_file(dir / "out.png"), "older");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.png"});
}

TEST(PngWriter, AKilledWriteLeavesNoFile) {
  TempDir dir;
  const std::vector<std::uint16_t> rgba = random_texels(256, 256, 2);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    PngWriter writer(dir / "killed.png", layout_of(256, 256, 3));
    writer.write_rows(0, 200, rgba.data(), 8, 256 * 8);
    raise(SIGKILL);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_TRUE(dir.entries().empty());
}

}  // namespace
}  // namespace kiln
