// Native EXR and PNG reading (src/image_read.h) against OpenImageIO, which read both for kiln before:
// the same channels, in the same order, the same pixel type, the same floats bit for bit (integers
// under kiln's rule, v / 255 and v / 65535 in float), the same attributes; broken files refused with
// the same kinds of message; other formats through the OpenImageIO module.
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIntAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <ImfTiledOutputFile.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <cstring>
#include <fstream>
#include <random>

#include "failure.h"
#include "height_map.h"
#include "image_read.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;
using kiln::test::TempDir;

// --- Files written with the codec libraries directly -----------------------------------------------

struct RawPng {
  int width = 13, height = 7, depth = 8, color = PNG_COLOR_TYPE_GRAY;
  bool interlaced = false;
  int palette_size = 0;           // palette images: entries (random colours)
  int palette_alpha = 0;          // palette images: tRNS entries
  bool indices_past_palette = false;  // palette images: libpng's writer lets indices >= palette_size through
  bool flat = false;                  // every pixel 0 (else random)
  bool color_key = false;         // grey / RGB: a tRNS colour key
  std::vector<std::pair<std::string, std::string>> texts;  // tEXt
  std::vector<std::pair<std::string, std::string>> itexts; // iTXt
  std::vector<std::pair<std::string, std::string>> ztexts; // zTXt
};

int png_channels(int color) {
  switch (color) {
    case PNG_COLOR_TYPE_GRAY_ALPHA: return 2;
    case PNG_COLOR_TYPE_RGB: return 3;
    case PNG_COLOR_TYPE_RGB_ALPHA: return 4;
    default: return 1;
  }
}

// Plain pointers only: libpng's longjmp must skip no C++ destructor.
struct PngParts {
  const RawPng* p;
  png_bytep* rows;
  png_color* palette;
  int palette_size;
  png_byte* alpha;
  int alpha_size;
  png_color_16* key;
  png_text* texts;
  int text_count;
};

bool write_png_parts(std::FILE* file, const PngParts& parts) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  const RawPng& p = *parts.p;
  png_init_io(png, file);
  if (p.indices_past_palette) png_set_check_for_invalid_index(png, 0);
  png_set_IHDR(png, info, png_uint_32(p.width), png_uint_32(p.height), p.depth, p.color,
               p.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (parts.palette_size) png_set_PLTE(png, info, parts.palette, parts.palette_size);
  if (parts.alpha_size) png_set_tRNS(png, info, parts.alpha, parts.alpha_size, nullptr);
  if (parts.key) png_set_tRNS(png, info, nullptr, 0, parts.key);
  if (parts.text_count) png_set_text(png, info, parts.texts, parts.text_count);
  png_write_info(png, info);
  png_write_image(png, parts.rows);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return true;
}

void write_raw_png(const fs::path& path, const RawPng& p, unsigned seed) {
  std::mt19937 rng(seed);
  const std::size_t row_bytes = (std::size_t(p.width) * png_channels(p.color) * p.depth + 7) / 8;
  std::vector<unsigned char> pixels(row_bytes * std::size_t(p.height));
  for (unsigned char& b : pixels) b = p.flat ? 0 : static_cast<unsigned char>(rng());
  if (p.color == PNG_COLOR_TYPE_PALETTE && p.depth == 8)
    for (unsigned char& b : pixels) b = static_cast<unsigned char>(b % p.palette_size);
  std::vector<png_bytep> rows(std::size_t(p.height));
  for (int j = 0; j < p.height; ++j) rows[std::size_t(j)] = pixels.data() + std::size_t(j) * row_bytes;
  std::vector<png_color> palette(std::size_t(p.palette_size));
  for (png_color& c : palette) c = {png_byte(rng()), png_byte(rng()), png_byte(rng())};
  std::vector<png_byte> alpha(std::size_t(p.palette_alpha));
  for (png_byte& a : alpha) a = png_byte(rng());
  std::vector<png_text> texts;
  auto add = [&](const std::vector<std::pair<std::string, std::string>>& list, int compression) {
    for (const auto& [k, v] : list) {
      png_text t{};
      t.compression = compression;
      t.key = const_cast<char*>(k.c_str());
      t.text = const_cast<char*>(v.c_str());
      t.text_length = v.size();
      texts.push_back(t);
    }
  };
  add(p.texts, PNG_TEXT_COMPRESSION_NONE);
  add(p.itexts, PNG_ITXT_COMPRESSION_NONE);
  add(p.ztexts, PNG_TEXT_COMPRESSION_zTXt);

  std::FILE* file = std::fopen(path.c_str(), "wb");
  ASSERT_TRUE(file);
  png_color_16 key{};
  key.gray = key.red = key.green = key.blue = png_uint_16(p.depth == 16 ? 0x1234 : (1 << std::min(p.depth, 8)) / 2);
  const PngParts parts{&p, rows.data(), palette.data(), int(palette.size()), alpha.data(), int(alpha.size()),
                       p.color_key ? &key : nullptr, texts.data(), int(texts.size())};
  const bool ok = write_png_parts(file, parts);
  std::fclose(file);
  EXPECT_TRUE(ok) << "libpng could not write " << path;
}

struct RawExr {
  std::vector<std::pair<std::string, Imf::PixelType>> channels;
  bool tiled = false;
  bool mipmapped = false;
  Imath::Box2i window{Imath::V2i(0, 0), Imath::V2i(20, 10)};
  Imf::Compression compression = Imf::ZIP_COMPRESSION;
  std::vector<kiln::ImageAttribute> attributes;
};

// Random texels of each channel's type for a `w` x `h` level; one buffer per channel.
std::vector<std::vector<char>> random_planes(const RawExr& e, int w, int h, std::mt19937& rng) {
  std::vector<std::vector<char>> planes;
  std::uniform_real_distribution<float> value(-3.0f, 3.0f);
  for (const auto& [name, type] : e.channels) {
    const std::size_t bytes = type == Imf::HALF ? 2 : 4;
    std::vector<char> plane(std::size_t(w) * std::size_t(h) * bytes);
    for (std::size_t k = 0; k < std::size_t(w) * std::size_t(h); ++k) {
      if (type == Imf::HALF) {
        const half v(value(rng));
        std::memcpy(&plane[k * 2], &v, 2);
      } else if (type == Imf::FLOAT) {
        const float v = value(rng);
        std::memcpy(&plane[k * 4], &v, 4);
      } else {
        const std::uint32_t v = std::uint32_t(rng());
        std::memcpy(&plane[k * 4], &v, 4);
      }
    }
    planes.push_back(std::move(plane));
  }
  return planes;
}

Imf::FrameBuffer frame_of(const RawExr& e, std::vector<std::vector<char>>& planes, const Imath::Box2i& window) {
  Imf::FrameBuffer frame;
  for (std::size_t c = 0; c < e.channels.size(); ++c) {
    const Imf::PixelType type = e.channels[c].second;
    const std::size_t bytes = type == Imf::HALF ? 2 : 4;
    frame.insert(e.channels[c].first,
                 Imf::Slice::Make(type, planes[c].data(), window, bytes, bytes * std::size_t(window.size().x + 1)));
  }
  return frame;
}

void write_raw_exr(const fs::path& path, const RawExr& e, unsigned seed) {
  std::mt19937 rng(seed);
  Imf::Header header(e.window, e.window);
  header.compression() = e.compression;
  for (const auto& [name, type] : e.channels) header.channels().insert(name, Imf::Channel(type));
  for (const kiln::ImageAttribute& a : e.attributes) {
    if (a.kind == kiln::ImageAttribute::Kind::string) header.insert(a.name, Imf::StringAttribute(a.text));
    if (a.kind == kiln::ImageAttribute::Kind::float32) header.insert(a.name, Imf::FloatAttribute(a.number));
    if (a.kind == kiln::ImageAttribute::Kind::int32) header.insert(a.name, Imf::IntAttribute(a.integer));
  }
  if (!e.tiled) {
    Imf::OutputFile out(path.c_str(), header);
    auto planes = random_planes(e, e.window.size().x + 1, e.window.size().y + 1, rng);
    out.setFrameBuffer(frame_of(e, planes, e.window));
    out.writePixels(e.window.size().y + 1);
    return;
  }
  header.setTileDescription(Imf::TileDescription(8, 4, e.mipmapped ? Imf::MIPMAP_LEVELS : Imf::ONE_LEVEL));
  Imf::TiledOutputFile out(path.c_str(), header);
  for (int level = 0; level < out.numLevels(); ++level) {
    const Imath::Box2i window = out.dataWindowForLevel(level);
    auto planes = random_planes(e, window.size().x + 1, window.size().y + 1, rng);
    out.setFrameBuffer(frame_of(e, planes, window));
    out.writeTiles(0, out.numXTiles(level) - 1, 0, out.numYTiles(level) - 1, level);
  }
}

// --- The comparison ------------------------------------------------------------------------------

std::vector<float> read_all(kiln::ImageReader& in) {
  const kiln::ImageHeader& h = in.header();
  std::vector<float> v(std::size_t(h.width) * std::size_t(h.height) * h.channels.size());
  in.read_rows(0, h.height, 0, int(h.channels.size()), v.data());
  return v;
}

// What OpenImageIO gives kiln: the file as data, uint8 / uint16 divided by kiln, the rest as float.
struct OiioView {
  std::vector<std::string> channels;
  std::string pixel_type;
  int width = 0, height = 0;
  std::vector<float> texels;
  OIIO::ImageSpec spec;
};

OiioView read_with_oiio(const fs::path& path) {
  OiioView v;
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path.string(), &config);
  EXPECT_TRUE(in) << OIIO::geterror();
  if (!in) return v;
  v.spec = in->spec();
  const OIIO::ImageSpec& s = v.spec;
  v.channels = s.channelnames;
  v.pixel_type = s.format.c_str();
  v.width = s.width;
  v.height = s.height;
  const std::size_t count = std::size_t(s.width) * std::size_t(s.height) * std::size_t(s.nchannels);
  v.texels.resize(count);
  const bool exact = s.channelformats.empty() && (s.format == OIIO::TypeDesc::UINT8 || s.format == OIIO::TypeDesc::UINT16);
  if (exact && s.format == OIIO::TypeDesc::UINT8) {
    std::vector<std::uint8_t> raw(count);
    EXPECT_TRUE(in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::UINT8, raw.data())) << in->geterror();
    for (std::size_t k = 0; k < count; ++k) v.texels[k] = float(raw[k]) / 255.0f;
  } else if (exact) {
    std::vector<std::uint16_t> raw(count);
    EXPECT_TRUE(in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::UINT16, raw.data())) << in->geterror();
    for (std::size_t k = 0; k < count; ++k) v.texels[k] = float(raw[k]) / 65535.0f;
  } else {
    EXPECT_TRUE(in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::FLOAT, v.texels.data())) << in->geterror();
  }
  return v;
}

void expect_bitwise_equal(const std::vector<float>& a, const std::vector<float>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (std::memcmp(&a[k], &b[k], 4) != 0) {
      ADD_FAILURE() << what << ": value " << k << " is " << a[k] << ", OpenImageIO gives " << b[k];
      return;
    }
}

// Reads `path` natively (checking that the native reader was chosen) and through OpenImageIO, and expects
// the two to agree exactly; also reads a channel subset in bands and checks it against the whole.
void expect_same_as_oiio(const fs::path& path, const std::string& format) {
  SCOPED_TRACE(path.filename().string());
  const std::unique_ptr<kiln::ImageReader> native = kiln::open_image(path, "test image");
  const kiln::ImageHeader& h = native->header();
  EXPECT_EQ(h.format, format);
  const OiioView oiio = read_with_oiio(path);
  EXPECT_EQ(h.channels, oiio.channels);
  EXPECT_EQ(h.pixel_type, oiio.pixel_type);
  ASSERT_EQ(h.width, oiio.width);
  ASSERT_EQ(h.height, oiio.height);
  const std::vector<float> all = read_all(*native);
  expect_bitwise_equal(all, oiio.texels, "all channels");

  // Channels [first, last) in bands of 3 rows, from a fresh reader.
  const int n = int(h.channels.size());
  const int first = n > 1 ? 1 : 0, last = n;
  const std::unique_ptr<kiln::ImageReader> banded = kiln::open_image(path, "test image");
  std::vector<float> part(std::size_t(h.width) * std::size_t(h.height) * std::size_t(last - first));
  for (int y = 0; y < h.height; y += 3) {
    const int rows = std::min(3, h.height - y);
    banded->read_rows(y, rows, first, last, part.data() + std::size_t(y) * std::size_t(h.width) * std::size_t(last - first));
  }
  std::vector<float> expected;
  for (std::size_t t = 0; t < std::size_t(h.width) * std::size_t(h.height); ++t)
    for (int c = first; c < last; ++c) expected.push_back(all[t * std::size_t(n) + std::size_t(c)]);
  expect_bitwise_equal(part, expected, "channels in bands");
  // Then from the same EXR reader (a zip file's reader keeps the block a call ended in): rows out of
  // order, one channel. (PNG readers take rows in order only.)
  if (format != "openexr") return;
  for (int y0 : {std::min(5, h.height - 1), 0, h.height / 2}) {
    const int rows = std::min(19, h.height - y0);
    std::vector<float> again(std::size_t(rows) * std::size_t(h.width)), want;
    banded->read_rows(y0, rows, 0, 1, again.data());
    for (std::size_t t = std::size_t(y0) * std::size_t(h.width); t < std::size_t(y0 + rows) * std::size_t(h.width); ++t)
      want.push_back(all[t * std::size_t(n)]);
    expect_bitwise_equal(again, want, "rows " + std::to_string(y0) + ".. of channel 0");
  }
}

std::string error_of(const std::function<void()>& body) {
  try {
    body();
  } catch (const kiln::Failure& f) {
    EXPECT_EQ(f.error().code, kiln::ErrorCode::input) << f.error().message;
    return f.error().message;
  }
  ADD_FAILURE() << "no error";
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// --- PNG -----------------------------------------------------------------------------------------

TEST(ImageRead, PngEveryColourTypeAndDepthAsOpenImageIO) {
  TempDir tmp;
  struct Case {
    const char* name;
    int color, depth;
  };
  const Case cases[] = {
      {"grey1", PNG_COLOR_TYPE_GRAY, 1},       {"grey2", PNG_COLOR_TYPE_GRAY, 2},
      {"grey4", PNG_COLOR_TYPE_GRAY, 4},       {"grey8", PNG_COLOR_TYPE_GRAY, 8},
      {"grey16", PNG_COLOR_TYPE_GRAY, 16},     {"greyalpha8", PNG_COLOR_TYPE_GRAY_ALPHA, 8},
      {"greyalpha16", PNG_COLOR_TYPE_GRAY_ALPHA, 16}, {"rgb8", PNG_COLOR_TYPE_RGB, 8},
      {"rgb16", PNG_COLOR_TYPE_RGB, 16},       {"rgba8", PNG_COLOR_TYPE_RGB_ALPHA, 8},
      {"rgba16", PNG_COLOR_TYPE_RGB_ALPHA, 16}, {"palette1", PNG_COLOR_TYPE_PALETTE, 1},
      {"palette2", PNG_COLOR_TYPE_PALETTE, 2}, {"palette4", PNG_COLOR_TYPE_PALETTE, 4},
      {"palette8", PNG_COLOR_TYPE_PALETTE, 8},
  };
  unsigned seed = 1;
  for (const Case& c : cases) {
    RawPng p;
    p.color = c.color;
    p.depth = c.depth;
    if (c.color == PNG_COLOR_TYPE_PALETTE) p.palette_size = c.depth == 8 ? 200 : 1 << c.depth;
    write_raw_png(tmp / (std::string(c.name) + ".png"), p, seed++);
    expect_same_as_oiio(tmp / (std::string(c.name) + ".png"), "png");
  }
}

TEST(ImageRead, PngTransparencyAndInterlaceAsOpenImageIO) {
  TempDir tmp;
  RawPng palette;
  palette.color = PNG_COLOR_TYPE_PALETTE;
  palette.palette_size = 16;
  palette.palette_alpha = 5;
  palette.depth = 4;
  write_raw_png(tmp / "palette_trns.png", palette, 21);
  expect_same_as_oiio(tmp / "palette_trns.png", "png");

  RawPng grey;
  grey.color_key = true;
  write_raw_png(tmp / "grey_key.png", grey, 22);
  expect_same_as_oiio(tmp / "grey_key.png", "png");

  RawPng rgb;
  rgb.color = PNG_COLOR_TYPE_RGB;
  rgb.depth = 16;
  rgb.color_key = true;
  write_raw_png(tmp / "rgb16_key.png", rgb, 23);
  expect_same_as_oiio(tmp / "rgb16_key.png", "png");

  RawPng interlaced;
  interlaced.color = PNG_COLOR_TYPE_RGB_ALPHA;
  interlaced.depth = 16;
  interlaced.interlaced = true;
  interlaced.width = 37;
  interlaced.height = 19;
  write_raw_png(tmp / "adam7.png", interlaced, 24);
  expect_same_as_oiio(tmp / "adam7.png", "png");
}

TEST(ImageRead, PngTextChunksAreStringAttributes) {
  TempDir tmp;
  RawPng p;
  p.texts = {{"kiln:map", "normal"}, {"kiln:heightScale", "0.125"}, {"Description", "a test"}};
  p.itexts = {{"kiln:height", "analytic:sines \xc3\xa9"}};
  p.ztexts = {{"kiln:inputs", "height=analytic:bumps size=64"}};
  write_raw_png(tmp / "t.png", p, 3);
  const auto in = kiln::open_image(tmp / "t.png", "test image");
  const OiioView oiio = read_with_oiio(tmp / "t.png");
  for (const char* key : {"kiln:map", "kiln:heightScale", "kiln:height", "kiln:inputs", "ImageDescription"}) {
    const kiln::ImageAttribute* a = in->header().find(key, kiln::ImageAttribute::Kind::string);
    ASSERT_TRUE(a) << key;
    const OIIO::ParamValue* o = oiio.spec.find_attribute(key, OIIO::TypeDesc::STRING);
    ASSERT_TRUE(o) << key;
    EXPECT_EQ(a->text, std::string(o->get_string())) << key;
  }
  // kiln writes its numbers into PNG text (kiln:heightScale, kiln:samples, ...): a kiln: text that reads
  // whole as a number is also that number (OpenImageIO keeps it a string only), so that eval, check and
  // preview read a PNG's scale as an EXR's; other text stays text.
  const kiln::ImageAttribute* scale = in->header().find("kiln:heightScale", kiln::ImageAttribute::Kind::float32);
  ASSERT_TRUE(scale);
  EXPECT_EQ(scale->number, 0.125f);
  EXPECT_FALSE(in->header().find("kiln:heightScale", kiln::ImageAttribute::Kind::int32));  // not whole
  EXPECT_FALSE(in->header().find("kiln:inputs", kiln::ImageAttribute::Kind::float32));
}

// Text is bounded: 64 chunks of 1 MB at most are kept (libpng's defaults, 1000 of 8 MB, let a 312 KB
// file of zTXt bombs hold 640 MB); the first ones, where kiln writes its own, come through.
TEST(ImageRead, PngTextIsBounded) {
  TempDir tmp;
  RawPng p;
  for (int k = 0; k < 100; ++k) p.texts.push_back({"kiln:t" + std::to_string(k), "text " + std::to_string(k)});
  p.ztexts = {{"kiln:bomb", std::string(3u << 20, 'x')}};  // 3 MB inflated from a few KB
  write_raw_png(tmp / "t.png", p, 3);
  EXPECT_LT(fs::file_size(tmp / "t.png"), 100000u);
  const auto in = kiln::open_image(tmp / "t.png", "test image");
  std::size_t texts = 0;
  for (const kiln::ImageAttribute& a : in->header().attributes) texts += a.kind == kiln::ImageAttribute::Kind::string;
  EXPECT_GE(texts, 50u);
  EXPECT_LE(texts, 64u);
  EXPECT_TRUE(in->header().find("kiln:t0", kiln::ImageAttribute::Kind::string));
  RawPng bomb;  // alone: skipped for its size
  bomb.texts = {{"kiln:map", "normal"}};
  bomb.ztexts = p.ztexts;
  write_raw_png(tmp / "b.png", bomb, 3);
  const auto b = kiln::open_image(tmp / "b.png", "test image");
  EXPECT_TRUE(b->header().find("kiln:map", kiln::ImageAttribute::Kind::string));
  EXPECT_FALSE(b->header().find("kiln:bomb", kiln::ImageAttribute::Kind::string));
}

TEST(ImageRead, KilnsOwnPngsRoundTrip) {
  TempDir tmp;
  kiln::test::Image image;
  image.width = 9;
  image.height = 5;
  image.channels = 1;
  for (int k = 0; k < 45; ++k) image.texels.push_back(float(k) / 44.0f);
  kiln::test::write_png(tmp / "g8.png", image, 8);
  kiln::test::write_png(tmp / "g16.png", image, 16);
  expect_same_as_oiio(tmp / "g8.png", "png");
  expect_same_as_oiio(tmp / "g16.png", "png");
}

// --- EXR -----------------------------------------------------------------------------------------

TEST(ImageRead, ExrScanlineAndTiledHalfFloatUintAsOpenImageIO) {
  TempDir tmp;
  unsigned seed = 100;
  for (Imf::PixelType type : {Imf::HALF, Imf::FLOAT, Imf::UINT})
    for (int layout = 0; layout < 3; ++layout) {
      RawExr e;
      e.channels = {{"R", type}, {"G", type}, {"B", type}, {"A", type}};
      e.tiled = layout > 0;
      e.mipmapped = layout == 2;
      const std::string name = "c" + std::to_string(int(type)) + "_" + std::to_string(layout) + ".exr";
      write_raw_exr(tmp / name, e, seed++);
      expect_same_as_oiio(tmp / name, "openexr");
    }
  RawExr single;
  single.channels = {{"Y", Imf::HALF}};
  single.compression = Imf::PIZ_COMPRESSION;
  write_raw_exr(tmp / "y.exr", single, seed++);
  expect_same_as_oiio(tmp / "y.exr", "openexr");

  RawExr offset;  // a data window away from the origin
  offset.channels = {{"Y", Imf::FLOAT}};
  offset.window = Imath::Box2i(Imath::V2i(-5, 3), Imath::V2i(9, 12));
  write_raw_exr(tmp / "offset.exr", offset, seed++);
  expect_same_as_oiio(tmp / "offset.exr", "openexr");
  offset.tiled = true;
  write_raw_exr(tmp / "offset_tiled.exr", offset, seed++);
  expect_same_as_oiio(tmp / "offset_tiled.exr", "openexr");

  RawExr mixed;  // mixed types: OpenImageIO calls the whole "float"
  mixed.channels = {{"R", Imf::HALF}, {"G", Imf::FLOAT}, {"B", Imf::UINT}};
  write_raw_exr(tmp / "mixed.exr", mixed, seed++);
  expect_same_as_oiio(tmp / "mixed.exr", "openexr");

  // Uncompressed scanlines: read_rows copies the channels out of the line blocks itself (each at its
  // offset in the file's sorted order, half channels 2 bytes a texel, converted).
  std::vector<RawExr> plain(5);
  plain[0].channels = {{"Y", Imf::FLOAT}};
  plain[1].channels = {{"R", Imf::FLOAT}, {"G", Imf::FLOAT}, {"B", Imf::FLOAT}, {"A", Imf::FLOAT}};
  plain[2].channels = {{"R", Imf::UINT}, {"G", Imf::UINT}};
  plain[3].channels = {{"A", Imf::HALF}, {"B", Imf::FLOAT}, {"G", Imf::HALF}, {"R", Imf::UINT}, {"Z", Imf::FLOAT}};
  plain[4].channels = {{"Y", Imf::FLOAT}, {"A", Imf::FLOAT}};
  plain[4].window = Imath::Box2i(Imath::V2i(-5, 3), Imath::V2i(9, 12));
  for (std::size_t k = 0; k < plain.size(); ++k) {
    plain[k].compression = Imf::NO_COMPRESSION;
    const fs::path path = tmp / ("plain" + std::to_string(k) + ".exr");
    write_raw_exr(path, plain[k], seed++);
    expect_same_as_oiio(path, "openexr");
  }
  // Zip, zips and RLE scanlines: kiln decompresses the line blocks itself (libdeflate), several blocks of 16
  // lines and a partial last one, every channel type, read whole and in bands of 3 rows (across blocks).
  for (Imf::Compression compression : {Imf::ZIP_COMPRESSION, Imf::ZIPS_COMPRESSION, Imf::RLE_COMPRESSION}) {
    RawExr tall;
    tall.channels = {{"A", Imf::HALF}, {"B", Imf::FLOAT}, {"G", Imf::HALF}, {"R", Imf::UINT}, {"Z", Imf::FLOAT}};
    tall.window = Imath::Box2i(Imath::V2i(-3, 7), Imath::V2i(33, 77));  // 37 x 71
    tall.compression = compression;
    const fs::path path = tmp / ("tall" + std::to_string(int(compression)) + ".exr");
    write_raw_exr(path, tall, seed++);
    expect_same_as_oiio(path, "openexr");
  }
  // Each 32-bit channel of the mixed file alone (half channels before it in the line block).
  const std::unique_ptr<kiln::ImageReader> reader = kiln::open_image(tmp / "plain3.exr", "test image");
  const kiln::ImageHeader& h = reader->header();
  const std::vector<float> all = read_all(*reader);
  const std::size_t n = h.channels.size(), count = std::size_t(h.width) * std::size_t(h.height);
  int single_channels = 0;
  for (std::size_t c = 0; c < n; ++c) {
    if (h.channels[c] == "A" || h.channels[c] == "G") continue;  // the half ones
    std::vector<float> one(count), expected(count);
    reader->read_rows(0, h.height, int(c), int(c) + 1, one.data());
    for (std::size_t t = 0; t < count; ++t) expected[t] = all[t * n + c];
    expect_bitwise_equal(one, expected, "channel " + h.channels[c]);
    ++single_channels;
  }
  EXPECT_EQ(single_channels, 3);  // B, R, Z
}

// The byte offset just past an EXR's header (its attributes, ended by an empty name), where the offset
// table starts; and the offset of `attribute`'s value (0: none).
std::size_t exr_header_end(const std::string& bytes, const std::string& attribute = "", std::size_t* value = nullptr) {
  std::size_t at = 8;
  while (at < bytes.size() && bytes[at] != '\0') {
    const std::size_t name_end = bytes.find('\0', at), type_end = bytes.find('\0', name_end + 1);
    std::uint32_t size = 0;
    std::memcpy(&size, bytes.data() + type_end + 1, 4);
    if (value && bytes.compare(at, name_end - at, attribute) == 0) *value = type_end + 5;
    at = type_end + 5 + size;
  }
  return at + 1;
}

// Overwrites the int32 at byte `at` of `attribute`'s value (-4: its size) in the EXR at `path`.
void patch_exr_attribute(const fs::path& path, const std::string& attribute, int at, std::int32_t value) {
  std::string bytes = kiln::test::read_file(path);
  std::size_t start = 0;
  exr_header_end(bytes, attribute, &start);
  ASSERT_GT(start, 4u) << attribute;
  std::memcpy(bytes.data() + std::ptrdiff_t(start) + at, &value, 4);
  std::ofstream(path, std::ios::binary) << bytes;
}

// A line block that holds fewer bytes than its lines (its size field lowered, the offset table as it
// was), uncompressed with a half channel or RLE: refused. OpenEXR 3.1's readPixels takes both and fills
// the rest of the lines from memory it never wrote (mutation fuzzing found texels that changed from run
// to run).
TEST(ImageRead, ExrShortLineBlocksAreRefused) {
  TempDir tmp;
  for (Imf::Compression compression : {Imf::NO_COMPRESSION, Imf::RLE_COMPRESSION}) {
    RawExr e;
    e.channels = {{"Y", Imf::HALF}};
    e.compression = compression;
    const fs::path path = tmp / "short.exr";
    write_raw_exr(path, e, 5);
    std::string bytes = kiln::test::read_file(path);
    // The last line's block (OpenEXR reads the blocks after a short one from where it ended).
    std::uint64_t block = 0;
    std::memcpy(&block, bytes.data() + exr_header_end(bytes) + 8 * 10, 8);
    std::int32_t size = 0;  // the block: its line (int32), its size (int32), its bytes
    std::memcpy(&size, bytes.data() + block + 4, 4);
    ASSERT_EQ(size, 42);  // 21 half texels (the random texels leave RLE nothing to shorten: stored as they are)
    // Uncompressed: 2 bytes short. RLE: 4 runs of one zero byte, a valid stream of 4 bytes, not 42.
    size = compression == Imf::NO_COMPRESSION ? 40 : 8;
    std::memcpy(bytes.data() + block + 4, &size, 4);
    if (compression == Imf::RLE_COMPRESSION) std::memset(bytes.data() + block + 8, 0, 8);
    std::ofstream(path, std::ios::binary) << bytes;
    const std::unique_ptr<kiln::ImageReader> reader = kiln::open_image(path, "test image");
    std::vector<float> texels(21 * 11);
    const std::string message = error_of([&] { reader->read_rows(0, 11, 0, 1, texels.data()); });
    EXPECT_TRUE(contains(message, compression == Imf::NO_COMPRESSION ? "line 10 holds 40 bytes, not 42"
                                                                      : "line block 10 does not decompress"))
        << message;
  }
}

// A file far too small for the pixels it declares (a zips file's data window widened in its header) is
// refused when it is opened, before anything is allocated for them.
TEST(ImageRead, ExrTooSmallForItsDataWindowIsRefusedAtOpen) {
  TempDir tmp;
  RawExr e;
  e.channels = {{"Y", Imf::FLOAT}};
  e.window = Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(3, 63));
  e.compression = Imf::ZIPS_COMPRESSION;
  const fs::path path = tmp / "wide.exr";
  write_raw_exr(path, e, 9);
  patch_exr_attribute(path, "dataWindow", 8, 65535);  // box2i: min x, min y, max x, max y
  const std::string message = error_of([&] { kiln::open_image(path, "test image"); });
  EXPECT_TRUE(contains(message, "bytes cannot hold 65536x64 pixels of 1 channels (16777216 bytes; its compression "
                                "expands at most 1032 times)"))
      << message;
}

// An attribute declaring more bytes than the file has is refused before OpenEXR allocates them (it
// allocated 2 GB for a 293-byte file's string).
TEST(ImageRead, ExrAttributePastTheEndOfTheFileIsRefusedAtOpen) {
  TempDir tmp;
  RawExr e;
  e.channels = {{"Y", Imf::FLOAT}};
  e.attributes = {{kiln::ImageAttribute::Kind::string, "kiln:map", "normal", 0, 0}};
  const fs::path path = tmp / "attr.exr";
  write_raw_exr(path, e, 4);
  patch_exr_attribute(path, "kiln:map", -4, 0x7ffffff0);  // its size, before its value
  const std::string message = error_of([&] { kiln::open_image(path, "test image"); });
  EXPECT_TRUE(contains(message, "its header's attribute kiln:map (2147483632 bytes) runs past the end of the file"))
      << message;
}

TEST(ImageRead, ExrChannelOrderIsOpenImageIOs) {
  TempDir tmp;
  const std::vector<std::vector<std::string>> sets = {
      {"A", "B", "G", "R"},       {"X", "Y", "Z"},           {"Y", "A"},
      {"foo", "bar", "R"},        {"Z", "Y"},                {"R", "G", "B", "A", "Z", "foo"},
      {"diffuse.R", "diffuse.G", "diffuse.B", "A"},          {"Y", "RY", "BY"},
      {"a.X", "a.Y", "b.R", "A", "zz"},                      {"Red", "green", "x", "y"},
      {"r", "R"},                 {"height"},                {"N.x", "N.y", "N.z", "P.x", "mask"},
  };
  unsigned seed = 200;
  for (const auto& set : sets) {
    RawExr e;
    for (const std::string& n : set) e.channels.emplace_back(n, Imf::HALF);
    write_raw_exr(tmp / "order.exr", e, seed++);
    expect_same_as_oiio(tmp / "order.exr", "openexr");
  }
}

TEST(ImageRead, ExrAttributesRoundTrip) {
  TempDir tmp;
  RawExr e;
  e.channels = {{"R", Imf::HALF}, {"G", Imf::HALF}, {"B", Imf::HALF}};
  e.attributes = {{kiln::ImageAttribute::Kind::string, "kiln:map", "normal", 0, 0},
                  {kiln::ImageAttribute::Kind::string, "kiln:inputs", "height=analytic:sines size=32", 0, 0},
                  {kiln::ImageAttribute::Kind::float32, "kiln:heightScale", "", 0.0375f, 0},
                  {kiln::ImageAttribute::Kind::int32, "kiln:invertHeight", "", 0, 1}};
  write_raw_exr(tmp / "a.exr", e, 7);
  const auto in = kiln::open_image(tmp / "a.exr", "test image");
  const OiioView oiio = read_with_oiio(tmp / "a.exr");
  using Kind = kiln::ImageAttribute::Kind;
  for (const char* key : {"kiln:map", "kiln:inputs"}) {
    const kiln::ImageAttribute* a = in->header().find(key, Kind::string);
    ASSERT_TRUE(a) << key;
    EXPECT_EQ(a->text, std::string(oiio.spec.find_attribute(key, OIIO::TypeDesc::STRING)->get_string()));
  }
  const kiln::ImageAttribute* scale = in->header().find("kiln:heightScale", Kind::float32);
  ASSERT_TRUE(scale);
  EXPECT_EQ(scale->number, oiio.spec.find_attribute("kiln:heightScale", OIIO::TypeDesc::FLOAT)->get_float());
  const kiln::ImageAttribute* invert = in->header().find("kiln:invertHeight", Kind::int32);
  ASSERT_TRUE(invert);
  EXPECT_EQ(invert->integer, 1);
  EXPECT_FALSE(in->header().find("kiln:heightScale", Kind::string));
}

// --- Height maps through the readers -----------------------------------------------------------

kiln::LoadedHeight load(const fs::path& path, kiln::HeightChannel channel = kiln::HeightChannel::first) {
  kiln::BakeRequest r;
  r.height_path = path;
  r.height_channel = channel;
  return kiln::load_height(r);
}

TEST(ImageRead, HeightChannelsFirstNamedAndLuma) {
  TempDir tmp;
  RawExr e;
  e.channels = {{"B", Imf::FLOAT}, {"G", Imf::FLOAT}, {"R", Imf::FLOAT}, {"mask", Imf::FLOAT}};
  write_raw_exr(tmp / "h.exr", e, 9);
  const OiioView oiio = read_with_oiio(tmp / "h.exr");
  const std::size_t texels = std::size_t(oiio.width) * std::size_t(oiio.height);
  // OpenImageIO's order is R G B mask: `first` is R, as it was.
  const kiln::LoadedHeight first = load(tmp / "h.exr");
  EXPECT_EQ(first.report.channel_used, "R");
  const kiln::LoadedHeight green = load(tmp / "h.exr", kiln::HeightChannel::g);
  const kiln::LoadedHeight luma = load(tmp / "h.exr", kiln::HeightChannel::luma);
  for (std::size_t t = 0; t < texels; ++t) {
    const float* v = &oiio.texels[t * 4];
    ASSERT_EQ(first.field.texels[t], v[0]);
    ASSERT_EQ(green.field.texels[t], v[1]);
    ASSERT_EQ(luma.field.texels[t], 0.2126f * v[0] + 0.7152f * v[1] + 0.0722f * v[2]);
  }
  const std::string missing = error_of([&] { load(tmp / "h.exr", kiln::HeightChannel::a); });
  EXPECT_TRUE(contains(missing, "has no channel A (its channels: R,G,B,mask)")) << missing;
}

TEST(ImageRead, BrokenFilesGiveCleanErrors) {
  TempDir tmp;
  RawPng p;
  p.width = 64;
  p.height = 64;
  p.depth = 16;
  write_raw_png(tmp / "t.png", p, 5);
  fs::resize_file(tmp / "t.png", fs::file_size(tmp / "t.png") / 2);
  EXPECT_TRUE(contains(error_of([&] { load(tmp / "t.png"); }), "is truncated or corrupt"));
  {  // a small PNG whose header claims 16384^2 16-bit pixels: refused before anything is allocated for them
    write_raw_png(tmp / "big.png", p, 5);
    std::string bytes = kiln::test::read_file(tmp / "big.png");
    ASSERT_EQ(bytes.substr(12, 4), "IHDR");
    for (int k = 0; k < 2; ++k) {  // width at 16, height at 20, big-endian
      bytes[std::size_t(16 + 4 * k)] = 0, bytes[std::size_t(17 + 4 * k)] = 0, bytes[std::size_t(18 + 4 * k)] = 0x40,
      bytes[std::size_t(19 + 4 * k)] = 0;
    }
    const uLong crc = crc32(0, reinterpret_cast<const Bytef*>(bytes.data() + 12), 17);  // type and data
    for (int k = 0; k < 4; ++k) bytes[std::size_t(29 + k)] = char((crc >> (24 - 8 * k)) & 0xff);
    std::ofstream(tmp / "big.png", std::ios::binary) << bytes;
    const std::string m = error_of([&] { load(tmp / "big.png"); });
    EXPECT_TRUE(contains(m, "cannot hold 16384x16384 pixels of 16 bits")) << m;
  }
  for (const int color : {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_PALETTE}) {
    // Flat 1-bit images compress to about their raw rows / 1000: the bound is on the file's own rows, not
    // on what libpng expands them to (8 bits a grey pixel, 24 a palette one), so these read.
    RawPng flat;
    flat.width = 2048;
    flat.height = 2048;
    flat.depth = 1;
    flat.color = color;
    flat.palette_size = color == PNG_COLOR_TYPE_PALETTE ? 2 : 0;
    flat.flat = true;
    write_raw_png(tmp / "flat.png", flat, 1);
    ASSERT_LT(std::filesystem::file_size(tmp / "flat.png") * 1032, 2048u * 2048u)  // 8 expanded bits a pixel
        << "small enough that the expanded rows' bound would have refused it";
    const auto in = kiln::open_png_image(tmp / "flat.png", "height map");  // no "is truncated"
    EXPECT_EQ(in->header().width, 2048);
  }

  for (const bool interlaced : {false, true}) {  // 4-bit indices (random, up to 15) into a palette of 4
    RawPng pal;
    pal.width = 16;
    pal.height = 8;
    pal.depth = 4;
    pal.color = PNG_COLOR_TYPE_PALETTE;
    pal.palette_size = 4;
    pal.interlaced = interlaced;
    pal.indices_past_palette = true;
    write_raw_png(tmp / "pal.png", pal, 3);
    const std::string m = error_of([&] { load(tmp / "pal.png"); });
    EXPECT_TRUE(contains(m, "past the 4 entries of its palette")) << m;
  }

  {  // a zip line block whose stream is damaged (the file's size unchanged): a smooth image, so that
     // every block is stored compressed
    const Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(63, 63));
    Imf::Header header(window, window);
    header.compression() = Imf::ZIP_COMPRESSION;
    header.channels().insert("Y", Imf::Channel(Imf::FLOAT));
    std::vector<float> plane(64 * 64);
    for (std::size_t k = 0; k < plane.size(); ++k) plane[k] = 0.01f * float(k % 64) + 0.02f * float(k / 64);
    {
      Imf::OutputFile out((tmp / "z.exr").c_str(), header);
      Imf::FrameBuffer frame;
      frame.insert("Y", Imf::Slice::Make(Imf::FLOAT, plane.data(), window));
      out.setFrameBuffer(frame);
      out.writePixels(64);
    }
    std::fstream f(tmp / "z.exr", std::ios::in | std::ios::out | std::ios::binary);
    const auto size = fs::file_size(tmp / "z.exr");
    ASSERT_LT(size, 64u * 64u * 4u) << "the blocks are compressed";
    f.seekp(std::streamoff(size - 40));
    const std::string junk(16, '\x5a');
    f.write(junk.data(), std::streamsize(junk.size()));
    f.close();
    const std::string m = error_of([&] { load(tmp / "z.exr"); });
    EXPECT_TRUE(contains(m, "is truncated or corrupt")) << m;
  }
  for (int layout = 0; layout < 3; ++layout) {  // scanline, tiled, uncompressed scanline
    RawExr e;
    e.channels = {{"Y", Imf::FLOAT}};
    e.window = Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(63, 63));
    e.tiled = layout == 1;
    if (layout == 2) e.compression = Imf::NO_COMPRESSION;
    write_raw_exr(tmp / "t.exr", e, 6);
    fs::resize_file(tmp / "t.exr", fs::file_size(tmp / "t.exr") * 2 / 3);
    const std::string m = error_of([&] { load(tmp / "t.exr"); });
    EXPECT_TRUE(contains(m, "is truncated or corrupt")) << m;
    fs::resize_file(tmp / "t.exr", 40);  // inside the header: its first attribute's value is cut short
    const std::string h = error_of([&] { load(tmp / "t.exr"); });
    EXPECT_TRUE(contains(h, "is truncated or corrupt: its header's attribute channels (19 bytes) runs past the end")) << h;
    fs::resize_file(tmp / "t.exr", 12);  // inside an attribute's name: OpenEXR's own message
    const std::string n = error_of([&] { load(tmp / "t.exr"); });
    EXPECT_TRUE(contains(n, "is truncated or corrupt (its OpenEXR header: ")) << n;
    EXPECT_FALSE(contains(n, "\"" + (tmp / "t.exr").string() + "\"")) << "OpenEXR's sentences naming the file: " << n;
  }
  {  // an EXR whose header claims 99999^2 pixels (zip: 16 lines a block): its offset table alone is longer than the file
    RawExr e;
    e.channels = {{"Y", Imf::FLOAT}};
    e.window = Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(15, 15));
    write_raw_exr(tmp / "huge.exr", e, 6);
    std::string bytes = kiln::test::read_file(tmp / "huge.exr");
    for (const std::string& name : {std::string("dataWindow\0box2i\0", 17), std::string("displayWindow\0box2i\0", 20)}) {
      const std::size_t at = bytes.find(name);
      ASSERT_NE(at, std::string::npos);
      const std::int32_t box[4] = {0, 0, 99998, 99998};
      std::memcpy(bytes.data() + at + name.size() + 4, box, sizeof box);  // after the size; little-endian
    }
    std::ofstream(tmp / "huge.exr", std::ios::binary) << bytes;
    const std::string m = error_of([&] { load(tmp / "huge.exr"); });
    EXPECT_TRUE(contains(m, "is truncated: it declares 99999x99999 pixels in 6250 blocks")) << m;
  }
  for (const char* name : {"empty.png", "empty.exr"}) {
    std::ofstream(tmp / name).flush();
    const std::string m = error_of([&] { load(tmp / name); });
    EXPECT_TRUE(contains(m, "is not an image") || contains(m, "zero size")) << m;
  }
  std::ofstream(tmp / "text.png") << "this is not a PNG file at all\n";
  EXPECT_TRUE(contains(error_of([&] { load(tmp / "text.png"); }), "is not an image"));
  std::ofstream(tmp / "text.exr") << "this is not an EXR file at all\n";
  EXPECT_TRUE(contains(error_of([&] { load(tmp / "text.exr"); }), "is not an image"));
}

// --- Other formats through the OpenImageIO module ----------------------------------------------

TEST(ImageRead, TiffGoesThroughTheModule) {
  TempDir tmp;
  for (OIIO::TypeDesc type : {OIIO::TypeDesc::UINT8, OIIO::TypeDesc::UINT16, OIIO::TypeDesc::FLOAT}) {
    OIIO::ImageSpec spec(11, 6, 3, type);
    std::vector<float> texels(11 * 6 * 3);
    for (std::size_t k = 0; k < texels.size(); ++k) texels[k] = float(k % 17) / 16.0f;
    auto out = OIIO::ImageOutput::create("tif");
    ASSERT_TRUE(out && out->open((tmp / "h.tif").string(), spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, texels.data()));
    ASSERT_TRUE(out->close());
    expect_same_as_oiio(tmp / "h.tif", "tiff");
  }
  EXPECT_TRUE(kiln::oiio_module().loaded) << kiln::oiio_module().problem;
  EXPECT_EQ(kiln::oiio_module().version.rfind(OIIO_VERSION_STRING, 0), 0u) << kiln::oiio_module().version;
  const kiln::LoadedHeight h = load(tmp / "h.tif");
  EXPECT_EQ(h.report.pixel_type, "float");
  EXPECT_EQ(h.field.texels[1], 3.0f / 16.0f);
}

}  // namespace
