// height_map: OpenImageIO reading of height maps as data, validated before and after decoding.
#include "height_map.h"

#include <OpenImageIO/imageio.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cmath>
#include <system_error>

#include "failure.h"
#include "hash.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string channel_list(const OIIO::ImageSpec& spec) {
  std::string list;
  for (int c = 0; c < spec.nchannels; ++c) {
    list += (c ? "," : "");
    list += c < int(spec.channelnames.size()) ? spec.channelnames[c] : std::to_string(c);
  }
  return list;
}

int find_channel(const OIIO::ImageSpec& spec, const char* name) {
  for (int c = 0; c < spec.nchannels && c < int(spec.channelnames.size()); ++c)
    if (upper(spec.channelnames[c]) == name) return c;
  return -1;
}

std::string pixel_type_name(const OIIO::TypeDesc& t) { return t.c_str(); }

// OpenImageIO's error text, one line: its lines joined with "; ", repeats dropped.
std::string oiio_error(OIIO::ImageInput* in) {
  std::string text = in ? in->geterror() : OIIO::geterror();
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && line.back() == ' ') line.pop_back();
    if (!line.empty() && std::find(lines.begin(), lines.end(), line) == lines.end()) lines.push_back(line);
    start = end + 1;
  }
  std::string joined;
  for (const std::string& l : lines) joined += (joined.empty() ? "" : "; ") + l;
  return joined.empty() ? "unknown reason" : joined;
}

// libpng (through OpenImageIO 2.4) prints its own "libpng error: ..." lines to stderr before OIIO
// reports the same text as an error; silence stderr while a height map is decoded so that kiln's
// one-line message is all the user sees. Scoped to the read, which runs before any other kiln thread.
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(STDERR_FILENO);
    int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null >= 0) ::dup2(null, STDERR_FILENO);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, STDERR_FILENO);
    ::close(saved_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

// Converts `count` texels of one channel, read as `type`, to heights per docs/conventions.md.
void convert_heights(const void* src, OIIO::TypeDesc type, std::size_t count, float* dst) {
  if (type == OIIO::TypeDesc::UINT8) {
    const auto* s = static_cast<const std::uint8_t*>(src);
    for (std::size_t i = 0; i < count; ++i) dst[i] = float(s[i]) / 255.0f;
  } else if (type == OIIO::TypeDesc::UINT16) {
    const auto* s = static_cast<const std::uint16_t*>(src);
    for (std::size_t i = 0; i < count; ++i) dst[i] = float(s[i]) / 65535.0f;
  } else {
    std::copy_n(static_cast<const float*>(src), count, dst);
  }
}

}  // namespace

void check_finite(const HeightField& field, const std::string& name) {
  for (std::size_t k = 0; k < field.texels.size(); ++k) {
    if (std::isfinite(field.texels[k])) continue;
    int i = int(k % std::size_t(field.width)), j = int(k / std::size_t(field.width));
    fail(ErrorCode::input, name,
         "texel (" + std::to_string(i) + ", " + std::to_string(j) + ") is " +
             (std::isnan(field.texels[k]) ? "NaN" : "infinite") + "; height maps must hold finite values");
  }
}

LoadedHeight load_height(const BakeRequest& request) {
  LoadedHeight out;
  InputReport& report = out.report;
  report.role = "height";

  if (request.height_field) {
    const HeightField& f = *request.height_field;
    if (f.width <= 0 || f.height <= 0 || f.texels.size() != std::size_t(f.width) * std::size_t(f.height))
      fail(ErrorCode::input, f.name, "has an inconsistent size; width x height must match the texel count");
    if (f.width > request.max_size || f.height > request.max_size)
      fail(ErrorCode::input, f.name, "is larger than --max-size " + std::to_string(request.max_size));
    check_finite(f, f.name);
    out.field = f;
    report.path = f.name;
    report.hash = hash_bytes(f.texels.data(), f.texels.size() * sizeof(float));
    report.width = f.width;
    report.height = f.height;
    report.channels = 1;
    report.pixel_type = "float";
    report.channel_used = "first";
    return out;
  }

  const fs::path& path = request.height_path;
  const std::string name = path.string();
  report.path = name;
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::input, name, "does not exist; check the path");
  if (fs::is_directory(path, ec)) fail(ErrorCode::input, name, "is a folder, not an image");
  if (!fs::is_regular_file(path, ec)) fail(ErrorCode::input, name, "is not a regular file");

  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // height is data: never premultiply by alpha
  QuietStderr quiet;
  auto in = OIIO::ImageInput::open(name, &config);
  if (!in)
    fail(ErrorCode::input, name,
         "is not an image OpenImageIO can read (" + oiio_error(nullptr) + "); give an EXR, PNG, TIFF or similar");
  const OIIO::ImageSpec spec = in->spec();
  report.width = spec.width;
  report.height = spec.height;
  report.channels = spec.nchannels;
  report.pixel_type = pixel_type_name(spec.format);

  // Size checks before any pixel is decoded.
  if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1 || spec.nchannels <= 0)
    fail(ErrorCode::input, name, "has zero size (" + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                                     "); give a height map of at least 1x1 texels");
  if (spec.width > request.max_size || spec.height > request.max_size)
    fail(ErrorCode::input, name,
         "is " + std::to_string(spec.width) + "x" + std::to_string(spec.height) + ", larger than --max-size " +
             std::to_string(request.max_size) + "; pass a larger --max-size (at most " +
             std::to_string(kMaxSideLimit) + ") if this is intended");

  // The channel to use.
  int channel = 0;
  bool luma = false;
  const char* wanted = nullptr;
  switch (request.height_channel) {
    case HeightChannel::first: channel = 0; break;
    case HeightChannel::r: wanted = "R"; break;
    case HeightChannel::g: wanted = "G"; break;
    case HeightChannel::b: wanted = "B"; break;
    case HeightChannel::a: wanted = "A"; break;
    case HeightChannel::luma: luma = true; break;
  }
  int rgb[3] = {-1, -1, -1};
  if (wanted) {
    channel = find_channel(spec, wanted);
    if (channel < 0)
      fail(ErrorCode::input, name,
           "has no channel " + std::string(wanted) + " (its channels: " + channel_list(spec) +
               "); choose one with --height-channel");
  } else if (luma) {
    rgb[0] = find_channel(spec, "R");
    rgb[1] = find_channel(spec, "G");
    rgb[2] = find_channel(spec, "B");
    if (rgb[0] < 0 || rgb[1] < 0 || rgb[2] < 0)
      fail(ErrorCode::input, name,
           "needs channels R, G and B for --height-channel luma (its channels: " + channel_list(spec) + ")");
  }
  report.channel_used = luma ? "luma" : (channel < int(spec.channelnames.size()) ? spec.channelnames[channel]
                                                                                : std::to_string(channel));
  report.hash = hash_file(path);

  // Integers of 8 and 16 bits are converted here (exactly h / 255, h / 65535); others by OIIO to float.
  const bool mixed = !spec.channelformats.empty();
  OIIO::TypeDesc read_type = OIIO::TypeDesc::FLOAT;
  if (!mixed && !luma && (spec.format == OIIO::TypeDesc::UINT8 || spec.format == OIIO::TypeDesc::UINT16))
    read_type = spec.format;

  const int width = spec.width, height = spec.height;
  const int first = luma ? *std::min_element(rgb, rgb + 3) : channel;
  const int last = luma ? *std::max_element(rgb, rgb + 3) + 1 : channel + 1;
  const int nread = last - first;
  HeightField& field = out.field;
  field.width = width;
  field.height = height;
  field.name = name;
  field.texels.resize(std::size_t(width) * std::size_t(height));

  auto store = [&](const char* src, int rows, int row0) {
    float* dst = field.texels.data() + std::size_t(row0) * width;
    const std::size_t count = std::size_t(rows) * width;
    if (!luma) {
      convert_heights(src, read_type, count, dst);
      return;
    }
    const float* s = reinterpret_cast<const float*>(src);
    for (std::size_t k = 0; k < count; ++k) {
      const float* t = s + k * nread;
      // Rec. 709 luma of the channels as data (no transfer function: heights are linear).
      dst[k] = 0.2126f * t[rgb[0] - first] + 0.7152f * t[rgb[1] - first] + 0.0722f * t[rgb[2] - first];
    }
  };

  const std::size_t texel_bytes = read_type.size() * std::size_t(nread);
  bool ok = true;
  if (spec.tile_width == 0) {
    // Scanline files: decode in chunks so the native copy never exceeds a few MiB.
    const int chunk = std::max(1, int((std::size_t(8) << 20) / std::max<std::size_t>(texel_bytes * width, 1)));
    std::vector<char> buffer(std::size_t(std::min(chunk, height)) * width * texel_bytes);
    for (int y = 0; y < height && ok; y += chunk) {
      const int rows = std::min(chunk, height - y);
      ok = in->read_scanlines(0, 0, spec.y + y, spec.y + y + rows, 0, first, last, read_type, buffer.data());
      if (ok) store(buffer.data(), rows, y);
    }
  } else {
    std::vector<char> buffer(std::size_t(width) * height * texel_bytes);
    ok = in->read_image(0, 0, first, last, read_type, buffer.data());
    if (ok) store(buffer.data(), height, 0);
  }
  if (!ok)
    fail(ErrorCode::input, name, "is truncated or corrupt (" + oiio_error(in.get()) + "); re-export the height map");
  in->close();
  check_finite(field, name);
  return out;
}

}  // namespace kiln
