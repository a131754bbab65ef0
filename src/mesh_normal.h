// mesh_normal: normal maps of a mesh (docs/conventions.md, "Normal maps on a mesh"): the scene's
// triangles rasterized in UV space (uv_raster), then the mesh normal shading pass
// (compute/mesh_normal.comp) on the height derivatives (height_derivatives), in one pass for the
// tangent-space and the object-space map, with every error figure of the report.
#pragma once

#include <optional>
#include <vector>

#include "gltf_scene.h"
#include "gltf_writer.h"
#include "height_derivatives.h"
#include "kiln/kiln.h"
#include "uv_raster.h"
#include "vk_context.h"

namespace kiln {

// How a map's values are stored: they are rounded on the device to exactly what the file holds.
enum class StoredFormat { float32, half, unorm16 };

struct MeshNormalJob {
  const Scene* scene = nullptr;
  const std::vector<PrimitiveFrames>* frames = nullptr;
  HeightSource height;
  int width = 0, height_texels = 0;  // the output's size
  int samples = 1;
  int padding = 16;
  StoredFormat ts_format = StoredFormat::half;
  StoredFormat os_format = StoredFormat::half;
  NormalY normal_y = NormalY::up;
  Encoding encoding = Encoding::unorm;
  Bitangent bitangent = Bitangent::vertex;
  bool want_os = true;               // false: the object-space values are not computed (map: 4 floats)
  bool os_world = false;             // the object-space slot holds world-space normals (--normal-ws)
  std::int64_t max_band_texels = 0;  // 0: the raster's default
  TexelVector* prepared_map = nullptr;  // FrameOptions::prepared_map (prepare_normal_map)
  // At the height map's own size and 4 or 16 samples, a texel's samples read the 3 x 3 derivative window
  // around it once (KILN_MN_SPEC_ALIGNED); false takes the general per-sample path (tests: same bits).
  bool aligned_window = true;
  // The map in 16-bit codes (FrameMap::codes: half bits, or the integer of a unorm16 value), half the
  // memory of floats: for outputs that are all half or unorm16 (the stored values are exact then).
  bool compact_map = false;
  // FrameOptions::fuse_coverage: false runs the coverage pass and takes barycentrics from the setups
  // (tests: the same bits as the walk's edge functions).
  bool fuse_coverage = true;
};

// Zeroed, touched memory for the map of a width x height bake (FrameOptions::prepared_map), for a thread
// to prepare while the caller reads its inputs.
TexelVector prepare_normal_map(int width, int height, bool want_os, bool compact);

struct MeshNormalStats {
  AngleStats ts_loss, os_loss;         // what each file loses (docs/conventions.md, "Error figures")
  AngleStats discretization;           // the filter against the 8th-order reference stencil
  std::optional<AngleStats> ts_truth;  // the tangent-space file against the analytic truth
  std::optional<AngleStats> os_truth;
  std::uint64_t covered_texels = 0;
  std::uint64_t singular_bump_texels = 0;   // kept the smooth normal somewhere: bump determinant ~ 0
  std::uint64_t singular_frame_texels = 0;  // kept +z somewhere: [T B N] singular
  std::uint64_t degenerate_triangles = 0;   // zero area or zero UV area
  FrameStats raster;
};

// The shading pass's result: KILN_MN_MAP_FLOATS_TS or _OS floats a texel (compute/mesh_normal_layout.h):
// tangent-space stored values, mask + 2 * flags, then the object-space stored values; with
// MeshNormalJob::compact_map, the same values as 16-bit codes (FrameMap::codes).
struct MeshNormalMap {
  FrameMap map;
  MeshNormalStats stats;
};

// Throws Failure.
MeshNormalMap bake_mesh_normals(VulkanContext& context, const MeshNormalJob& job);

// Compiles (and leaves in `context`) the pipeline bake_mesh_normals will use for a job with these
// options, sizes and samples (its scene and frames are not read): for another thread to run while the
// inputs are read. all_small: uv_triangles_small of the scene at the job's size (the rasterizer's
// KILN_SPEC_ALL_SMALL). A job that differs needs its own pipeline, made then.
void prepare_mesh_normal_pipeline(VulkanContext& context, const MeshNormalJob& job, bool all_small);

// The unit quad (docs/conventions.md) as a one-primitive scene, for bakes without a mesh that need the
// mesh stage (analytic heights, the wide filters, object-space maps, supersampling).
Scene unit_quad_scene();

// Texel values of channels [first, first + 3) of `map` for rows [y0, y0 + rows), converted to what the
// writer takes: half bits, floats or 16-bit integers, 3 per texel.
void extract_rgb(const FrameMap& map, int first, StoredFormat format, int y0, int rows, std::vector<std::uint8_t>& out);

}  // namespace kiln
