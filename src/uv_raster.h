// uv_raster: the device stage that rasterizes a mesh's UV layout into a frames map: for every texel, the
// surface point the texture shows there (world position, shading normal, MikkTSpace tangent) and the
// fraction of its sample points the surface covers (docs/conventions.md, "UV rasterization and frames").
// Triangles are binned on the host into square tiles; only tiles some triangle touches are dispatched,
// band by band within the device's buffer limits. Background texels near islands are then filled from
// the nearest covered texel by jump flooding (Rong & Tan 2006) on the device.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "vk_context.h"

namespace kiln {

// One triangle of the atlas, corners in order.
struct RasterTriangle {
  float uv[3][2];        // glTF UVs (v = 0 at the top of the image)
  float position[3][3];  // world space
  float normal[3][3];    // world space, unit (flat normals already filled in by the caller)
  float tangent[3][4];   // world space xyz, w = +-1 (per corner, MikkTSpace)
};

struct FrameOptions {
  int width = 1024, height = 1024;  // texels, 1..32768 each
  int samples = 1;                  // 1, 4, 9, 16: a sqrt(N) x sqrt(N) grid of sub-texel points
  int padding = 16;                 // texels (Euclidean, between texel centres); -1 = "all"; 0 = none
  int max_tile = 64;                // texels per side of a raster tile (binning granularity), 1..4096
  std::int64_t max_band_texels = 0;  // texels per device band; 0: the default (512 Ki), capped by the
                                     //   device's limits. Small values exercise band seams in tests.
};

struct FrameStats {
  std::uint64_t covered_texels = 0;  // texels with mask > 0
  int tiles_total = 0;               // tiles of the image
  int tiles_dispatched = 0;          // tiles at least one triangle's UV bounding box touches
  double device_seconds = -1;        // sum of the stage's dispatch times (device timestamps); -1 unsupported
  double host_seconds = 0;           // wall time of bake_frames
};

// Texels of the frames map, row-major, 12 floats each: P.xyz N.xyz T.xyzw mask and a 12th float that is
// always 0 (so that a texel is three aligned vec4). Uncovered, unpadded texels are all zero.
struct FrameMap {
  int width = 0, height = 0;
  std::vector<float> texels;
  FrameStats stats;
};

// Offsets of the channels inside one 12-float texel of a FrameMap.
inline constexpr int kFramePosition = 0;
inline constexpr int kFrameNormal = 3;
inline constexpr int kFrameTangent = 6;
inline constexpr int kFrameMask = 10;
inline constexpr int kFrameFloats = 12;

// Rasterizes `triangles` (their index is their priority where UV islands overlap: the lowest wins) into
// a width x height frames map. Throws Failure: ErrorCode::usage for options out of range,
// ErrorCode::input for a triangle touching the texture with a non-finite value or a UV too far outside
// it to rasterize exactly, ErrorCode::device for device errors and for padding windows beyond the
// device's texel-buffer limit.
FrameMap bake_frames(VulkanContext& context, std::span<const RasterTriangle> triangles, const FrameOptions& options);

}  // namespace kiln
