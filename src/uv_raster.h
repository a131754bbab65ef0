// uv_raster: the device stage that rasterizes a mesh's UV layout (docs/conventions.md, "UV rasterization
// and frames"). A coverage pass finds, for every sample point of every texel, the triangle that owns it
// (exact integer edge tests, top-left rule, lowest index wins); then shading passes turn each texel's
// owners into its values. The frames map (for every texel, the surface point the texture shows there:
// world position, shading normal, MikkTSpace tangent, and the covered fraction of its samples) is the
// first such pass; others (normal maps, solid textures) plug in through ShadingPass without changing
// this stage, and several share one coverage. Triangles are binned on the host into square tiles; only
// tiles some triangle touches are dispatched, band by band within the device's buffer limits.
// Background texels near islands are then filled from the nearest covered texel by jump flooding
// (Rong & Tan 2006) on the device.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <new>
#include <utility>
#include <span>
#include <vector>

#include <glm/vec2.hpp>

#include "shaders.h"
#include "vk_context.h"

namespace kiln {

// One triangle of the atlas, corners in order.
struct RasterTriangle {
  float uv[3][2];        // glTF UVs (v = 0 at the top of the image)
  float position[3][3];  // world space
  float normal[3][3];    // world space, unit (flat normals already filled in by the caller)
  float tangent[3][4];   // world space xyz, w = +-1 (per corner, MikkTSpace)
};

// Zeroed memory that is never written to zero it: fresh pages from the kernel are zero (calloc below
// 1 MiB; above, an anonymous mapping with transparent huge pages requested, so that first touch costs a
// fault per 2 MiB instead of per 4 KiB), and elements are default-initialized, not value-initialized.
// A 4096^2 frames map is 805 MB: zero-filling it cost 0.45 s of a bake. resize() of an empty vector
// gives zeros; growing one that was shrunk leaves the regrown elements unspecified.
template <class T>
struct ZeroedAllocator {
  using value_type = T;
  ZeroedAllocator() = default;
  template <class U>
  ZeroedAllocator(const ZeroedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocate_zeroed(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { free_zeroed(p, n * sizeof(T)); }
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-initialization: no store
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  friend bool operator==(const ZeroedAllocator&, const ZeroedAllocator&) { return true; }

  static void* allocate_zeroed(std::size_t bytes);  // throws std::bad_alloc
  static void free_zeroed(void* p, std::size_t bytes) noexcept;
};

using TexelVector = std::vector<float, ZeroedAllocator<float>>;

// `count` zeroed floats already touched (their page faults taken here): memory for
// FrameOptions::prepared_map, made on a thread that would otherwise wait.
TexelVector touched_texels(std::size_t count);

// The largest padding a FrameOptions::band_sink takes: the exact search's (docs/conventions.md), whose
// result does not depend on how the image is cut into windows.
inline constexpr int kMaxStreamedPadding = 32;

struct FrameOptions {
  int width = 1024, height = 1024;  // texels, 1..32768 each
  int samples = 1;                  // 1, 4, 9, 16: a sqrt(N) x sqrt(N) grid of sub-texel points
  int padding = 16;                 // texels (Euclidean, between texel centres); -1 = "all"; 0 = none
  int max_tile = 8;                 // texels per side of a raster tile (binning granularity), 1..4096;
                                    //   8 (one workgroup) measured fastest (docs/benchmarks.md)
  std::int64_t max_band_texels = 0;  // texels per device band; 0: the default (512 Ki), capped by the
                                     //   device's limits. Small values exercise band seams in tests.
  // With a single shading pass, that pass finds its texels' owners itself: no coverage pass, no owner
  // map written and read back (on lavapipe 0.1 s of 0.6 at 4096^2, docs/benchmarks.md). The owners are
  // the same either way (one walk, common/coverage.glsl); false forces the separate pass (tests).
  bool fuse_coverage = true;
  // When set and of the first pass's map size (width x height x its map floats), zeroed, that memory
  // becomes the first pass's map: a caller can allocate and touch it on another core while it reads its
  // inputs (fresh pages cost their first touch: 0.1 s for a 2048^2 normal map on the 2-core VMs). With a
  // band sink and a padding: the ring's memory, when at least streamed_ring_floats.
  TexelVector* prepared_map = nullptr;
  // When set, bin_triangles' result for the same triangles and options (width, height, samples and tile,
  // checked): the raster takes its tile lists (moving them out) instead of binning again, so that a
  // caller can bin on a core that would otherwise wait for the device to start.
  struct RasterBins* bins = nullptr;
  // When set (one shading pass keeping plain floats, no background, padding 0..kMaxStreamedPadding): the
  // map is not kept; the rows, whole (the pass's map floats a texel, zero where no tile was dispatched),
  // go to band_sink(y0, rows, texels) in increasing y as they become final, while the device computes the
  // next band: without padding each band as it finishes, with padding each window of rows (as tall as
  // the whole-map padding's windows) once the bands below it have finished and its padding ran, the rows
  // kept meanwhile in a ring of a window, its halo and a band or two (streamed_ring_floats: the whole
  // image up to about 2048^2). A caller writes its file as the image grows, without the image's memory.
  // The returned map is empty.
  std::function<void(int y0, int rows, const float* texels)> band_sink;
  // Throws the error for triangle `index` (of the triangles given) that cannot be rasterized, `what`
  // saying why: the caller names its file, mesh and primitive (triangle_failure in gltf_scene.h).
  // Unset: "triangle INDEX what".
  std::function<void(std::size_t index, const std::string& what)> bad_triangle;
};

// The floats a band sink's ring of rows holds at most (FrameOptions::band_sink with a padding; 0 without
// one), at `floats_per_texel`: a caller's FrameOptions::prepared_map of at least this size is the ring.
std::size_t streamed_ring_floats(const FrameOptions& options, int floats_per_texel);

// The host's half of a raster (each triangle's setup and texel box, each tile's list of the triangles
// that may cover it, in index order), which needs no device: FrameOptions::bins. Throws Failure (a
// triangle that cannot be rasterized: FrameOptions::bad_triangle).
struct RasterBinsDeleter {
  void operator()(RasterBins* bins) const noexcept;
};
using RasterBinsPtr = std::unique_ptr<RasterBins, RasterBinsDeleter>;
RasterBinsPtr bin_triangles(std::span<const RasterTriangle> triangles, const FrameOptions& options);

struct FrameStats {
  std::uint64_t covered_texels = 0;  // texels with mask > 0
  int tiles_total = 0;               // tiles of the image
  int tiles_dispatched = 0;          // tiles at least one triangle's UV bounding box touches
  double device_seconds = -1;        // sum of the stage's dispatch times (device timestamps); -1 unsupported
  double coverage_seconds = -1;      //   of which the coverage pass (0 when fused)
  double shading_seconds = -1;       //   and the shading passes (the rest is padding)
  bool fused_coverage = false;       // the single shading pass found its owners itself
  bool all_small = false;            // every triangle's edge functions fit int32 (KILN_SPEC_ALL_SMALL)
  double host_seconds = 0;           // wall time of the call
};


// One shading pass's result, row-major, `floats_per_texel` floats per texel. Texels no sample hits, and
// that padding does not fill, hold the pass's background (ShadingPass::background), zeros without one. For the frames pass: 12 floats, P.xyz N.xyz T.xyzw mask and
// a 12th float that is always 0 (so that a texel is three aligned vec4).
struct FrameMap {
  int width = 0, height = 0;
  int floats_per_texel = 12;
  // 16-bit codes instead of floats (ShadingPass::map_codes): code c of texel t is the std::uint16_t at
  // byte 4 * floats_per_texel * t + 2 * c of `texels`.
  bool codes = false;
  TexelVector texels;
  FrameStats stats;  // the same for every pass of one rasterize_and_shade
};

// How a map keeps one output float in 16 bits (ShadingPass::map_codes).
enum class MapCode : std::uint8_t { half, integer };

// The floats of a map texel that keeps `kept` values: one each, or with codes two to a float.
constexpr int map_texel_floats(int kept, bool codes) { return codes ? (kept + 1) / 2 : kept; }

// Where a shading pass's tail starts in its output (ShadingPass::tail_floats): after the band's
// `texel_floats` floats of texels, rounded up to a multiple of 4 (a vec4; compute/common/solid_atlas_main.glsl
// rounds alike).
constexpr std::size_t shading_tail_start(std::size_t texel_floats) { return (texel_floats + 3) / 4 * 4; }

// A span of dispatched texels as a shading pass wrote them (ShadingPass::on_texels).
struct TexelSpan {
  int y = 0, x0 = 0, count = 0;    // texels [x0, x0 + count) of image row y
  const float* texels = nullptr;   // their output, output_floats each
  int band_y0 = 0, band_rows = 0;  // the band holding the row
  const float* tail = nullptr;     // the band's tail (ShadingPass::tail_floats), nullptr without one
};

// The most push words a shading pass may have of its own: 32 bytes of header + 96 = the 128 bytes of push
// constants every Vulkan device has.
inline constexpr std::size_t kMaxShadingPushWords = 24;

// A shading pass: a compute shader run once per texel of the dispatched tiles after the coverage pass,
// reading each sample's owner triangle and writing `output_floats` floats per texel. The shader's
// bindings, push constants and helpers are those of compute/common/shading_pass.glsl (layouts.h,
// "Shading passes"); compute/uv_raster_frames.comp is the model.
struct ShadingPass {
  ShaderId shader = ShaderId::uv_raster_frames;
  // When non-empty, this SPIR-V instead of `shader` (a user pattern compiled at run time); it must
  // outlive the call.
  std::span<const std::uint32_t> spirv;
  // Specialization constants besides KILN_SPEC_SAMPLES_PER_AXIS (id 0, set by the stage): use ids >= 1.
  std::vector<SpecializationConstant> constants;
  // The pass's own push constants, after UvRasterPush (from byte sizeof(UvRasterPush); the shader
  // declares them with KILN_SHADING_PUSH_TAIL, compute/common/shading_pass.glsl), at most
  // kMaxShadingPushWords: values that change from bake to bake and would, as specialization constants,
  // make every new value a new pipeline (the driver's first compile of it).
  std::vector<std::uint32_t> push_words;
  int output_floats = 12;     // floats per texel of its result (the stride of binding 3), 1..64
  int attribute_texels = 9;   // rgba32f texels per triangle at binding 1 (0: none)
  // Fills the attribute texels of global triangle `triangle` (only triangles of the band are asked;
  // `texels` points at attribute_texels zeroed texels of mapped memory). Called from the calling thread.
  std::function<void(std::size_t triangle, float (*texels)[4])> fill_attributes;
  // Which float of a triangle's attributes (texel * 4 + component) the rasterizer sets, after
  // fill_attributes, to |1 / 2A| of its snapped UV triangle, for owner_barycentrics
  // (compute/common/shading_pass.glsl): a pass that declares it reads no setup when the bake is fused
  // and every triangle small. -1: none (the pass loads setups).
  int inverse_area_float = -1;
  // Optional per-band input at binding 4 (an rgba32f texel buffer): its size in texels for image rows
  // [y0, y1) and a filler writing them. Both empty: binding 4 is a 1-texel dummy.
  std::function<std::size_t(int y0, int y1)> extra_texels;
  std::function<void(int y0, int y1, float* texels)> fill_extra;
  // Which float of a texel says "covered" (> 0 exactly where some sample is covered). The first pass's
  // gives the stats and padding's seeds; padded texels of every pass have it 0.
  int mask_channel = 10;
  // The leading floats of each texel kept in the pass's FrameMap (and padded): 0 keeps all
  // output_floats. The rest (per-texel figures, say) reach only `on_texels`: a map holds less memory.
  int map_floats = 0;
  // When non-empty, one entry per kept float: the map holds 16-bit codes, two to a float (half the
  // memory): MapCode::half keeps the value's half bits (exact when the shader rounded it to a half
  // already), MapCode::integer the value as an integer 0..65535. The mask channel's code must be half.
  std::vector<MapCode> map_codes;
  // The map's value at texels of tiles no triangle touches (never dispatched): the leading map floats of
  // what the shader writes for a texel with no covered sample (its mask 0). Empty: zeros.
  std::vector<float> background;
  // Optional floats after the band's texels in its output buffer, for a band of `rows` rows: data the
  // pass writes for a few texels only (on a lattice, say), which reaches only `on_texels`. The shader
  // finds it at float shading_tail_start(p.band_rows * p.width * output_floats) of its output (a 16-byte
  // boundary, so that it may store vec4s there). Empty: none.
  std::function<std::size_t(int rows)> tail_floats;
  // Called, when set, with the full output of every dispatched texel span before padding, bands in
  // increasing order, from the calling thread: for statistics of covered texels without keeping them.
  std::function<void(const TexelSpan& span)> on_texels;
};

// Offsets of the channels inside one 12-float texel of a FrameMap.
inline constexpr int kFramePosition = 0;
inline constexpr int kFrameNormal = 3;
inline constexpr int kFrameTangent = 6;
inline constexpr int kFrameMask = 10;
inline constexpr int kFrameFloats = 12;

// Rasterizes `triangles` (their index is their priority where UV islands overlap: the lowest wins) once
// and runs every pass of `passes` on the coverage; returns one width x height map per pass, in order,
// each padded as options.padding says. Throws Failure: ErrorCode::usage for options or passes out of
// range, ErrorCode::input for a triangle touching the texture with a non-finite value or a UV too far
// outside it to rasterize exactly, ErrorCode::device for device errors and for padding windows beyond
// the device's texel-buffer limit.
std::vector<FrameMap> rasterize_and_shade(VulkanContext& context, std::span<const RasterTriangle> triangles,
                                          const FrameOptions& options, std::span<const ShadingPass> passes);

// The frames pass (compute/uv_raster_frames.comp) of `triangles`, which must outlive its use.
ShadingPass frames_pass(std::span<const RasterTriangle> triangles);

// The compute pipeline rasterize_and_shade uses for `pass` at `samples` (fused: the pass finds its own
// owners, as a single pass does by default), created now and kept by the context, so that a bake can
// have it compiled on another thread while it reads its inputs.
// all_small: every triangle with a setup is KILN_RASTER_SMALL (KILN_SPEC_ALL_SMALL; rasterize_and_shade
// decides it from the setups, a caller preparing the pipeline ahead from uv_triangles_small).
ComputePipeline shading_pipeline(VulkanContext& context, const ShadingPass& pass, int samples, bool fused = true,
                                 bool all_small = false);

// Whether every triangle (indices, three a triangle, into uvs) that a width x height raster of
// max_tile-texel tiles (FrameOptions::max_tile) would set up has the small edge functions: the same
// snapping and test as the rasterizer's own setup, from the UVs alone (they reach the rasterizer as
// floats), so that a pipeline prepared from it is the one the bake uses. False for an index or UV the
// rasterizer would refuse.
bool uv_triangles_small(std::span<const glm::dvec2> uvs, std::span<const std::uint32_t> indices, int width,
                        int height, int max_tile);

// rasterize_and_shade with the frames pass alone.
FrameMap bake_frames(VulkanContext& context, std::span<const RasterTriangle> triangles, const FrameOptions& options);

}  // namespace kiln
