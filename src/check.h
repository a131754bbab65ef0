// check: `kiln check`, a verdict on a normal map (tangent, object or world space) baked from a height map on a mesh
// (docs/conventions.md, "kiln check"). Two measures, both independent of the bake's code:
//  - per texel: the map decoded the engine way (src/normal_eval.cpp's decoder and texel-to-triangle
//    rule, in double) against the normal of the displaced surface from the bump formula with h_u, h_v
//    of the height map by the 8th-order central difference, in double on the CPU;
//  - in rendered views (src/preview.cpp): the mesh lit with the normal map against the displaced mesh
//    lit with its geometric normals, from several angles, mean absolute difference of linear values.
#pragma once

#include <cstdint>
#include <expected>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "kiln/kiln.h"
#include "normal_eval.h"

namespace kiln {

// Default thresholds (docs/conventions.md, "kiln check", says how they were chosen).
inline constexpr double kCheckMaxMeanDeg = 1.0;
inline constexpr double kCheckMaxP99Deg = 4.0;
inline constexpr double kCheckMaxViewDiff = 0.02;

struct CheckRequest {
  std::filesystem::path mesh_path;
  int uv_set = 0;
  std::string node;
  bool recompute_tangents = false;
  std::filesystem::path normal_path;
  NormalSpace space = NormalSpace::tangent;  // the map's (--normal-ts, --normal-os, --normal-ws)
  std::filesystem::path height_path;
  std::optional<double> height_scale;    // unset: the map's kiln:heightScale, else 0.05
  std::optional<bool> invert_height;     // unset: the map's kiln:invertHeight, else off
  std::optional<NormalY> normal_y;       // unset: the map's kiln:normalY, else up
  std::optional<Encoding> encoding;      // unset: the map's kiln:encoding, else unorm
  std::optional<Bitangent> bitangent;    // unset: the map's kiln:bitangent, else vertex
  std::optional<Wrap> wrap;              // unset: the map's kiln:wrap, else repeat
  std::optional<int> samples;            // the truth's sample points a texel (1, 4, 9, 16); unset: the
                                         //   map's kiln:samples, else 1
  double max_mean_deg = kCheckMaxMeanDeg;
  double max_p99_deg = kCheckMaxP99Deg;
  int views = 4;                         // rendered views (0: none, no device needed)
  int view_size = 192;                   // pixels per side of each view
  double max_view_diff = kCheckMaxViewDiff;
  std::filesystem::path report;          // JSON; "" none
  std::filesystem::path heatmap;         // PNG of the per-texel angle; "" none
  std::string device;
  bool validate = false;
  int threads = 0;
};

struct CheckView {
  double yaw_deg = 0, pitch_deg = 0;
  double mean_abs = 0;       // over pixels both renders cover, linear RGB
  std::uint64_t pixels = 0;  // compared
};

struct CheckResult {
  std::string map, height;
  int width = 0, height_width = 0, height_height = 0, map_height = 0;
  std::uint64_t triangles = 0;
  double height_scale = 0;
  bool invert_height = false;
  NormalDecode decode;
  int samples = 1;           // the truth's sample points a texel
  NormalEvalStats texels;    // the per-texel angles
  std::vector<CheckView> views;
  double views_mean_abs = 0;
  double views_seconds = 0;  // wall time of the views (geometry, renders, comparison)
  double max_mean_deg = 0, max_p99_deg = 0, max_view_diff = 0;
  bool pass = false;
  std::vector<std::string> failures;  // which figure is over which threshold
  std::string device_name;
  double seconds = 0;
  std::vector<std::string> validation_messages;
};

std::expected<CheckResult, Error> run_check(const CheckRequest& request);
std::string check_json(const CheckResult& result);

}  // namespace kiln
