// height_map: reading of height maps as data (src/image_read.h), validated before and after decoding.
#include "height_map.h"
#include "bake_record.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <system_error>

#include "failure.h"
#include "hash.h"
#include "image_read.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string channel_list(const ImageHeader& header) {
  std::string list;
  for (std::size_t c = 0; c < header.channels.size(); ++c) list += (c ? "," : "") + header.channels[c];
  return list;
}

int find_channel(const ImageHeader& header, const char* name) {
  for (std::size_t c = 0; c < header.channels.size(); ++c)
    if (upper(header.channels[c]) == name) return int(c);
  return -1;
}

}  // namespace

void check_finite(const HeightField& field, const std::string& name) {
  // A branch-free pass first (the largest exponent field: a max the compiler vectorizes), the search
  // only when some texel has the all-ones exponent of NaN and infinity.
  std::uint32_t largest = 0;
  for (const float v : field.texels) largest = std::max(largest, std::bit_cast<std::uint32_t>(v) & 0x7f800000u);
  if (largest != 0x7f800000u) return;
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

  const std::unique_ptr<ImageReader> in = open_image(path, "height map");
  note_input_file(path);
  const ImageHeader& spec = in->header();
  const int nchannels = int(spec.channels.size());
  report.width = spec.width;
  report.height = spec.height;
  report.channels = nchannels;
  report.pixel_type = spec.pixel_type;

  // Size checks before any pixel is decoded.
  if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1 || nchannels <= 0)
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
  report.channel_used = luma ? "luma" : spec.channels[std::size_t(channel)];
  report.hash = input_file_hash(path);

  const int width = spec.width, height = spec.height;
  const int first = luma ? *std::min_element(rgb, rgb + 3) : channel;
  const int last = luma ? *std::max_element(rgb, rgb + 3) + 1 : channel + 1;
  const std::size_t nread = std::size_t(last - first);
  HeightField& field = out.field;
  field.width = width;
  field.height = height;
  field.name = name;
  field.texels.resize(std::size_t(width) * std::size_t(height));

  if (!luma) {
    // One channel: decoded straight into the field.
    in->read_rows(0, height, first, last, field.texels.data());
  } else {
    // Decoded in bands so the three-channel copy never exceeds a few MiB.
    const int band = std::max(1, int((std::size_t(8) << 20) / (sizeof(float) * nread * std::size_t(width))));
    std::vector<float> buffer(std::size_t(std::min(band, height)) * std::size_t(width) * nread);
    for (int y = 0; y < height; y += band) {
      const int rows = std::min(band, height - y);
      in->read_rows(y, rows, first, last, buffer.data());
      float* dst = field.texels.data() + std::size_t(y) * std::size_t(width);
      for (std::size_t k = 0; k < std::size_t(rows) * std::size_t(width); ++k) {
        const float* t = buffer.data() + k * nread;
        // Rec. 709 luma of the channels as data (no transfer function: heights are linear).
        dst[k] = 0.2126f * t[rgb[0] - first] + 0.7152f * t[rgb[1] - first] + 0.0722f * t[rgb[2] - first];
      }
    }
  }
  check_finite(field, name);
  return out;
}

}  // namespace kiln
