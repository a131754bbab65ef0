// normal_eval: an independent double-precision CPU evaluator of a baked normal map against an analytic
// height (`kiln eval`). For every texel centre a triangle of the mesh covers, it decodes the map the way
// an engine does (CONVENTIONS.md, "Tangent-space normal maps") and compares the result with the exact
// bump normal (the bump formula with the analytic field's exact derivatives). It shares no code with the
// device stages: the texel-to-triangle rule of docs/conventions.md ("UV rasterization and frames") is
// implemented again here, so a disagreement between the two shows up as error.
#pragma once

#include <array>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "analytic.h"
#include "gltf_scene.h"
#include "gltf_writer.h"
#include "kiln/kiln.h"

namespace kiln {

// Bitangent (kiln/kiln.h): where the decoded bitangent comes from (CONVENTIONS.md): `vertex`: B_k = w_k
// cross(N_k, T_k) per corner, interpolated; `pixel`: B = w cross(N, T) from the interpolated N and T.
// What the map's vectors are expressed in: the tangent frame, the primitive's own coordinates, or world
// space (node transforms applied: --normal-ws).
enum class NormalSpace { tangent, object, world };

std::string_view to_string(NormalSpace v);

// How the stored values are turned back into a vector.
struct NormalDecode {
  NormalSpace space = NormalSpace::tangent;
  NormalY normal_y = NormalY::up;          // down: the file stores -t.y (tangent space only)
  Encoding encoding = Encoding::unorm;     // unorm: t = 2 rgb - 1; signed: t = rgb
  Bitangent bitangent = Bitangent::vertex;
};

// A normal map in memory: three floats per texel as stored (integers already scaled to [0, 1]),
// row 0 at the top; texel (i, j) at rgb[3 * (j * width + i)].
struct NormalImage {
  int width = 0, height = 0;
  std::vector<float> rgb;
  std::string name = "memory";
};

struct NormalEvalOptions {
  AnalyticField field = AnalyticField::sines;
  double height_scale = 0.05;  // world units per unit of h
  bool invert_height = false;  // the truth uses 1 - h
  NormalDecode decode;
  int threads = 0;             // 0: std::thread::hardware_concurrency()
  // When set, replaces `field`: h_u, h_v (per unit of u and v, before height_scale) at (u, v) (`kiln check`).
  std::function<HeightSample(double u, double v)> height;
  // When set: per texel (row-major) the angle in degrees, -1 where none was measured.
  std::vector<float>* texel_angles = nullptr;
  // Sample points a texel (1, 4, 9, 16: the bake's --samples grid). Above 1 the truth is what a bake with
  // that many samples stores: the normalized mean over the texel's covered sample points of the truth in
  // each point's own frame (tangent space) or in object space, decoded with the texel centre's frame as
  // the map is.
  int samples = 1;
};

struct NormalEvalStats {
  AngleStats error;              // degrees, over the texels measured (error.count of them)
  std::uint64_t uncovered = 0;   // texel centres no triangle covers
  std::uint64_t degenerate = 0;  // covered, but with zero UV area, a singular frame or non-finite values
  double seconds = 0.0;          // wall time of the evaluation (not the reads)
};

// Evaluates `image` on `scene` (frames: corner_frames(scene, ...), one per primitive). The texel
// (i, j) centre (u, v) = ((i + 0.5) / W, (j + 0.5) / H) belongs to the triangle that kiln's UV raster
// gives it: corners snapped to 1/768 texel, the top-left rule on edges, the lowest triangle index
// (scene order) where islands overlap; the barycentrics are those of the snapped triangle. The truth is
// computed in world space with P_u, P_v from the primitive's local positions mapped by the node's
// linear part. Throws Failure(ErrorCode::input) for a triangle too far outside the texture to snap.
NormalEvalStats evaluate_normal_image(const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                                      const NormalImage& image, const NormalEvalOptions& options);

// The texel-to-triangle rule alone, for tests against the device raster: per texel (row-major), the
// owning triangle's index in scene order (primitives in order, then their triangles; -1: none) and its
// barycentrics (of the snapped triangle).
struct TexelOwner {
  std::int64_t triangle = -1;
  double b[3] = {0, 0, 0};
};
std::vector<TexelOwner> texel_owners(const Scene& scene, int width, int height);

struct ImageHeader;  // src/image_read.h
// The channels of `spec` that hold R, G and B: those named so, else the first three (which must exist).
std::array<int, 3> rgb_channels(const ImageHeader& spec);
// A normal map's three channels (R G B by name, else the first three), integers scaled exactly (v / 255,
// v / 65535), and its header. Throws Failure(ErrorCode::input).
NormalImage read_normal_image(const std::filesystem::path& path, ImageHeader& header_out);

// ---------------------------------------------------------------------------------------------
// Files (`kiln eval`)

struct NormalEvalRequest {
  std::filesystem::path mesh_path;
  int uv_set = 0;
  std::string node;
  bool recompute_tangents = false;
  std::filesystem::path map_path;                  // EXR, PNG (8/16-bit), ...: the first three channels (R G B)
  std::optional<NormalSpace> space;                // unset: kiln:space of the file, else tangent
  std::string height;                              // "analytic:NAME"; empty: from the file's kiln:height
  std::optional<double> height_scale;              // unset: kiln:heightScale of the file, else 0.05
  std::optional<bool> invert_height;               // unset: kiln:invertHeight of the file, else off
  std::optional<NormalY> normal_y;                 // unset: kiln:normalY of the file, else up
  std::optional<Encoding> encoding;                // unset: kiln:encoding of the file, else unorm
  std::optional<Bitangent> bitangent;              // unset: kiln:bitangent of the file, else vertex
  int expected_width = 0, expected_height = 0;     // > 0: the map must have this size
  int threads = 0;
};

struct NormalEvalResult {
  std::string map;
  int width = 0, height = 0;
  std::uint64_t triangles = 0;
  std::string field;             // "analytic:sines"
  double height_scale = 0.0;
  bool invert_height = false;
  NormalDecode decode;
  // Where each setting came from: "option", "file" (a kiln:* header attribute) or "default".
  std::string height_scale_from, normal_y_from, encoding_from, bitangent_from, space_from;
  NormalEvalStats stats;
};

std::expected<NormalEvalResult, Error> evaluate_normal_map(const NormalEvalRequest& request);
std::string normal_eval_json(const NormalEvalResult& result);

// `kiln analytic`: writes the field sampled at the texel centres of a width x height image, atomically:
// a float EXR (one channel Y) or a 16-bit grey PNG holding round(h * 65535) clamped to [0, 65535].
struct AnalyticImageRequest {
  AnalyticField field = AnalyticField::sines;
  int width = 1024, height = 1024;  // 1..32768 each
  std::filesystem::path output;     // .exr or .png
  Compression compression = Compression::zip;  // EXR only
};
std::expected<std::uint64_t, Error> write_analytic_image(const AnalyticImageRequest& request);

}  // namespace kiln
