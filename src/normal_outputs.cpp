// normal_outputs: the mesh normal bake -> EXR / PNG files, in bands of rows.
#include "normal_outputs.h"

#include <Imath/half.h>

#include <charconv>
#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <optional>

#include "exr_writer.h"
#include "failure.h"
#include "kiln_version.h"
#include "mesh_normal_layout.h"
#include "png_writer.h"
#include "file_names.h"
#include "stopwatch.h"

namespace kiln {
namespace {


bool is_png(const std::filesystem::path& p) { return lower_extension(p) == ".png"; }

constexpr int kWriteRows = 256;

// The shortest decimal that reads back as `v` (a PNG's text attributes: 1e-07, not 0.000000).
std::string shortest_decimal(double v) {
  char text[32];
  const auto [end, error] = std::to_chars(text, text + sizeof text, v);
  return error == std::errc() ? std::string(text, end) : std::to_string(v);
}

struct Attribute {
  std::string name, value;
};

// Writes channels [first, first + 3) of `map` to `path`; returns the file's size.
std::uint64_t write_map(const FrameMap& map, int first, const std::filesystem::path& path, StoredFormat format,
                        Compression compression, const std::vector<Attribute>& attributes, const BakeRequest& request) {
  const int W = map.width, H = map.height;
  std::vector<std::uint8_t> rows;
  if (format == StoredFormat::unorm16) {
    PngLayout layout;
    layout.width = W;
    layout.height = H;
    layout.channels = 3;
    for (const Attribute& a : attributes) layout.attributes.emplace_back(a.name, a.value);
    PngWriter writer(path, layout);
    for (int y = 0; y < H; y += kWriteRows) {
      const int n = std::min(kWriteRows, H - y);
      extract_rgb(map, first, format, y, n, rows);
      writer.write_rows(y, n, reinterpret_cast<const std::uint16_t*>(rows.data()), 6, std::size_t(W) * 6);
    }
    return writer.finish();
  }
  ExrLayout layout;
  layout.width = W;
  layout.height = H;
  layout.channels = {"R", "G", "B"};
  layout.format = format == StoredFormat::half ? PixelFormat::half : PixelFormat::float32;
  layout.compression = compression;
  layout.zip_level = request.zip_level;
  for (const Attribute& a : attributes) {
    ExrAttribute e;
    e.name = a.name;
    e.text = a.value;
    if (a.name == "kiln:heightScale") {
      e.kind = ExrAttribute::Kind::float32;
      e.number = request.height_scale;
    } else if (a.name == "kiln:samples" || a.name == "kiln:padding" || a.name == "kiln:uvSet" ||
               a.name == "kiln:invertHeight") {
      e.kind = ExrAttribute::Kind::int32;
      e.integer = std::stoi(a.value);
    }
    layout.attributes.push_back(e);
  }
  // Straight from the map (its values are the stored ones, halves already for a half file): a float
  // file's rows are copied out by OpenEXR in its threads; a codes map holds the half bits themselves; a
  // half file from floats is converted here first (ExrWriter::write_float_rows).
  ExrWriter writer(path, layout);
  const std::size_t texel = std::size_t(map.floats_per_texel) * sizeof(float);
  if (map.codes)
    writer.write_rows(0, H, reinterpret_cast<const char*>(map.texels.data()) + 2 * std::size_t(first), texel,
                      texel * std::size_t(W));
  else
    writer.write_float_rows(0, H, map.texels.data() + first, texel, texel * std::size_t(W));
  return writer.finish();
}

}  // namespace

StoredFormat stored_format(const std::filesystem::path& path, PixelFormat format) {
  if (is_png(path)) return StoredFormat::unorm16;
  return format == PixelFormat::half ? StoredFormat::half : StoredFormat::float32;
}

StoredFormats stored_formats(const BakeRequest& request) {
  StoredFormats f;
  if (!request.normal_os_path.empty()) f.os = stored_format(request.normal_os_path, request.format);
  else if (!request.normal_ws_path.empty()) f.os = stored_format(request.normal_ws_path, request.format);
  f.ts = !request.normal_ts_path.empty() ? stored_format(request.normal_ts_path, request.format) : f.os;
  return f;
}

MeshNormalJob mesh_normal_options(const BakeRequest& request) {
  MeshNormalJob job;
  job.samples = request.samples;
  job.padding = request.padding;
  const StoredFormats formats = stored_formats(request);
  job.ts_format = formats.ts;
  job.os_format = formats.os;
  job.normal_y = request.normal_y;
  job.encoding = request.encoding;
  job.bitangent = request.bitangent;
  // The second slot: object space (--normal-os), else world space (--normal-ws; with both, a second bake).
  job.want_os = !request.normal_os_path.empty() || !request.normal_ws_path.empty();
  job.os_world = request.normal_os_path.empty() && !request.normal_ws_path.empty();
  job.max_band_texels = request.max_band_texels;
  job.compact_map = compact_normal_map(request);
  return job;
}

bool compact_normal_map(const BakeRequest& request) {
  const StoredFormats f = stored_formats(request);
  const bool second = !request.normal_os_path.empty() || !request.normal_ws_path.empty();
  return (!request.normal_ts_path.empty() || second) && f.ts != StoredFormat::float32 &&
         (!second || f.os != StoredFormat::float32);
}

NormalOutcome write_mesh_normal_maps(VulkanContext& context, const BakeRequest& request, const NormalOutputsJob& job) {
  NormalOutcome outcome;
  const bool ts = !request.normal_ts_path.empty(), os = !request.normal_os_path.empty(),
             ws = !request.normal_ws_path.empty();
  MeshNormalJob bake = mesh_normal_options(request);
  bake.scene = job.scene;
  bake.frames = job.frames;
  bake.height = job.height;
  bake.width = job.width;
  bake.height_texels = job.height_texels;
  bake.prepared_map = job.prepared_map;
  Clock::time_point t = Clock::now();
  MeshNormalMap result = bake_mesh_normals(context, bake);
  // Object and world space both: the world-space values from a second bake (the map has one slot).
  std::optional<MeshNormalMap> world_result;
  MeshNormalJob world = bake;
  if (os && ws) {
    world.os_world = true;
    world.os_format = stored_format(request.normal_ws_path, request.format);
    world.compact_map = world.ts_format != StoredFormat::float32 && world.os_format != StoredFormat::float32;
    world.prepared_map = nullptr;
    world_result = bake_mesh_normals(context, world);
  }
  const MeshNormalMap& ws_result = world_result ? *world_result : result;
  if (job.device_done) job.device_done();
  outcome.bake_seconds = seconds_since(t);
  outcome.stats = result.stats;

  t = Clock::now();
  std::vector<Attribute> common = {
      {"kiln:version", KILN_VERSION_STRING},
      {"kiln:map", "normal"},
      {"kiln:tangents", job.tangents},
      {"kiln:bitangent", std::string(to_string(request.bitangent))},
      {"kiln:filter", std::string(to_string(request.filter))},
      {"kiln:wrap", std::string(to_string(request.wrap))},
      {"kiln:heightScale", shortest_decimal(request.height_scale)},
      {"kiln:invertHeight", request.invert_height ? "1" : "0"},
      {"kiln:samples", std::to_string(request.samples)},
      {"kiln:padding", std::to_string(request.padding)},
      {"kiln:uvSet", std::to_string(request.uv_set)},
      {"kiln:inputHash", job.input_hash},
      {"kiln:inputs", job.inputs},
      {"kiln:optionsHash", job.options_hash},
  };
  if (!job.height_channel.empty()) common.push_back({"kiln:heightChannel", job.height_channel});
  auto report = [&](const std::string& role, const std::filesystem::path& path, StoredFormat format,
                    std::uint64_t bytes, const AngleStats& loss, const std::optional<AngleStats>& truth) {
    OutputReport out;
    out.role = role;
    out.path = path.string();
    out.width = job.width;
    out.height = job.height_texels;
    out.channels = "RGB";
    out.pixel_type = format == StoredFormat::unorm16 ? "uint16" : format == StoredFormat::half ? "half" : "float";
    out.compression = format == StoredFormat::unorm16 ? "png" : std::string(to_string(request.compression));
    out.bytes = bytes;
    out.file_loss = loss;
    out.discretization = result.stats.discretization;
    out.analytic_error = truth;
    out.covered_texels = result.stats.covered_texels;
    out.singular_texels = result.stats.singular_bump_texels + result.stats.singular_frame_texels;
    outcome.outputs.push_back(out);
  };
  if (ts) {
    std::vector<Attribute> a = common;
    a.push_back({"kiln:space", "tangent"});
    a.push_back({"kiln:normalY", std::string(to_string(request.normal_y))});
    a.push_back({"kiln:encoding", std::string(to_string(request.encoding))});
    const std::uint64_t bytes =
        write_map(result.map, 0, request.normal_ts_path, bake.ts_format, request.compression, a, request);
    report("normal-ts", request.normal_ts_path, bake.ts_format, bytes, result.stats.ts_loss, result.stats.ts_truth);
  }
  if (os) {
    std::vector<Attribute> a = common;
    a.push_back({"kiln:space", "object"});
    a.push_back({"kiln:encoding", "unorm"});
    const std::uint64_t bytes =
        write_map(result.map, KILN_MN_OS_CHANNEL, request.normal_os_path, bake.os_format, request.compression, a, request);
    report("normal-os", request.normal_os_path, bake.os_format, bytes, result.stats.os_loss, result.stats.os_truth);
  }
  if (ws) {
    std::vector<Attribute> a = common;
    a.push_back({"kiln:space", "world"});
    a.push_back({"kiln:encoding", "unorm"});
    const std::uint64_t bytes = write_map(ws_result.map, KILN_MN_OS_CHANNEL, request.normal_ws_path, world.os_format,
                                          request.compression, a, request);
    report("normal-ws", request.normal_ws_path, world.os_format, bytes, ws_result.stats.os_loss,
           ws_result.stats.os_truth);
  }
  if (ts && request.encoding == Encoding::unorm && request.normal_y == NormalY::up &&
      request.bitangent == Bitangent::vertex && !request.mesh_out_path.empty()) {
    // glTF's normalTexture: 16-bit unorm of the stored values (a PNG file already is).
    const std::size_t n = std::size_t(job.width) * std::size_t(job.height_texels);
    outcome.gltf_normal_texels.resize(3 * n);
    const float* in = result.map.texels.data();
    for (std::size_t i = 0; i < n; ++i, in += result.map.floats_per_texel)
      for (int c = 0; c < 3; ++c) {
        // A texel of 16-bit codes is floats_per_texel floats holding the codes, not 3 floats: only the
        // code is read (the last texel's in[2] lies past the map).
        float value;
        if (result.map.codes) {
          std::uint16_t code;
          std::memcpy(&code, reinterpret_cast<const char*>(in) + 2 * c, sizeof code);
          Imath::half h;
          h.setBits(code);
          value = bake.ts_format == StoredFormat::unorm16 ? float(code) : float(h);
        } else {
          value = in[c];
        }
        outcome.gltf_normal_texels[3 * i + std::size_t(c)] =
            bake.ts_format == StoredFormat::unorm16
                ? std::uint16_t(value)
                : std::uint16_t(std::lround(std::clamp(double(value), 0.0, 1.0) * 65535.0));
      }
  }
  outcome.write_seconds = seconds_since(t);
  return outcome;
}

}  // namespace kiln
