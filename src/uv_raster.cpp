// uv_raster: a mesh's UV layout -> owner map (coverage, compute/uv_raster.comp) -> shading passes (the
// frames, compute/uv_raster_frames.comp, and any other ShadingPass) on the device, then padding by an
// exact two-pass search or jump flooding (compute/uv_raster_jfa.comp). The rules are docs/conventions.md,
// "UV rasterization and frames"; tests/raster_reference.cpp is their independent CPU implementation.
//
// The host snaps each triangle's UVs to the 1/768-texel grid, derives its tie flags (top-left rule) and
// its texel box, and bins it into square tiles by that box. Bands of whole rows are rasterized in turn
// (two slots, so that the host gathers band k + 1 and copies band k - 1 out while the device computes
// band k); each band is one command buffer: the coverage dispatches over the band's non-empty tiles,
// each workgroup reading its tile's list and writing the owners of its texels' samples, a barrier, then
// each shading pass's dispatches over the same tiles. With a single shading pass there is no coverage
// dispatch and no owner map: the pass finds its owners itself (FrameOptions::fuse_coverage). Tiles no
// triangle may cover are never dispatched; their texels take the pass's background value.
#include "uv_raster.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
#include <string>

#include <sys/mman.h>

#include "failure.h"
#include "half_bits.h"
#include "layouts.h"
#include "shaders.h"
#include "stopwatch.h"

namespace kiln {

namespace {
constexpr std::size_t kMappedBytes = std::size_t(1) << 20;  // ZeroedAllocator: mmap from this size on
}

template <class T>
void* ZeroedAllocator<T>::allocate_zeroed(std::size_t bytes) {
  if (bytes < kMappedBytes) {
    void* p = std::calloc(bytes ? bytes : 1, 1);
    if (!p) throw std::bad_alloc();
    return p;
  }
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  // No MADV_HUGEPAGE: with the kernel's default defrag setting ("madvise") that hint makes a fault wait
  // for direct compaction when no huge page is free. Measured here (THP "always"): the 4096^2 map's
  // first touch stalled 200-280 ms in 2 of 3 bakes with it, never without (the kernel still gives huge
  // pages where they are free).
  return p;
}

template <class T>
void ZeroedAllocator<T>::free_zeroed(void* p, std::size_t bytes) noexcept {
  if (!p) return;
  if (bytes < kMappedBytes)
    std::free(p);
  else
    munmap(p, bytes);
}

template struct ZeroedAllocator<float>;

TexelVector touched_texels(std::size_t count) {
  TexelVector texels(count);
  std::memset(texels.data(), 0, texels.size() * sizeof(float));  // the first touch, here
  return texels;
}

namespace {


constexpr int kMaxSide = 32768;  // docs/conventions.md: --max-size is at most 32768
constexpr int kMaxTile = 4096;
// The most turns lavapipe's coverage walk of a tile may take (Rasterizer::gather, walk_bound).
constexpr std::size_t kLavapipeWalkLimit = 16384;
constexpr int kSlots = 2;
// 512 Ki texels (24 MiB of frames) per raster band: large enough that per-band overhead is small,
// small enough that two slots stay far below lavapipe's 2 GiB heap.
constexpr std::int64_t kDefaultBandTexels = std::int64_t(1) << 19;
// Padding windows hold one int per texel in each of two buffers.
constexpr std::int64_t kDefaultPaddingTexels = std::int64_t(1) << 22;
constexpr std::size_t kTexelBytes = 16;  // one rgba32 texel of a texel buffer
static_assert(KILN_FRAME_TEXELS * kTexelBytes == kFrameFloats * sizeof(float));
static_assert(kMaxStreamedPadding == KILN_PAD_SEPARABLE_MAX);
constexpr int kMaxPassFloats = 64;

// What the device needs of one triangle, derived once on the host (layouts.h: two ivec4).
struct TriangleSetup {
  std::int32_t corners[6];  // snapped corners, 1/768 texel
  std::int32_t flags;       // tie bits of edges 0..2, KILN_RASTER_FLIPPED, KILN_RASTER_SMALL
  float inverse_double_area;  // 1 / (twice the signed snapped area)
};
static_assert(sizeof(TriangleSetup) == KILN_RASTER_SETUP_TEXELS * kTexelBytes);

// Inclusive texel bounds x0 y0 x1 y1 of a snapped triangle, clipped to the image.
using TexelBox = std::array<std::int32_t, 4>;

// One item of a tile's list (layouts.h): the triangle's corners in the order that puts its inside on
// the positive side of every edge, with the tie bits of those edges, and its band-local number, so that
// the coverage pass needs two loads and no other record per triangle it tries.
struct ListItem {
  std::int32_t corners[6];
  std::int32_t flags;     // tie bits of the oriented edges 0..2, KILN_RASTER_SMALL, KILN_RASTER_FLIPPED
  std::int32_t triangle;  // band-local
};
static_assert(sizeof(ListItem) == KILN_RASTER_LIST_TEXELS * kTexelBytes);

// The list item of triangle `setup` (band-local number `local`): a clockwise triangle as (c0, c2, c1),
// whose edges are the original ones reversed; edge 0 stays edge 0, edges 1 and 2 trade places.
ListItem list_item(const TriangleSetup& setup, std::int32_t local) {
  ListItem item{};
  const bool flipped = (setup.flags & KILN_RASTER_FLIPPED) != 0;
  const int order[3] = {0, flipped ? 2 : 1, flipped ? 1 : 2};
  for (int c = 0; c < 3; ++c) {
    item.corners[2 * c] = setup.corners[2 * order[c]];
    item.corners[2 * c + 1] = setup.corners[2 * order[c] + 1];
  }
  const int tie[3] = {setup.flags & 1, (setup.flags >> (flipped ? 2 : 1)) & 1, (setup.flags >> (flipped ? 1 : 2)) & 1};
  item.flags = tie[0] | (tie[1] << 1) | (tie[2] << 2) | (setup.flags & (KILN_RASTER_SMALL | KILN_RASTER_FLIPPED));
  item.triangle = local;
  return item;
}

// Edge function k of the oriented triangle `item` at the corner of the rectangle [x0, x1] x [y0, y1]
// (sample coordinates, 1/768 texel) where it is largest (`largest`) or smallest: an edge function is
// linear, so its extremes on the rectangle are at corners, picked by the signs of the edge's direction.
// Exact in int64: corners lie within 2^30 (KILN_RASTER_COORD_LIMIT), so each product is below 2^62.
std::int64_t edge_extreme(const ListItem& item, int k, bool largest, std::int64_t x0, std::int64_t x1, std::int64_t y0,
                          std::int64_t y1) {
  const int from = (k + 1) % 3, to = (k + 2) % 3;
  const std::int64_t fx = item.corners[2 * from], fy = item.corners[2 * from + 1];
  const std::int64_t ex = item.corners[2 * to] - fx, ey = item.corners[2 * to + 1] - fy;
  const std::int64_t y = (ex > 0) == largest ? y1 : y0, x = (ey > 0) == largest ? x0 : x1;
  return ex * (y - fy) - ey * (x - fx);
}

// Whether `item` may cover a sample point of the rectangle: false when some edge function is negative at
// every point of it. A sample is inside only where every edge function is >= 0 (docs/conventions.md), so a
// tile that fails this for a triangle never has that triangle as an owner.
bool may_cover(const ListItem& item, std::int64_t x0, std::int64_t x1, std::int64_t y0, std::int64_t y1) {
  for (int k = 0; k < 3; ++k)
    if (edge_extreme(item, k, true, x0, x1, y0, y1) < 0) return false;
  return true;
}

// Whether `item` covers every sample point of the rectangle: every edge function is > 0 where it is
// smallest (so the tie rule does not matter).
bool covers_all(const ListItem& item, std::int64_t x0, std::int64_t x1, std::int64_t y0, std::int64_t y1) {
  for (int k = 0; k < 3; ++k)
    if (edge_extreme(item, k, false, x0, x1, y0, y1) <= 0) return false;
  return true;
}

// Texels of device output (`floats` apart) to a codes map's texels (`kept` floats apart): one 16-bit code
// per entry of `codes`, two to a float, the rest of the texel's last float zero.
void pack_codes(const std::vector<MapCode>& codes, const float* from, std::size_t floats, std::size_t count, float* to,
                std::size_t kept) {
  // Four halves filling two floats (a tangent-space normal map and its mask): one conversion a texel.
  if (codes.size() == 4 && kept == 2 && std::ranges::all_of(codes, [](MapCode c) { return c == MapCode::half; })) {
    half_bits(from, floats, 4, count, reinterpret_cast<std::uint16_t*>(to));
    return;
  }
  for (std::size_t x = 0; x < count; ++x, from += floats, to += kept) {
    std::uint16_t packed[2 * kMaxPassFloats] = {};
    for (std::size_t c = 0; c < codes.size(); ++c) {
      const float v = from[c];
      packed[c] = codes[c] == MapCode::half ? half_bits(v) : v > 0.0f ? std::uint16_t(std::min(v, 65535.0f)) : 0;
    }
    std::memcpy(to, packed, kept * sizeof(float));
  }
}

// Whether a map texel (its first float at `texel`) is covered: its mask channel > 0.
bool texel_covered(const FrameMap& map, const float* texel, std::size_t mask) {
  if (!map.codes) return texel[mask] > 0.0f;
  std::uint16_t code;
  std::memcpy(&code, reinterpret_cast<const char*>(texel) + 2 * mask, sizeof code);
  return code != 0 && (code & 0x8000) == 0;  // a positive half (the mask is never NaN)
}

void clear_mask(const FrameMap& map, float* texel, std::size_t mask) {
  if (!map.codes) {
    texel[mask] = 0.0f;
    return;
  }
  const std::uint16_t zero = 0;
  std::memcpy(reinterpret_cast<char*>(texel) + 2 * mask, &zero, sizeof zero);
}

// One dispatched tile of a band: its rectangle (image texels) and its list in the band's list array.
struct TileEntry {
  std::int32_t x0, y0, width, height;
  std::int32_t list_first, list_count;
  std::int32_t full;  // 1: the list's first triangle covers every sample of the rectangle (covers_all)
  std::int32_t unused;
};
static_assert(sizeof(TileEntry) == KILN_RASTER_ENTRY_TEXELS * kTexelBytes);

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

bool all_finite(std::span<const float> values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

[[noreturn]] void bad_triangle(const FrameOptions& o, std::size_t index, const std::string& what) {
  if (o.bad_triangle) o.bad_triangle(index, what);
  fail(ErrorCode::input, "", "triangle " + std::to_string(index) + " " + what);
}

// Whether every edge function of a triangle whose snapped corners span [x_min, x_max] x [y_min, y_max]
// (1/768 texel) fits int32 at every sample the device evaluates it at. The coverage walk tests every
// sample of each tile whose list holds the triangle, and those tiles (`tile` texels a side) overlap its
// texel box, so the samples lie within (x_min - 768 tile, x_max + 768 tile): each product of an edge
// function is below rx * ry and the function below 2 * rx * ry (layouts.h, KILN_RASTER_SMALL). A margin
// of one texel, the box alone, let a long sliver's edges wrap a tile away from it (the raster test
// LongSliversCoverOnlyTheirTexels).
bool small_box(std::int64_t x_min, std::int64_t x_max, std::int64_t y_min, std::int64_t y_max, int tile) {
  const std::int64_t margin = std::int64_t(tile) * KILN_RASTER_SUBPIXELS;
  const std::int64_t rx = x_max - x_min + margin, ry = y_max - y_min + margin;
  return rx < (std::int64_t(1) << 31) && ry < (std::int64_t(1) << 31) && 2 * rx * ry < (std::int64_t(1) << 31);
}

// The texels [first, last] along an axis with a sample point (FIRST + m STEP in 1/768 texel, m = S i + a:
// compute/common/raster_setup.glsl) within [lo, hi], a snapped triangle's extent; first > last when no
// sample lies there, and the triangle then covers none.
std::pair<std::int64_t, std::int64_t> sampled_texels(std::int64_t lo, std::int64_t hi, int per_axis) {
  const std::int64_t step = KILN_RASTER_SUBPIXELS / per_axis, first_sample = step / 2;
  const std::int64_t m_lo = -floor_div(first_sample - lo, step);  // the first sample >= lo
  const std::int64_t m_hi = floor_div(hi - first_sample, step);   // the last sample <= hi
  if (m_lo > m_hi) return {1, 0};
  return {floor_div(m_lo, per_axis), floor_div(m_hi, per_axis)};
}

int samples_per_axis(int samples) { return samples == 16 ? 4 : samples == 9 ? 3 : samples == 4 ? 2 : 1; }

void validate(const FrameOptions& o);  // below: throws a usage error for options out of range

// The first and last sample coordinate (1/768 texel) of texels [t0, t1) along an axis with `per_axis`
// samples (shading_pass.glsl's sample_point).
std::pair<std::int64_t, std::int64_t> sample_span(int t0, int t1, int per_axis) {
  const std::int64_t step = KILN_RASTER_SUBPIXELS / per_axis, first = step / 2;
  return {std::int64_t(t0) * KILN_RASTER_SUBPIXELS + first,
          std::int64_t(t1 - 1) * KILN_RASTER_SUBPIXELS + first + (per_axis - 1) * step};
}

// Snaps triangle `index` (docs/conventions.md: corners to the nearest 1/768 texel, halves away from zero)
// and derives its setup. Returns false when it covers no sample: outside the texture, or zero snapped
// area; `box` is empty (box[0] > box[2] or box[1] > box[3]) when its extent holds no sample point.
// A finite UV triangle's corners snapped to 1/768 texel (docs/conventions.md: the nearest, halves away from
// zero): `outside` when its box misses the texture (it covers no sample), `too_far` when it overlaps the
// texture but corner `far` lies beyond the range kiln rasterizes exactly. Shared by the setup and by
// uv_triangles_small, so that the prediction is the setup's decision.
enum class Snap { ok, outside, too_far };
Snap snap_corners(const float (&uv)[3][2], int width, int height, std::int64_t (&corner)[3][2], int& far) {
  // Every sample point lies strictly inside (0, W) x (0, H) texels, at least 1/8 texel from the border.
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  const double size[2] = {double(width), double(height)};
  for (int c = 0; c < 3; ++c)
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], double(uv[c][a]) * size[a]);
      hi[a] = std::max(hi[a], double(uv[c][a]) * size[a]);
    }
  if (hi[0] <= 0 || hi[1] <= 0 || lo[0] >= size[0] || lo[1] >= size[1]) return Snap::outside;
  // The product is exact in double (24 + 15 + 10 bits), so the snapped value is a function of the UV alone.
  for (int c = 0; c < 3; ++c)
    for (int a = 0; a < 2; ++a) {
      const double x = double(uv[c][a]) * size[a] * KILN_RASTER_SUBPIXELS;
      if (std::fabs(x) >= double(KILN_RASTER_COORD_LIMIT) - 1.0) {
        far = c;
        return Snap::too_far;
      }
      corner[c][a] = std::llround(x);
    }
  return Snap::ok;
}

// Twice the signed area in (x right, y down): the sum of the three edge functions at any point.
std::int64_t double_area_of(const std::int64_t (&corner)[3][2]) {
  return (corner[2][0] - corner[1][0]) * (corner[0][1] - corner[1][1]) -
         (corner[2][1] - corner[1][1]) * (corner[0][0] - corner[1][0]);
}

bool setup_triangle(const RasterTriangle& t, std::size_t index, const FrameOptions& o, TriangleSetup& out,
                    TexelBox& box) {
  const int width = o.width, height = o.height, tile = o.max_tile;
  if (!all_finite({&t.uv[0][0], 6})) bad_triangle(o, index, "has a non-finite UV; fix the mesh's TEXCOORD");
  std::int64_t corner[3][2];
  int far = 0;
  const Snap snap = snap_corners(t.uv, width, height, corner, far);
  if (snap == Snap::outside) return false;
  if (snap == Snap::too_far)
    bad_triangle(o, index, "overlaps the texture but its corner " + std::to_string(far) + " lies more than " +
                            std::to_string(KILN_RASTER_COORD_LIMIT / KILN_RASTER_SUBPIXELS) +
                            " texels outside it; kiln rasterizes exactly only UVs within that range");
  if (!all_finite({&t.position[0][0], 9}) || !all_finite({&t.normal[0][0], 9}) ||
      !all_finite({&t.tangent[0][0], 12}))
    bad_triangle(o, index, "has a non-finite position, normal or tangent");

  const std::int64_t double_area = double_area_of(corner);
  if (double_area == 0) return false;  // docs/conventions.md: zero UV area covers nothing
  const bool flipped = double_area < 0;

  out.flags = flipped ? KILN_RASTER_FLIPPED : 0;
  for (int k = 0; k < 3; ++k) {
    // Edge k runs from corner k + 1 to corner k + 2, with the inside on its positive side (reversed for a
    // clockwise triangle). The top-left rule: a sample exactly on it is inside when the sample moved an
    // infinitesimal step right (and, for a horizontal edge, down) enters the triangle: left edges
    // (going up, ey < 0) and top edges (horizontal, going right) include their samples. An edge shared
    // by two triangles runs in opposite directions in the two, so exactly one of them includes it.
    const int from = (k + 1) % 3, to = (k + 2) % 3;
    std::int64_t ex = corner[to][0] - corner[from][0], ey = corner[to][1] - corner[from][1];
    if (flipped) ex = -ex, ey = -ey;
    if (ey < 0 || (ey == 0 && ex > 0)) out.flags |= 1 << k;
  }
  std::int64_t x_min = corner[0][0], x_max = x_min, y_min = corner[0][1], y_max = y_min;
  for (int c = 0; c < 3; ++c) {
    out.corners[2 * c] = std::int32_t(corner[c][0]);
    out.corners[2 * c + 1] = std::int32_t(corner[c][1]);
    x_min = std::min(x_min, corner[c][0]);
    x_max = std::max(x_max, corner[c][0]);
    y_min = std::min(y_min, corner[c][1]);
    y_max = std::max(y_max, corner[c][1]);
  }
  // The texels with a sample point inside the extent: a triangle smaller than the sample spacing (a dense
  // mesh at a low --size) often has none, and then goes into no tile's list.
  const int per_axis = samples_per_axis(o.samples);
  const auto [tx0, tx1] = sampled_texels(x_min, x_max, per_axis);
  const auto [ty0, ty1] = sampled_texels(y_min, y_max, per_axis);
  box[0] = std::int32_t(std::clamp<std::int64_t>(tx0, 0, width - 1));
  box[1] = std::int32_t(std::clamp<std::int64_t>(ty0, 0, height - 1));
  box[2] = std::int32_t(std::clamp<std::int64_t>(tx1, 0, width - 1));
  box[3] = std::int32_t(std::clamp<std::int64_t>(ty1, 0, height - 1));
  if (tx0 > tx1 || ty0 > ty1 || tx0 > width - 1 || tx1 < 0 || ty0 > height - 1 || ty1 < 0) box = {1, 1, 0, 0};
  // Signed, so that the barycentrics E_k / 2A of an inside sample are >= 0 either way round.
  out.inverse_double_area = float(1.0 / double(double_area));
  if (small_box(x_min, x_max, y_min, y_max, tile)) out.flags |= KILN_RASTER_SMALL;
  return true;
}

// A shading pass's buffers in one slot.
struct PassSlot {
  SharedBuffer attributes;  // attribute_texels per band-local triangle (rgba32f texel buffer)
  SharedBuffer extra;       // the pass's extra input for the band's rows (rgba32f texel buffer)
  SharedBuffer output;      // output_floats per texel of the band (a storage buffer)
  std::size_t attribute_capacity = 0, extra_capacity = 0;  // in texels
  std::size_t attribute_used = 0, extra_used = 0;
  VkDescriptorSet set = VK_NULL_HANDLE;
};

struct RasterSlot {
  SharedBuffer input;  // entries, setup, lists (layouts.h)
  Buffer owners;       // the band's owner map (r32i texel buffer; only the device touches it)
  std::size_t input_texels = 0;
  VkDescriptorSet coverage_set = VK_NULL_HANDLE;
  std::vector<PassSlot> passes;
  bool sets_stale = true;  // a buffer was (re)created since the descriptor sets were written
  VkCommandBuffer commands = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  int band = -1;  // the band it holds, -1 when free
  int y0 = 0;
  std::vector<TileEntry> entries;
};

class Rasterizer {
 public:
  Rasterizer(VulkanContext& context, std::span<const RasterTriangle> triangles, const FrameOptions& options,
             std::span<const ShadingPass> passes)
      : context_(context), triangles_(triangles), o_(options), passes_(passes) {
    staged_ = wants_staging(context.device_info());
    texel_limit_ = context.device_info().max_texel_buffer_elements;
    if (context.device_info().driver_name == "llvmpipe") walk_limit_ = kLavapipeWalkLimit;
  }
  ~Rasterizer() {
    vkDeviceWaitIdle(context_.device());
    for (RasterSlot& s : slots_) {
      free_sets(s);
      if (s.commands) context_.free(s.commands);
      context_.destroy_fence(s.fence);
    }
    for (VkDescriptorSet set : jfa_sets_)
      if (set) context_.free(set);
    if (jfa_commands_) context_.free(jfa_commands_);
    context_.destroy_fence(jfa_fence_);
    context_.destroy(coverage_);
    for (ComputePipeline& p : shading_) context_.destroy(p);
    context_.destroy(jfa_);
    context_.destroy(pad_columns_);
    context_.destroy(pad_rows_);
  }

  std::vector<FrameMap> run();

 private:
  void bin();
  void gather(RasterSlot& s, int band);
  // The most list items (bin_triangles_[first, last)) a walk of tile `e` may try, or more than walk_limit_:
  // the furthest, over the tile's samples, of the first triangle holding the sample strictly inside (its
  // owner is that one or an earlier one), the whole list where a sample has none.
  std::size_t walk_bound(std::size_t first, std::size_t last, const TileEntry& e) const;
  void write_sets(RasterSlot& s);
  void free_sets(RasterSlot& s);
  void record(RasterSlot& s, int band_rows);
  void finish(RasterSlot& s, std::vector<FrameMap>& maps);

  // Padding (below): one window of rows, its halo and the rectangles of its near tiles to compute.
  struct PadWindow {
    int y0, y1, wy0, wy1;  // the rows it pads, [y0, y1), and the rows its flood reads, [wy0, wy1)
    std::vector<std::array<std::int32_t, 4>> rects;  // x0, window row r0, width, height
    int max_width = 0, max_height = 0;
  };
  void pad(std::vector<FrameMap>& maps);
  void mark_near_tiles(int end);
  bool tile_row_near(int by) const;
  void add_window_rects(PadWindow& w) const;
  void prepare_padding(std::int64_t window_rows, std::size_t max_rects);
  void pad_window(const PadWindow& w, std::vector<FrameMap>& maps);
  float* map_texel(std::vector<FrameMap>& maps, std::size_t k, int y, int x);
  void start_streamed_padding();
  void reserve_ring_rows(int y_end) const;
  void ring_zero_rows(std::vector<FrameMap>& maps, int until);
  void run_ready_windows(std::vector<FrameMap>& maps);
  // The floats of `pass`'s output buffer for a band of `rows` rows: its texels, then its tail.
  std::size_t output_floats(const ShadingPass& pass, int rows) const {
    const std::size_t texels = std::size_t(rows) * std::size_t(o_.width) * std::size_t(pass.output_floats);
    return pass.tail_floats ? shading_tail_start(texels) + pass.tail_floats(rows) : texels;
  }
  std::pair<std::int64_t, std::int64_t> sample_span(int t0, int t1) const {
    return kiln::sample_span(t0, t1, samples_per_axis_);
  }

  VulkanContext& context_;
  std::span<const RasterTriangle> triangles_;
  const FrameOptions& o_;
  std::span<const ShadingPass> passes_;
  bool staged_ = false;
  std::uint64_t texel_limit_ = 0;
  std::size_t walk_limit_ = 0;  // the most turns a tile's walk may take (0: any)
  ComputePipeline coverage_{}, jfa_{}, pad_columns_{}, pad_rows_{};
  std::vector<ComputePipeline> shading_;
  bool fused_ = false;  // one shading pass that finds its owners itself: no coverage pass
  bool all_small_ = true;  // every triangle with a setup is KILN_RASTER_SMALL (KILN_SPEC_ALL_SMALL)

  std::vector<TriangleSetup> setups_;   // per triangle (valid or not)
  std::vector<TexelBox> boxes_;
  std::vector<std::size_t> bin_first_;  // bins_x * bins_y + 1 offsets into bin_triangles_
  std::vector<std::int32_t> bin_triangles_;
  int bins_x_ = 0, bins_y_ = 0;
  int band_rows_ = 0, bands_ = 0;
  int samples_per_axis_ = 1;

  std::array<RasterSlot, kSlots> slots_;
  std::vector<std::int32_t> local_of_, stamp_;  // band-local triangle numbers (gather)
  std::vector<std::int32_t> locals_;
  std::vector<ListItem> lists_;
  // Three timestamps a band: before coverage, after coverage, after shading.
  std::optional<SubmissionClock> clock_;
  double device_seconds_ = 0.0, coverage_seconds_ = 0.0, shading_seconds_ = 0.0;
  std::uint64_t covered_ = 0;
  std::vector<char> partial_tiles_;  // dispatched tiles with a background texel (finish), for padding
  // FrameOptions::band_sink: one band's rows as the sink gets them, and the rows it got so far.
  std::vector<float> band_texels_;
  int sunk_rows_ = 0, sink_floats_ = 0;
  void sink_zero_rows(int until);

  // Padding: the flood's passes and buffers (prepare_padding), the near tiles (mark_near_tiles: rows
  // [0, near_rows_) known), and with a band sink the ring of rows and how far the bands and windows got.
  struct FloodPass {
    const ComputePipeline* pipeline;
    int step;
  };
  std::vector<FloodPass> flood_;
  Buffer pad_a_, pad_b_, pad_upload_, pad_readback_, pad_rects_;
  VkQueryPool pad_queries_ = VK_NULL_HANDLE;
  std::size_t pad_max_rects_ = 0;
  std::int64_t pad_window_rows_ = 0;  // 0 until prepare_padding
  std::vector<char> near_tiles_, rows_near_;
  int near_rows_ = 0, rows_near_done_ = 0, spread_ = 0, halo_ = 0;
  TexelVector ring_;
  int ring_rows_ = 0, stream_rows_ = 0, finished_rows_ = 0;
  std::array<VkDescriptorSet, 2> jfa_sets_{};
  VkCommandBuffer jfa_commands_ = VK_NULL_HANDLE;
  VkFence jfa_fence_ = VK_NULL_HANDLE;
};

}  // namespace

struct RasterBins {
  int width = 0, height = 0, samples = 0, tile = 0;
  std::size_t triangles = 0;
  std::vector<TriangleSetup> setups;  // per triangle (valid or not)
  std::vector<TexelBox> boxes;
  std::vector<std::size_t> first;  // bins_x * bins_y + 1 offsets into `list`
  std::vector<std::int32_t> list;
  int bins_x = 0, bins_y = 0;
  bool all_small = true;  // every triangle with a setup is KILN_RASTER_SMALL
};

void RasterBinsDeleter::operator()(RasterBins* bins) const noexcept { delete bins; }

RasterBinsPtr bin_triangles(std::span<const RasterTriangle> triangles, const FrameOptions& o) {
  validate(o);
  RasterBinsPtr out(new RasterBins());
  RasterBins& r = *out;
  const int W = o.width, H = o.height, T = o.max_tile;
  r.width = W;
  r.height = H;
  r.samples = o.samples;
  r.tile = T;
  r.triangles = triangles.size();
  r.bins_x = (W + T - 1) / T;
  r.bins_y = (H + T - 1) / T;
  r.setups.resize(triangles.size());
  r.boxes.resize(triangles.size());
  r.first.assign(std::size_t(r.bins_x) * r.bins_y + 1, 0);
  const int per_axis = samples_per_axis(o.samples);
  // A triangle goes to the tiles its box touches and it may cover (may_cover: a right triangle's box is
  // half empty), so that the shading pass walks shorter lists; the owners do not change, since a
  // triangle left out covers no sample of the tile.
  auto for_each_tile = [&](std::size_t i, auto&& visit) {
    const TexelBox& b = r.boxes[i];
    const ListItem item = list_item(r.setups[i], 0);
    for (int by = b[1] / T; by <= b[3] / T; ++by) {
      const auto [y0, y1] = sample_span(by * T, std::min(H, by * T + T), per_axis);
      for (int bx = b[0] / T; bx <= b[2] / T; ++bx) {
        const auto [x0, x1] = sample_span(bx * T, std::min(W, bx * T + T), per_axis);
        if (may_cover(item, x0, x1, y0, y1)) visit(std::size_t(by) * r.bins_x + bx);
      }
    }
  };
  // The (triangle, tile) pairs in increasing triangle index, then counted into per-tile lists, so that
  // every list is sorted: the order in which the shader tries them is the priority of
  // docs/conventions.md (the lowest index wins).
  std::vector<std::pair<std::int32_t, std::uint32_t>> pairs;
  pairs.reserve(triangles.size() * 4);
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    if (!setup_triangle(triangles[i], i, o, r.setups[i], r.boxes[i])) continue;
    if (!(r.setups[i].flags & KILN_RASTER_SMALL)) r.all_small = false;  // as uv_triangles_small predicts it
    if (r.boxes[i][0] > r.boxes[i][2] || r.boxes[i][1] > r.boxes[i][3]) continue;  // no sample in its extent
    for_each_tile(i, [&](std::size_t bin) {
      ++r.first[bin + 1];
      pairs.emplace_back(std::int32_t(i), std::uint32_t(bin));
    });
  }
  for (std::size_t k = 1; k < r.first.size(); ++k) r.first[k] += r.first[k - 1];
  r.list.resize(r.first.back());
  std::vector<std::size_t> fill(r.first.begin(), r.first.end() - 1);
  for (const auto& [tri, bin] : pairs) r.list[fill[bin]++] = tri;
  return out;
}

namespace {

// The tile lists of the raster: bin_triangles' (FrameOptions::bins; bins made for other triangles or
// options, or already used, are an internal error), or made here.
void Rasterizer::bin() {
  RasterBinsPtr own;
  RasterBins* r = o_.bins;
  if (r && (r->width != o_.width || r->height != o_.height || r->samples != o_.samples || r->tile != o_.max_tile ||
            r->triangles != triangles_.size() || r->setups.size() != triangles_.size() ||
            r->first.size() != std::size_t(r->bins_x) * std::size_t(r->bins_y) + 1))
    fail(ErrorCode::internal, "", "FrameOptions::bins was binned for other triangles or options");
  if (!r) {
    own = bin_triangles(triangles_, o_);
    r = own.get();
  }
  bins_x_ = r->bins_x;
  bins_y_ = r->bins_y;
  all_small_ = r->all_small;
  setups_ = std::move(r->setups);
  boxes_ = std::move(r->boxes);
  bin_first_ = std::move(r->first);
  bin_triangles_ = std::move(r->list);
  r->setups.clear();  // moved from: a second use fails the check above
  r->first.clear();
  local_of_.assign(triangles_.size(), -1);
  stamp_.assign(triangles_.size(), -1);
}

// Grows `buffer` (idle here) to hold `texels` 16-byte texels, by half again so that a few large bands
// reallocate rarely, with an rgba32 texel view of `format`. Returns whether it was recreated.
bool grow_texel_buffer(VulkanContext& context, SharedBuffer& buffer, std::size_t& capacity, std::size_t texels,
                       std::uint64_t limit, bool staged, VkFormat format) {
  if (texels <= capacity && buffer.host.handle) return false;
  capacity = std::min<std::size_t>(limit, std::max({texels, capacity * 3 / 2, std::size_t(1)}));
  buffer.create(context, capacity * kTexelBytes, staged, true, VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT);
  context.create_texel_view(buffer.gpu(), format);
  return true;
}

std::size_t Rasterizer::walk_bound(std::size_t first, std::size_t last, const TileEntry& e) const {
  const int per_axis = samples_per_axis(o_.samples);
  const std::int64_t step = KILN_RASTER_SUBPIXELS / per_axis, first_sample = step / 2;
  std::size_t needed = 0;
  for (int y = e.y0; y < e.y0 + e.height; ++y)
    for (int x = e.x0; x < e.x0 + e.width; ++x)
      for (int b = 0; b < per_axis; ++b)
        for (int a = 0; a < per_axis; ++a) {
          const std::int64_t sx = std::int64_t(x) * KILN_RASTER_SUBPIXELS + first_sample + a * step;
          const std::int64_t sy = std::int64_t(y) * KILN_RASTER_SUBPIXELS + first_sample + b * step;
          std::size_t k = 0;  // items tried
          while (first + k < last && k <= walk_limit_ &&
                 !covers_all(list_item(setups_[bin_triangles_[first + k]], 0), sx, sx, sy, sy))
            ++k;
          needed = std::max(needed, first + k < last ? k + 1 : last - first);
          if (needed > walk_limit_) return needed;
        }
  return needed;
}

// Writes band `band`'s dispatch entries, the setup of every triangle its tiles list (numbered locally,
// in order of first use), the lists, and every pass's attributes and extra input.
void Rasterizer::gather(RasterSlot& s, int band) {
  const int W = o_.width, H = o_.height, T = o_.max_tile;
  const int y0 = band * band_rows_, y1 = std::min(H, y0 + band_rows_);
  s.entries.clear();
  locals_.clear();
  lists_.clear();
  for (int by = y0 / T; by <= (y1 - 1) / T; ++by)
    for (int bx = 0; bx < bins_x_; ++bx) {
      const std::size_t bin = std::size_t(by) * bins_x_ + bx;
      const std::size_t first = bin_first_[bin], last = bin_first_[bin + 1];
      if (first == last) continue;
      TileEntry e{};
      e.x0 = bx * T;
      e.width = std::min(W, e.x0 + T) - e.x0;
      e.y0 = std::max(y0, by * T);  // a tile taller than the band is cut to it; its list stays valid
      e.height = std::min({y1, by * T + T, H}) - e.y0;
      e.list_first = std::int32_t(lists_.size());
      e.list_count = std::int32_t(last - first);
      const auto [sx0, sx1] = sample_span(e.x0, e.x0 + e.width);
      const auto [sy0, sy1] = sample_span(e.y0, e.y0 + e.height);
      e.full = covers_all(list_item(setups_[bin_triangles_[first]], 0), sx0, sx1, sy0, sy1) ? 1 : 0;
      // lavapipe (gallivm) ends every loop of a shader invocation once its loops have taken 65,535 turns
      // in all, whatever their conditions: a walk longer than that would leave the tile's later triangles
      // untried, silently. The walk stops once every sample has its owner, so a long list whose first
      // triangles own the tile (stacked UV shells) is fine; one that needs more than walk_limit_ turns
      // (far below 65,535, so that the pass's other loops, a user pattern's, keep theirs) is an error.
      if (walk_limit_ > 0 && !e.full && last - first > walk_limit_) {
        const std::size_t needed = walk_bound(first, last, e);
        if (needed > walk_limit_)
          fail(ErrorCode::device, "",
               "the texel tile at (" + std::to_string(e.x0) + ", " + std::to_string(e.y0) + ") of the " +
                   std::to_string(W) + "x" + std::to_string(H) + " atlas needs more than " +
                   std::to_string(walk_limit_) + " of its " + std::to_string(last - first) +
                   " triangles tried (they overlap its samples); on " + context_.device_info().name +
                   " a tile's walk takes at most " + std::to_string(walk_limit_) +
                   " (lavapipe ends a shader's loops after 65,535 turns in all): bake at a larger --size, or on a "
                   "GPU (--device)");
      }
      for (std::size_t k = first; k < last; ++k) {
        const std::int32_t tri = bin_triangles_[k];
        if (stamp_[tri] != band) {
          stamp_[tri] = band;
          local_of_[tri] = std::int32_t(locals_.size());
          locals_.push_back(tri);
        }
        lists_.push_back(list_item(setups_[tri], local_of_[tri]));
      }
      s.entries.push_back(e);
    }
  s.band = band;
  s.y0 = y0;
  if (s.entries.empty()) return;

  auto too_big = [&](std::size_t texels, const std::string& what) {
    if (texels > texel_limit_)
      fail(ErrorCode::device, "",
           "rows " + std::to_string(y0) + ".." + std::to_string(y1 - 1) + " need " + std::to_string(texels) +
               " texels of " + what + ", more than the device's texel-buffer limit (" + std::to_string(texel_limit_) +
               "); use a smaller max tile or a smaller texture");
  };
  const std::size_t entry_texels = s.entries.size() * KILN_RASTER_ENTRY_TEXELS;
  const std::size_t setup_texels = locals_.size() * KILN_RASTER_SETUP_TEXELS;
  const std::size_t total = entry_texels + setup_texels + lists_.size() * KILN_RASTER_LIST_TEXELS;
  too_big(total, "triangle data");
  s.sets_stale |= grow_texel_buffer(context_, s.input, s.input_texels, total, texel_limit_, staged_,
                                    VK_FORMAT_R32G32B32A32_SINT);
  char* out = static_cast<char*>(s.input.host.mapped);
  std::memcpy(out, s.entries.data(), entry_texels * kTexelBytes);
  out += entry_texels * kTexelBytes;
  for (std::int32_t tri : locals_) {
    std::memcpy(out, &setups_[tri], sizeof(TriangleSetup));
    out += sizeof(TriangleSetup);
  }
  std::memcpy(out, lists_.data(), lists_.size() * sizeof(ListItem));
  context_.flush(s.input.host);

  for (std::size_t k = 0; k < passes_.size(); ++k) {
    const ShadingPass& pass = passes_[k];
    PassSlot& ps = s.passes[k];
    ps.attribute_used = locals_.size() * std::size_t(pass.attribute_texels);
    too_big(ps.attribute_used, "shading attributes");
    s.sets_stale |= grow_texel_buffer(context_, ps.attributes, ps.attribute_capacity, ps.attribute_used, texel_limit_,
                                      staged_, VK_FORMAT_R32G32B32A32_SFLOAT);
    if (pass.attribute_texels > 0) {
      auto* texels = static_cast<float(*)[4]>(ps.attributes.host.mapped);
      std::memset(texels, 0, ps.attribute_used * kTexelBytes);
      for (std::int32_t tri : locals_) {
        pass.fill_attributes(std::size_t(tri), texels);
        if (pass.inverse_area_float >= 0)
          texels[pass.inverse_area_float / 4][pass.inverse_area_float % 4] = std::fabs(setups_[tri].inverse_double_area);
        texels += pass.attribute_texels;
      }
      context_.flush(ps.attributes.host);
    }
    ps.extra_used = pass.extra_texels ? pass.extra_texels(y0, y1) : 0;
    too_big(ps.extra_used, "extra shading input");
    s.sets_stale |= grow_texel_buffer(context_, ps.extra, ps.extra_capacity, ps.extra_used, texel_limit_, staged_,
                                      VK_FORMAT_R32G32B32A32_SFLOAT);
    if (ps.extra_used > 0) {
      pass.fill_extra(y0, y1, static_cast<float*>(ps.extra.host.mapped));
      context_.flush(ps.extra.host);
    }
  }
  if (s.sets_stale) write_sets(s);
}

void Rasterizer::free_sets(RasterSlot& s) {
  if (s.coverage_set) context_.free(s.coverage_set);
  s.coverage_set = VK_NULL_HANDLE;
  for (PassSlot& ps : s.passes) {
    if (ps.set) context_.free(ps.set);
    ps.set = VK_NULL_HANDLE;
  }
}

void Rasterizer::write_sets(RasterSlot& s) {
  free_sets(s);
  if (!fused_) {
    const DescriptorResource coverage[] = {{s.input.gpu().view, VK_NULL_HANDLE}, {s.owners.view, VK_NULL_HANDLE}};
    s.coverage_set = context_.allocate_descriptor_set(coverage_, coverage);
  }
  for (std::size_t k = 0; k < passes_.size(); ++k) {
    PassSlot& ps = s.passes[k];
    const DescriptorResource resources[] = {{s.input.gpu().view, VK_NULL_HANDLE},
                                            {ps.attributes.gpu().view, VK_NULL_HANDLE},
                                            {s.owners.view, VK_NULL_HANDLE},
                                            {VK_NULL_HANDLE, ps.output.gpu().handle},
                                            {ps.extra.gpu().view, VK_NULL_HANDLE}};
    ps.set = context_.allocate_descriptor_set(shading_[k], resources);
  }
  s.sets_stale = false;
}

void Rasterizer::record(RasterSlot& s, int band_rows) {
  VkCommandBuffer cb = s.commands;
  begin_commands(cb);
  const std::size_t entry_texels = s.entries.size() * KILN_RASTER_ENTRY_TEXELS;
  const std::size_t setup_texels = locals_.size() * KILN_RASTER_SETUP_TEXELS;
  const std::size_t input_bytes = (entry_texels + setup_texels) * kTexelBytes + lists_.size() * sizeof(ListItem);
  const std::uint32_t band = std::uint32_t(s.band);
  clock_->record_reset(cb, band);
  record_upload(cb, s.input, input_bytes);
  for (PassSlot& ps : s.passes) {
    if (ps.attribute_used > 0) record_upload(cb, ps.attributes, ps.attribute_used * kTexelBytes);
    if (ps.extra_used > 0) record_upload(cb, ps.extra, ps.extra_used * kTexelBytes);
  }
  gpu::UvRasterPush push{};
  push.entry_offset = 0;
  push.setup_offset = std::int32_t(entry_texels);
  push.list_offset = std::int32_t(entry_texels + setup_texels);
  push.band_y0 = s.y0;
  push.band_rows = band_rows;
  push.width = o_.width;
  push.height = o_.height;
  // Tiles write disjoint texels and only read the input: no barriers between one pass's dispatches.
  const int groups = (std::min(o_.max_tile, std::max(band_rows, 1)) + KILN_RASTER_GROUP - 1) / KILN_RASTER_GROUP;
  const int groups_x = (o_.max_tile + KILN_RASTER_GROUP - 1) / KILN_RASTER_GROUP;
  auto dispatch_tiles = [&](const ComputePipeline& pipeline, VkDescriptorSet set, std::span<const std::uint32_t> words) {
    vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
    vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0, 1, &set, 0, nullptr);
    // The pass's own words stay set while the loop below pushes the header for each dispatch.
    if (!words.empty())
      vkCmdPushConstants(cb, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, sizeof push, std::uint32_t(words.size_bytes()),
                         words.data());
    for (std::size_t first = 0; first < s.entries.size(); first += KILN_RASTER_MAX_ENTRIES_PER_DISPATCH) {
      push.first_entry = std::int32_t(first);
      vkCmdPushConstants(cb, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof push, &push);
      const std::size_t count = std::min<std::size_t>(KILN_RASTER_MAX_ENTRIES_PER_DISPATCH, s.entries.size() - first);
      vkCmdDispatch(cb, std::uint32_t(groups_x), std::uint32_t(groups), std::uint32_t(count));
    }
  };
  clock_->record_stamp(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, band, 0);
  if (!fused_) {
    dispatch_tiles(coverage_, s.coverage_set, {});
    // The owner map is complete before any shading pass reads it (and, in the next band, the previous
    // band's shading has read it before coverage overwrites it: each band is its own submission).
    record_memory_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT,
                          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
  }
  clock_->record_stamp(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, band, 1);
  for (std::size_t k = 0; k < passes_.size(); ++k) dispatch_tiles(shading_[k], s.passes[k].set, passes_[k].push_words);
  clock_->record_stamp(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, band, 2);
  for (std::size_t k = 0; k < passes_.size(); ++k)
    record_to_host(cb, s.passes[k].output, output_floats(passes_[k], band_rows) * sizeof(float));
  VulkanContext::check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
}

// Waits for the slot's band and copies its dispatched tiles into every pass's map (the rest stays zero).
void Rasterizer::finish(RasterSlot& s, std::vector<FrameMap>& maps) {
  context_.wait(s.fence);
  const std::size_t W = std::size_t(o_.width);
  for (std::size_t k = 0; k < passes_.size(); ++k) {
    context_.invalidate(s.passes[k].output.host);
    const std::size_t floats = std::size_t(passes_[k].output_floats);
    const std::size_t kept = std::size_t(maps[k].floats_per_texel);
    const float* band = static_cast<const float*>(s.passes[k].output.host.mapped);
    const std::size_t mask = std::size_t(passes_[k].mask_channel);
    const int rows = std::min(o_.height, s.y0 + band_rows_) - s.y0;
    // With a sink the band's rows are assembled in band_texels_ (zero where no tile was dispatched), after
    // the rows of the bands before it that no triangle touches have gone out as zeros (through the same
    // buffer); with a streamed padding in the ring, after those rows (zero) and the windows they complete.
    const bool sunk = bool(o_.band_sink);
    const bool ring = ring_rows_ > 0;
    if (ring) {
      ring_zero_rows(maps, s.y0);
      reserve_ring_rows(s.y0 + rows);
      for (int y = s.y0; y < s.y0 + rows; ++y) std::memset(map_texel(maps, k, y, 0), 0, W * kept * sizeof(float));
    } else if (sunk) {
      sink_zero_rows(s.y0);
      std::memset(band_texels_.data(), 0, std::size_t(rows) * W * kept * sizeof(float));
    }
    TexelSpan span;
    span.band_y0 = s.y0;
    span.band_rows = rows;
    span.tail = passes_[k].tail_floats ? band + shading_tail_start(std::size_t(rows) * W * floats) : nullptr;
    for (const TileEntry& e : s.entries)
      for (int y = e.y0; y < e.y0 + e.height; ++y) {
        const float* from = band + (std::size_t(y - s.y0) * W + std::size_t(e.x0)) * floats;
        float* to = ring ? map_texel(maps, k, y, e.x0)
                    : (sunk ? band_texels_.data() + std::size_t(y - s.y0) * W * kept : maps[k].texels.data() + std::size_t(y) * W * kept) +
                          std::size_t(e.x0) * kept;
        if (!passes_[k].map_codes.empty()) {
          pack_codes(passes_[k].map_codes, from, floats, std::size_t(e.width), to, kept);
        } else if (kept == floats) {
          std::memcpy(to, from, std::size_t(e.width) * floats * sizeof(float));
        } else {
          // Fixed-size copies for the usual sizes (a mesh normal map's 4 or 7, a solid map's 2, 4 or 5),
          // not a memmove call per texel.
          auto copy = [&]<std::size_t N>() {
            for (int x = 0; x < e.width; ++x)
              std::memcpy(to + std::size_t(x) * N, from + std::size_t(x) * floats, N * sizeof(float));
          };
          switch (kept) {
            case 2: copy.template operator()<2>(); break;
            case 4: copy.template operator()<4>(); break;
            case 5: copy.template operator()<5>(); break;
            case 7: copy.template operator()<7>(); break;
            default:
              for (int x = 0; x < e.width; ++x)
                std::memcpy(to + std::size_t(x) * kept, from + std::size_t(x) * floats, kept * sizeof(float));
          }
        }
        if (passes_[k].on_texels) {
          span.y = y;
          span.x0 = e.x0;
          span.count = e.width;
          span.texels = from;
          passes_[k].on_texels(span);
        }
        if (k == 0) {
          int row_covered = 0;
          for (int x = 0; x < e.width; ++x) row_covered += from[std::size_t(x) * floats + mask] > 0.0f;
          covered_ += std::uint64_t(row_covered);
          if (row_covered < e.width)
            partial_tiles_[std::size_t(y / o_.max_tile) * std::size_t(bins_x_) + std::size_t(e.x0 / o_.max_tile)] = 1;
        }
      }
  }
  if (ring_rows_ > 0) {
    finished_rows_ = std::min(o_.height, s.y0 + band_rows_);
    run_ready_windows(maps);
  } else if (o_.band_sink) {
    const int rows = std::min(o_.height, s.y0 + band_rows_) - s.y0;
    o_.band_sink(s.y0, rows, band_texels_.data());
    sunk_rows_ = s.y0 + rows;
  }
  s.band = -1;
}

// Hands FrameOptions::band_sink zero rows from the last it got up to row `until`.
void Rasterizer::sink_zero_rows(int until) {
  const std::size_t row_floats = std::size_t(o_.width) * std::size_t(sink_floats_);
  while (sunk_rows_ < until) {
    const int rows = std::min(band_rows_, until - sunk_rows_);
    std::memset(band_texels_.data(), 0, std::size_t(rows) * row_floats * sizeof(float));
    o_.band_sink(sunk_rows_, rows, band_texels_.data());
    sunk_rows_ += rows;
  }
}

std::vector<FrameMap> Rasterizer::run() {
  const int W = o_.width, H = o_.height, T = o_.max_tile;
  samples_per_axis_ = int(std::lround(std::sqrt(double(o_.samples))));
  std::vector<FrameMap> maps(passes_.size());
  int widest = 1;
  for (std::size_t k = 0; k < passes_.size(); ++k) {
    maps[k].width = W;
    maps[k].height = H;
    const int kept = passes_[k].map_floats > 0 ? passes_[k].map_floats : passes_[k].output_floats;
    maps[k].codes = !passes_[k].map_codes.empty();
    maps[k].floats_per_texel = map_texel_floats(kept, maps[k].codes);
    // Zero without a store (ZeroedAllocator): dispatched tiles are copied in, the rest stays zero.
    const std::size_t floats = std::size_t(W) * std::size_t(H) * std::size_t(maps[k].floats_per_texel);
    if (o_.band_sink) {
      // No map: the prepared memory is the streamed padding's ring, if any (start_streamed_padding).
      if (o_.prepared_map && o_.padding == 0) TexelVector().swap(*o_.prepared_map);
    } else if (k == 0 && o_.prepared_map && o_.prepared_map->size() == floats) {
      maps[k].texels = std::move(*o_.prepared_map);
    } else {
      if (k == 0 && o_.prepared_map) TexelVector().swap(*o_.prepared_map);  // not this size: freed now
      maps[k].texels.resize(floats);
    }
    widest = std::max(widest, passes_[k].output_floats);
  }

  bin();
  partial_tiles_.assign(std::size_t(bins_x_) * std::size_t(bins_y_), 0);
  FrameStats stats;
  stats.tiles_total = bins_x_ * bins_y_;
  for (std::size_t k = 0; k + 1 < bin_first_.size(); ++k) stats.tiles_dispatched += bin_first_[k + 1] > bin_first_[k];

  const DeviceInfo& device = context_.device_info();
  std::int64_t budget = o_.max_band_texels > 0 ? o_.max_band_texels : kDefaultBandTexels;
  budget = std::min<std::int64_t>({budget, std::int64_t(texel_limit_ / std::uint64_t(o_.samples)),
                                   std::int64_t(device.max_storage_buffer_range / (std::uint64_t(widest) * sizeof(float)))});
  int rows_fit = int(std::clamp<std::int64_t>(budget / W, 1, H));
  for (const ShadingPass& pass : passes_)  // a pass's tail on top of its texels
    while (rows_fit > 1 && output_floats(pass, rows_fit) * sizeof(float) > device.max_storage_buffer_range) --rows_fit;
  // Whole tiles per band where they fit, so that a tile's texels are written by one dispatch.
  band_rows_ = rows_fit >= T ? rows_fit / T * T : rows_fit;
  bands_ = (H + band_rows_ - 1) / band_rows_;
  if (o_.band_sink) {
    sink_floats_ = maps[0].floats_per_texel;
    if (o_.padding > 0)
      start_streamed_padding();
    else
      band_texels_.resize(std::size_t(band_rows_) * std::size_t(W) * std::size_t(sink_floats_));
  }

  if (stats.tiles_dispatched > 0 && !passes_.empty()) {
    const VkDescriptorType coverage_bindings[] = {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER,
                                                  VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER};
    const SpecializationConstant coverage_constants[] = {
        {KILN_SPEC_SAMPLES_PER_AXIS, std::uint32_t(samples_per_axis_)}, {KILN_SPEC_ALL_SMALL, all_small_ ? 1u : 0u}};
    fused_ = o_.fuse_coverage && passes_.size() == 1;
    if (!fused_)
      coverage_ = context_.create_compute_pipeline(shader_code(ShaderId::uv_raster), coverage_bindings,
                                                   sizeof(gpu::UvRasterPush), coverage_constants);
    for (const ShadingPass& pass : passes_)
      shading_.push_back(shading_pipeline(context_, pass, o_.samples, fused_, all_small_));
    const std::size_t slots_used = std::min<std::size_t>(kSlots, std::size_t(bands_));
    const std::size_t band_texels = std::size_t(band_rows_) * std::size_t(W);
    for (std::size_t i = 0; i < slots_used; ++i) {
      RasterSlot& s = slots_[i];
      // Fused: the shading pass never reads the owner map; a one-texel buffer fills its binding.
      s.owners = context_.create_buffer(fused_ ? sizeof(std::int32_t)
                                               : band_texels * std::size_t(o_.samples) * sizeof(std::int32_t),
                                        VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT, false, false);
      context_.create_texel_view(s.owners, VK_FORMAT_R32_SINT);
      s.passes.resize(passes_.size());
      for (std::size_t k = 0; k < passes_.size(); ++k)
        s.passes[k].output.create(context_, output_floats(passes_[k], band_rows_) * sizeof(float), staged_, false,
                                  VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
      s.commands = context_.allocate_command_buffer();
      s.fence = context_.create_fence(false);
    }
    clock_.emplace(context_, std::uint32_t(bands_), 3);
    // Band b is gathered while band b - 1 computes; band b - 2's slot is copied out first.
    for (int b = 0; b < bands_; ++b) {
      RasterSlot& s = slots_[std::size_t(b) % slots_used];
      if (s.band >= 0) finish(s, maps);
      gather(s, b);
      if (s.entries.empty()) {  // nothing touches this band: it stays zero
        s.band = -1;
        continue;
      }
      record(s, std::min(H, (b + 1) * band_rows_) - b * band_rows_);
      context_.submit(s.commands, s.fence);
      clock_->submitted(std::uint32_t(b));
    }
    for (int b = std::max(0, bands_ - int(slots_used)); b < bands_; ++b) {
      RasterSlot& s = slots_[std::size_t(b) % slots_used];
      if (s.band >= 0) finish(s, maps);
    }
    for (std::uint32_t b : clock_->submissions()) {
      coverage_seconds_ += clock_->seconds(b, 0, 1);
      shading_seconds_ += clock_->seconds(b, 1, 2);
    }
  }
  if (ring_rows_ > 0)  // the bands after the last dispatched one, and the windows left
    ring_zero_rows(maps, H);
  else if (o_.band_sink)
    sink_zero_rows(H);
  stats.covered_texels = covered_;
  // Tiles no triangle touches were never dispatched: their texels take each pass's background value,
  // the one the shader gives an uncovered texel of a dispatched tile.
  for (std::size_t k = 0; k < passes_.size(); ++k) {
    if (passes_[k].background.empty()) continue;
    const std::size_t floats = std::size_t(maps[k].floats_per_texel);
    std::vector<float> value = passes_[k].background;
    if (maps[k].codes) {
      std::vector<float> packed(floats);
      pack_codes(passes_[k].map_codes, value.data(), value.size(), 1, packed.data(), floats);
      value = std::move(packed);
    }
    for (int by = 0; by < bins_y_; ++by)
      for (int bx = 0; bx < bins_x_; ++bx) {
        const std::size_t bin = std::size_t(by) * bins_x_ + bx;
        if (bin_first_[bin] != bin_first_[bin + 1]) continue;
        const int x0 = bx * T, x1 = std::min(W, x0 + T);
        for (int y = by * T; y < std::min(H, by * T + T); ++y) {
          float* texel = maps[k].texels.data() + (std::size_t(y) * W + std::size_t(x0)) * floats;
          for (int x = x0; x < x1; ++x, texel += floats) std::memcpy(texel, value.data(), floats * sizeof(float));
        }
      }
  }
  if (!o_.band_sink && o_.padding != 0 && covered_ > 0 && covered_ < std::uint64_t(W) * std::uint64_t(H)) pad(maps);
  device_seconds_ += coverage_seconds_ + shading_seconds_;
  const bool timed = context_.has_timestamps();
  stats.device_seconds = timed ? device_seconds_ : -1.0;
  stats.coverage_seconds = timed ? coverage_seconds_ : -1.0;
  stats.shading_seconds = timed ? shading_seconds_ : -1.0;
  stats.fused_coverage = fused_;
  stats.all_small = all_small_;
  for (FrameMap& map : maps) map.stats = stats;
  return maps;
}

// Padding (docs/conventions.md): jump flooding, or for paddings up to KILN_PAD_SEPARABLE_MAX an exact
// two-pass search, over windows of whole rows, each a band of rows plus `padding` rows above and below
// (the nearest covered texel within `padding` of a band texel lies in its window, and so does every
// texel on the way between them); padding = all is one window, the image.
//
// With a finite padding only background texels change, and the seed a background texel takes lies
// within `padding` of it, as does every texel on a jump-flooding path between them (it lies between the
// two along each axis): so only tiles within ceil(padding / tile) tiles of a tile that holds a background
// texel (a tile no triangle touches, or one finish() saw a background texel in) run, and no path leaves
// them. A well-packed atlas has few such tiles.

// near_tiles_ of tile rows [near_rows_, end): within spread_ tiles, along both axes, of a background tile.
// Needs finish() to have seen every tile row up to end - 1 + spread_.
void Rasterizer::mark_near_tiles(int end) {
  const std::size_t bx_count = std::size_t(bins_x_);
  if (near_tiles_.empty()) {
    near_tiles_.assign(bx_count * std::size_t(bins_y_), 0);
    rows_near_.assign(bx_count * std::size_t(bins_y_), 0);
  }
  // rows_near_: tiles within spread_ columns of a background tile of their own tile row.
  const int rows_end = std::min(bins_y_, end + spread_);
  for (; rows_near_done_ < rows_end; ++rows_near_done_) {
    const int by = rows_near_done_;
    for (int bx = 0; bx < bins_x_; ++bx) {
      const std::size_t bin = std::size_t(by) * bx_count + std::size_t(bx);
      if (bin_first_[bin] != bin_first_[bin + 1] && !partial_tiles_[bin]) continue;  // all covered
      for (int x = std::max(0, bx - spread_); x <= std::min(bins_x_ - 1, bx + spread_); ++x)
        rows_near_[std::size_t(by) * bx_count + std::size_t(x)] = 1;
    }
  }
  for (; near_rows_ < std::min(bins_y_, end); ++near_rows_) {
    const int by = near_rows_;
    for (int y = std::max(0, by - spread_); y <= std::min(bins_y_ - 1, by + spread_); ++y)
      for (std::size_t bx = 0; bx < bx_count; ++bx)
        near_tiles_[std::size_t(by) * bx_count + bx] |= rows_near_[std::size_t(y) * bx_count + bx];
  }
}

// Whether tile row `by` holds a near tile (mark_near_tiles made its flags).
bool Rasterizer::tile_row_near(int by) const {
  const auto row = near_tiles_.begin() + std::ptrdiff_t(by) * bins_x_;
  return std::any_of(row, row + bins_x_, [](char c) { return c != 0; });
}

// The rectangles of `w` to compute: its near tiles (all of it with padding = all), runs of them along a
// tile row merged up to a dispatch's width.
void Rasterizer::add_window_rects(PadWindow& w) const {
  const int W = o_.width, T = o_.max_tile;
  const int max_run = std::max(KILN_JFA_GROUP_X, (T + KILN_JFA_GROUP_X - 1) / KILN_JFA_GROUP_X * KILN_JFA_GROUP_X);
  if (o_.padding < 0) {
    w.rects.push_back({0, 0, W, w.wy1 - w.wy0});
  } else {
    for (int by = w.wy0 / T; by <= (w.wy1 - 1) / T; ++by) {
      const int t0 = std::max(w.wy0, by * T), t1 = std::min(w.wy1, by * T + T);
      for (int bx = 0; bx < bins_x_;) {
        if (!near_tiles_[std::size_t(by) * bins_x_ + bx]) {
          ++bx;
          continue;
        }
        const int x0 = bx * T;
        int x1 = std::min(W, x0 + T);
        while (++bx < bins_x_ && near_tiles_[std::size_t(by) * bins_x_ + bx] && std::min(W, (bx + 1) * T) - x0 <= max_run)
          x1 = std::min(W, (bx + 1) * T);
        w.rects.push_back({x0, t0 - w.wy0, x1 - x0, t1 - t0});
      }
    }
  }
  for (const auto& r : w.rects) {
    w.max_width = std::max(w.max_width, r[2]);
    w.max_height = std::max(w.max_height, r[3]);
  }
}

// The flood's pipelines and buffers for windows of up to `window_rows` rows and `max_rects` rectangles.
void Rasterizer::prepare_padding(std::int64_t window_rows, std::size_t max_rects) {
  const int W = o_.width, H = o_.height;
  const bool all = o_.padding < 0;
  const std::int64_t reach = all ? std::max(W, H) - 1 : o_.padding;  // the largest offset along an axis
  const std::uint64_t window_texels = std::uint64_t(W) * std::uint64_t(window_rows);
  if (window_texels > texel_limit_)
    fail(ErrorCode::device, "",
         "padding " + (all ? std::string("all") : std::to_string(o_.padding)) + " at " + std::to_string(W) + "x" +
             std::to_string(H) + " needs " + std::to_string(window_texels) +
             " texels of seeds at once, more than the device's texel-buffer limit (" + std::to_string(texel_limit_) +
             "); use a smaller padding");

  const VkDescriptorType bindings[] = {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER};
  // A small finite padding: the exact two-pass search (columns, then rows; uv_raster_jfa.comp), fewer
  // loads than jump flooding's passes; else jump flooding.
  if (!all && reach <= KILN_PAD_SEPARABLE_MAX) {
    const SpecializationConstant columns{0, KILN_JFA_MODE_COLUMNS}, rows{0, KILN_JFA_MODE_ROWS};
    pad_columns_ = context_.create_compute_pipeline(shader_code(ShaderId::uv_raster_jfa), bindings,
                                                    sizeof(gpu::UvJfaPush), {&columns, 1});
    pad_rows_ = context_.create_compute_pipeline(shader_code(ShaderId::uv_raster_jfa), bindings, sizeof(gpu::UvJfaPush),
                                                 {&rows, 1});
    flood_ = {{&pad_columns_, int(reach)}, {&pad_rows_, int(reach)}};
  } else {
    // Steps 2^k .. 1 with 2^(k + 1) - 1 >= reach, then a second round of steps min(2^k, 16) .. 1. Plain JFA
    // leaves a few texels with a seed that is not the nearest (near Voronoi edges, where a nearer seed's
    // cell is narrow). Measured against brute force on 2.3 million padded texels of random islands and
    // slivers (160x120 to 200x200): plain JFA missed 334, JFA+2 (Rong & Tan) 143, 1+JFA+2 10, this
    // schedule none (nor on 34 million more).
    jfa_ = context_.create_compute_pipeline(shader_code(ShaderId::uv_raster_jfa), bindings, sizeof(gpu::UvJfaPush), {});
    int largest = 1;
    while (2 * std::int64_t(largest) <= reach) largest *= 2;
    for (int step = largest; step >= 1; step /= 2) flood_.push_back({&jfa_, step});
    for (int step = std::min(largest, 16); step >= 1; step /= 2) flood_.push_back({&jfa_, step});
  }
  // Seeds ping-pong between a and b, both starting as the host's seeds (b by a copy); on a staged device
  // the host fills `upload` and reads `readback`. The rectangles are few: the device reads them where the
  // host writes them.
  const VkDeviceSize bytes = window_texels * sizeof(std::int32_t);
  const VkBufferUsageFlags seed_usage = VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                        VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  if (staged_) {
    pad_upload_ = context_.create_buffer(bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true, false);
    pad_readback_ = context_.create_buffer(bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, true);
    pad_a_ = context_.create_buffer(bytes, seed_usage, false, false);
    pad_b_ = context_.create_buffer(bytes, seed_usage, false, false);
  } else {
    pad_a_ = context_.create_buffer(bytes, seed_usage, true, true);
    pad_b_ = context_.create_buffer(bytes, seed_usage, true, true);
  }
  pad_max_rects_ = std::max<std::size_t>(1, max_rects);
  pad_rects_ = context_.create_buffer(pad_max_rects_ * kTexelBytes, VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT, true, false);
  context_.create_texel_view(pad_a_, VK_FORMAT_R32_SINT);
  context_.create_texel_view(pad_b_, VK_FORMAT_R32_SINT);
  context_.create_texel_view(pad_rects_, VK_FORMAT_R32G32B32A32_SINT);
  const DescriptorResource ab[] = {{pad_a_.view, VK_NULL_HANDLE}, {pad_b_.view, VK_NULL_HANDLE}, {pad_rects_.view, VK_NULL_HANDLE}};
  const DescriptorResource ba[] = {{pad_b_.view, VK_NULL_HANDLE}, {pad_a_.view, VK_NULL_HANDLE}, {pad_rects_.view, VK_NULL_HANDLE}};
  // Pass k reads jfa_sets_[k % 2]'s first buffer and writes its second: a -> b, b -> a, ...
  jfa_sets_[0] = context_.allocate_descriptor_set(*flood_[0].pipeline, ab);
  jfa_sets_[1] = context_.allocate_descriptor_set(*flood_[flood_.size() > 1 ? 1 : 0].pipeline, ba);
  jfa_commands_ = context_.allocate_command_buffer();
  jfa_fence_ = context_.create_fence(false);
  pad_queries_ = context_.create_timestamp_pool(2);
  pad_window_rows_ = window_rows;
}

// Texel (x, y) of pass k's map: the map's, or with a streamed padding (a band sink) the ring's.
float* Rasterizer::map_texel(std::vector<FrameMap>& maps, std::size_t k, int y, int x) {
  const std::size_t floats = std::size_t(maps[k].floats_per_texel), W = std::size_t(o_.width);
  if (ring_rows_ > 0) return ring_.data() + (std::size_t(y % ring_rows_) * W + std::size_t(x)) * floats;
  return maps[k].texels.data() + (std::size_t(y) * W + std::size_t(x)) * floats;
}

// Pads the band rows [w.y0, w.y1) of every pass's map: the flood over the window's rectangles, then each
// background texel within `padding` of its seed takes all floats of the seed, with its mask 0.
void Rasterizer::pad_window(const PadWindow& w, std::vector<FrameMap>& maps) {
  const int W = o_.width;
  const int y0 = w.y0, y1 = w.y1, wy0 = w.wy0, wy1 = w.wy1;
  if (w.rects.size() > pad_max_rects_ || std::int64_t(wy1 - wy0) > pad_window_rows_)
    fail(ErrorCode::internal, "", "a padding window is larger than its buffers");
  const std::size_t count = std::size_t(W) * std::size_t(wy1 - wy0);
  const Buffer& last = flood_.size() % 2 ? pad_b_ : pad_a_;  // the buffer the final pass writes
  Buffer& fill = staged_ ? pad_upload_ : pad_a_;
  const Buffer& result = staged_ ? pad_readback_ : last;
  const bool all = o_.padding < 0;
  const std::int64_t limit2 = all ? std::numeric_limits<std::int64_t>::max() : std::int64_t(o_.padding) * o_.padding;
  const std::size_t seed_mask = std::size_t(passes_[0].mask_channel);

  std::memcpy(pad_rects_.mapped, w.rects.data(), w.rects.size() * kTexelBytes);
  context_.flush(pad_rects_);
  std::int32_t* seeds = static_cast<std::int32_t*>(fill.mapped);
  for (int y = wy0; y < wy1; ++y) {
    const float* texel = map_texel(maps, 0, y, 0);
    const std::size_t seed_floats = std::size_t(maps[0].floats_per_texel);
    for (int x = 0; x < W; ++x, texel += seed_floats) *seeds++ = texel_covered(maps[0], texel, seed_mask) ? (y << 16) | x : -1;
  }
  context_.flush(fill);

  VkCommandBuffer cb = jfa_commands_;
  begin_commands(cb);
  VkQueryPool queries = pad_queries_;
  if (queries) vkCmdResetQueryPool(cb, queries, 0, 2);
  if (staged_) {
    record_copy(cb, pad_upload_, pad_a_, count * sizeof(std::int32_t));
    record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                          VK_ACCESS_TRANSFER_READ_BIT);
  }
  if (!all) {  // texels outside the rectangles are read from both buffers, never written
    record_copy(cb, pad_a_, pad_b_, count * sizeof(std::int32_t));
    record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
  } else if (staged_) {
    record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                          VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT);
  }
  if (queries) vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries, 0);
  for (std::size_t k = 0; k < flood_.size(); ++k) {
    if (k > 0)  // the previous pass's output is this pass's input, and its input this pass's output
      record_memory_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT,
                            VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT);
    const ComputePipeline& pipeline = *flood_[k].pipeline;
    if (k == 0 || flood_[k - 1].pipeline != flood_[k].pipeline)
      vkCmdBindPipeline(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
    vkCmdBindDescriptorSets(cb, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout, 0, 1, &jfa_sets_[k % 2], 0, nullptr);
    for (std::size_t first = 0; first < w.rects.size(); first += KILN_JFA_MAX_RECTS_PER_DISPATCH) {
      gpu::UvJfaPush push{W, wy1 - wy0, wy0, flood_[k].step, std::int32_t(first)};
      vkCmdPushConstants(cb, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof push, &push);
      vkCmdDispatch(cb, std::uint32_t((w.max_width + KILN_JFA_GROUP_X - 1) / KILN_JFA_GROUP_X), std::uint32_t(w.max_height),
                    std::uint32_t(std::min<std::size_t>(KILN_JFA_MAX_RECTS_PER_DISPATCH, w.rects.size() - first)));
    }
  }
  if (queries) vkCmdWriteTimestamp(cb, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, queries, 1);
  if (staged_) {
    record_memory_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                          VK_ACCESS_TRANSFER_READ_BIT);
    record_copy(cb, last, pad_readback_, count * sizeof(std::int32_t));
    record_memory_barrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                          VK_ACCESS_HOST_READ_BIT);
  } else {
    record_memory_barrier(cb, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_ACCESS_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                          VK_ACCESS_HOST_READ_BIT);
  }
  VulkanContext::check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
  context_.submit(cb, jfa_fence_);
  context_.wait(jfa_fence_);
  if (queries) device_seconds_ += context_.timestamp_seconds(queries, 0, 1);
  context_.invalidate(result);

  // Background texels of the band take the values of their seed, within `padding`, in every pass's map;
  // the mask stays 0. Seeds are covered texels, never written here, so the order of the copies does
  // not matter.
  const std::int32_t* nearest = static_cast<const std::int32_t*>(result.mapped) + std::size_t(y0 - wy0) * W;
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < W; ++x, ++nearest) {
      const std::int32_t seed = *nearest;
      if (seed < 0 || texel_covered(maps[0], map_texel(maps, 0, y, x), seed_mask)) continue;
      const int sx = seed & 0xffff, sy = seed >> 16;
      const std::int64_t d2 = std::int64_t(sx - x) * (sx - x) + std::int64_t(sy - y) * (sy - y);
      if (d2 > limit2) continue;
      for (std::size_t k = 0; k < maps.size(); ++k) {
        float* texel = map_texel(maps, k, y, x);
        std::memcpy(texel, map_texel(maps, k, sy, sx), std::size_t(maps[k].floats_per_texel) * sizeof(float));
        clear_mask(maps[k], texel, std::size_t(passes_[k].mask_channel));
      }
    }
}

// The whole map padded at once (after every band): windows over just the tile rows that hold a near tile.
void Rasterizer::pad(std::vector<FrameMap>& maps) {
  const int W = o_.width, H = o_.height, T = o_.max_tile;
  const bool all = o_.padding < 0;
  const std::int64_t reach = all ? std::max(W, H) - 1 : o_.padding;
  const std::int64_t budget = o_.max_band_texels > 0 ? o_.max_band_texels : kDefaultPaddingTexels;

  std::vector<std::array<int, 2>> spans;  // row ranges [r0, r1) that hold the tiles to compute
  if (all) {
    spans.push_back({0, H});
  } else {
    spread_ = int((reach + T - 1) / T);
    mark_near_tiles(bins_y_);
    for (int by = 0; by < bins_y_;) {
      if (!tile_row_near(by)) {
        ++by;
        continue;
      }
      const int first = by;
      while (by < bins_y_ && tile_row_near(by)) ++by;
      spans.push_back({first * T, std::min(H, by * T)});
    }
  }

  // Windows: each span cut into bands of rows that fit the budget with their halo, the halo cut to the
  // span (no path leaves it).
  const int halo = all ? 0 : int(std::min<std::int64_t>(reach, H));
  // At least 2 * halo rows a band, so that a small --band-texels does not redo each row many times.
  const std::int64_t fitting = budget / W - 2 * std::int64_t(halo);
  const int band_rows = all ? H : int(std::min<std::int64_t>(std::max<std::int64_t>(fitting, std::max(1, 2 * halo)), H));
  std::vector<PadWindow> windows;
  std::size_t max_rects = 1;
  std::int64_t max_window_rows = 1;
  for (const auto& [r0, r1] : spans) {
    const int rows = band_rows + 2 * std::int64_t(halo) >= r1 - r0 ? r1 - r0 : band_rows;  // one window: the span
    for (int y0 = r0; y0 < r1; y0 += rows) {
      PadWindow w{y0, std::min(r1, y0 + rows), std::max(r0, y0 - halo), std::min(r1, y0 + rows + halo), {}, 0, 0};
      add_window_rects(w);
      max_rects = std::max(max_rects, w.rects.size());
      max_window_rows = std::max<std::int64_t>(max_window_rows, w.wy1 - w.wy0);
      windows.push_back(std::move(w));
    }
  }
  prepare_padding(max_window_rows, max_rects);
  for (const PadWindow& window : windows)
    if (!window.rects.empty()) pad_window(window, maps);  // else no covered texel within reach: background stays
}

// A streamed padding's window rows and ring rows for bands of `band_rows` rows (start_streamed_padding).
struct RingRows {
  int window = 0, ring = 0;
};
RingRows ring_rows_for(const FrameOptions& o, int band_rows) {
  const int H = o.height, T = o.max_tile;
  const int halo = std::min(o.padding, H), spread = (o.padding + T - 1) / T;
  const std::int64_t budget = o.max_band_texels > 0 ? o.max_band_texels : kDefaultPaddingTexels;
  RingRows r;
  // Windows as long as the whole-map padding's (fewer submissions), at least a band and twice the halo.
  r.window = int(std::min<std::int64_t>(
      std::max<std::int64_t>(budget / o.width - 2 * std::int64_t(halo), std::max(band_rows, 2 * halo)), H));
  // The rows a window needs (its halo above and below) and those finished before it can run: up to its
  // last near tile row's spread, then a band more (bands finish whole).
  r.ring = std::min(H, r.window + 2 * halo + (spread + 2) * T + band_rows);
  return r;
}

// Rows a band of the raster has: at most `budget` texels (the device may allow fewer), whole tiles where
// they fit.
int band_rows_for(const FrameOptions& o, std::int64_t budget) {
  const int rows_fit = int(std::clamp<std::int64_t>(budget / o.width, 1, o.height));
  return rows_fit >= o.max_tile ? rows_fit / o.max_tile * o.max_tile : rows_fit;
}

// Streamed padding (a band sink with 0 < padding <= KILN_PAD_SEPARABLE_MAX): the rows live in a ring of
// ring_rows_ rows; windows of stream_rows_ rows run, in order, as soon as the rows their flood and their
// near tiles depend on are finished, and their rows then go to the sink. The exact search's result does
// not depend on where a window starts (each background texel's seeds within `padding` lie in its
// window), so the files are those of the whole-map padding.
void Rasterizer::start_streamed_padding() {
  const int H = o_.height, T = o_.max_tile;
  halo_ = std::min(o_.padding, H);
  spread_ = (o_.padding + T - 1) / T;
  const RingRows rows = ring_rows_for(o_, band_rows_);
  stream_rows_ = rows.window;
  ring_rows_ = rows.ring;
  // The ring's rows are cleared before each band is copied in: no zeroing here. The caller's prepared
  // memory (streamed_ring_floats) when it is large enough, whose pages are touched already.
  const std::size_t floats = std::size_t(ring_rows_) * std::size_t(o_.width) * std::size_t(sink_floats_);
  if (o_.prepared_map && o_.prepared_map->size() >= floats) {
    ring_ = std::move(*o_.prepared_map);
  } else {
    if (o_.prepared_map) TexelVector().swap(*o_.prepared_map);
    ring_.resize(floats);
  }
}

// Rows [y0, y_end) are about to be written into the ring: none of the rows they replace may still be
// needed (the next window's, from its halo up).
void Rasterizer::reserve_ring_rows(int y_end) const {
  const int needed = sunk_rows_ < o_.height ? std::max(0, sunk_rows_ - halo_) : o_.height;
  if (y_end - ring_rows_ > needed) fail(ErrorCode::internal, "", "the padding ring would overwrite rows it still needs");
}

// Rows [finished_rows_, until) that no dispatched tile touches: zero in the ring, a band at a time, each
// step letting the windows it completes run.
void Rasterizer::ring_zero_rows(std::vector<FrameMap>& maps, int until) {
  const std::size_t row_floats = std::size_t(o_.width) * std::size_t(sink_floats_);
  while (finished_rows_ < until) {
    const int end = std::min(until, finished_rows_ + band_rows_);
    reserve_ring_rows(end);
    for (int y = finished_rows_; y < end; ++y) std::memset(map_texel(maps, 0, y, 0), 0, row_floats * sizeof(float));
    finished_rows_ = end;
    run_ready_windows(maps);
  }
}

// Every window, in order, whose rows are finished: padded (where a near tile needs it) and sunk.
void Rasterizer::run_ready_windows(std::vector<FrameMap>& maps) {
  const int H = o_.height, T = o_.max_tile;
  while (sunk_rows_ < H) {
    PadWindow w{sunk_rows_, std::min(H, sunk_rows_ + stream_rows_), 0, 0, {}, 0, 0};
    w.wy0 = std::max(0, w.y0 - halo_);
    w.wy1 = std::min(H, w.y1 + halo_);
    const int last_tile_row = (w.wy1 - 1) / T;
    if (finished_rows_ < std::min(H, (last_tile_row + spread_ + 1) * T)) return;
    mark_near_tiles(last_tile_row + 1);
    // Each run of the window's tile rows that hold a near tile is padded on its own, with its halo (as
    // the whole-map padding's spans): rows without one keep their texels. No covered texel yet means none
    // among the window's finished rows: nothing to pad from.
    for (int by = w.y0 / T; by <= (w.y1 - 1) / T && covered_ > 0;) {
      if (!tile_row_near(by)) {
        ++by;
        continue;
      }
      const int first = by;
      while (by <= (w.y1 - 1) / T && tile_row_near(by)) ++by;
      PadWindow run{std::max(w.y0, first * T), std::min(w.y1, by * T), 0, 0, {}, 0, 0};
      run.wy0 = std::max(0, run.y0 - halo_);
      run.wy1 = std::min(H, run.y1 + halo_);
      add_window_rects(run);
      if (pad_window_rows_ == 0) {  // the first run that pads: the flood's pipelines and buffers
        const int window_rows = std::min(H, stream_rows_ + 2 * halo_);  // a run's rows and halo, within the image
        const int window_tile_rows = (window_rows + T - 1) / T + 1;
        prepare_padding(window_rows, std::size_t(window_tile_rows) * std::size_t(bins_x_));
      }
      pad_window(run, maps);
    }
    for (int y = w.y0; y < w.y1;) {  // the ring's rows in pieces that do not wrap
      const int rows = std::min(w.y1 - y, ring_rows_ - y % ring_rows_);
      o_.band_sink(y, rows, map_texel(maps, 0, y, 0));
      y += rows;
    }
    sunk_rows_ = w.y1;
  }
}

void validate(const FrameOptions& o) {
  auto bad = [](const std::string& what) { fail(ErrorCode::usage, "", what); };
  if (o.width < 1 || o.height < 1 || o.width > kMaxSide || o.height > kMaxSide)
    bad("frames size " + std::to_string(o.width) + "x" + std::to_string(o.height) + " is out of range; each side is 1.." +
        std::to_string(kMaxSide));
  if (o.samples != 1 && o.samples != 4 && o.samples != 9 && o.samples != 16)
    bad("samples " + std::to_string(o.samples) + " is not supported; use 1, 4, 9 or 16");
  if (o.padding < -1) bad("padding " + std::to_string(o.padding) + " is out of range; use -1 (all), 0 (none) or more");
  if (o.max_tile < 1 || o.max_tile > kMaxTile)
    bad("max tile " + std::to_string(o.max_tile) + " is out of range; use 1.." + std::to_string(kMaxTile));
  if (o.max_band_texels < 0) bad("max band texels must be 0 (default) or positive");
}

// FrameOptions::band_sink's conditions: nothing but the dispatched texels fills the map.
void validate_sink(const FrameOptions& o, std::span<const ShadingPass> passes) {
  if (!o.band_sink) return;
  if (passes.size() != 1 || o.padding < 0 || o.padding > kMaxStreamedPadding || !passes[0].background.empty() ||
      !passes[0].map_codes.empty())
    fail(ErrorCode::internal, "",
         "a band sink needs one shading pass of plain floats, no background and a padding of 0.." +
             std::to_string(kMaxStreamedPadding));
}

void validate(std::span<const ShadingPass> passes) {
  for (std::size_t k = 0; k < passes.size(); ++k) {
    const ShadingPass& p = passes[k];
    auto bad = [&](const std::string& what) { fail(ErrorCode::usage, "", "shading pass " + std::to_string(k) + ": " + what); };
    if (p.output_floats < 1 || p.output_floats > kMaxPassFloats)
      bad("output floats " + std::to_string(p.output_floats) + " is out of range 1.." + std::to_string(kMaxPassFloats));
    if (p.attribute_texels < 0 || p.attribute_texels > kMaxPassFloats)
      bad("attribute texels " + std::to_string(p.attribute_texels) + " is out of range 0.." + std::to_string(kMaxPassFloats));
    if (p.attribute_texels > 0 && !p.fill_attributes) bad("has attribute texels but no fill_attributes");
    if (p.inverse_area_float < -1 || p.inverse_area_float >= 4 * p.attribute_texels)
      bad("inverse area float " + std::to_string(p.inverse_area_float) + " lies outside its attributes");
    if (bool(p.extra_texels) != bool(p.fill_extra)) bad("needs both extra_texels and fill_extra, or neither");
    if (p.map_floats < 0 || p.map_floats > p.output_floats)
      bad("map floats " + std::to_string(p.map_floats) + " is out of range 0.." + std::to_string(p.output_floats));
    const int kept = p.map_floats > 0 ? p.map_floats : p.output_floats;
    if (p.mask_channel < 0 || p.mask_channel >= kept)
      bad("mask channel " + std::to_string(p.mask_channel) + " is not one of its kept floats");
    if (!p.map_codes.empty() &&
        (int(p.map_codes.size()) != kept || p.map_codes[std::size_t(p.mask_channel)] != MapCode::half))
      bad("map codes need one per kept float (" + std::to_string(kept) + "), the mask's half");
    if (!p.background.empty() &&
        (int(p.background.size()) != kept || p.background[std::size_t(p.mask_channel)] != 0.0f))
      bad("background needs its " + std::to_string(kept) + " kept floats, mask 0");
    for (const SpecializationConstant& c : p.constants)
      if (c.id == KILN_SPEC_SAMPLES_PER_AXIS) bad("specialization constant id 0 is the stage's (samples per axis)");
  }
}

}  // namespace

std::vector<FrameMap> rasterize_and_shade(VulkanContext& context, std::span<const RasterTriangle> triangles,
                                          const FrameOptions& options, std::span<const ShadingPass> passes) {
  const Clock::time_point start = Clock::now();
  validate(options);
  validate(passes);
  validate_sink(options, passes);
  std::vector<FrameMap> maps;
  {
    Rasterizer rasterizer(context, triangles, options, passes);
    maps = rasterizer.run();
  }
  const double seconds = seconds_since(start);
  for (FrameMap& map : maps) map.stats.host_seconds = seconds;
  return maps;
}

std::size_t streamed_ring_floats(const FrameOptions& options, int floats_per_texel) {
  if (options.padding <= 0 || options.padding > kMaxStreamedPadding) return 0;
  // The device can only make bands shorter than the default budget's, and a shorter band a smaller ring.
  const std::int64_t budget = options.max_band_texels > 0 ? options.max_band_texels : kDefaultBandTexels;
  const int ring = ring_rows_for(options, band_rows_for(options, budget)).ring;
  return std::size_t(ring) * std::size_t(options.width) * std::size_t(floats_per_texel);
}

ShadingPass frames_pass(std::span<const RasterTriangle> triangles) {
  ShadingPass pass;
  pass.shader = ShaderId::uv_raster_frames;
  pass.output_floats = kFrameFloats;
  pass.attribute_texels = KILN_RASTER_ATTRIBUTE_TEXELS;
  pass.inverse_area_float = KILN_RASTER_ATTR_INVERSE_AREA_FLOAT;
  pass.mask_channel = kFrameMask;
  pass.fill_attributes = [triangles](std::size_t triangle, float (*texels)[4]) {
    const RasterTriangle& t = triangles[triangle];
    for (int c = 0; c < 3; ++c) {
      std::memcpy(texels[c], t.position[c], 3 * sizeof(float));
      std::memcpy(texels[3 + c], t.normal[c], 3 * sizeof(float));
      std::memcpy(texels[6 + c], t.tangent[c], 4 * sizeof(float));
    }
  };
  return pass;
}

ComputePipeline shading_pipeline(VulkanContext& context, const ShadingPass& pass, int samples, bool fused,
                                 bool all_small) {
  static constexpr VkDescriptorType bindings[] = {
      VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER,
      VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
      VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER};
  std::vector<SpecializationConstant> constants = pass.constants;
  constants.push_back({KILN_SPEC_SAMPLES_PER_AXIS, std::uint32_t(std::lround(std::sqrt(double(samples))))});
  constants.push_back({KILN_SPEC_FUSED_COVERAGE, fused ? 1u : 0u});
  constants.push_back({KILN_SPEC_ALL_SMALL, all_small ? 1u : 0u});
  const std::span<const std::uint32_t> code = pass.spirv.empty() ? shader_code(pass.shader) : pass.spirv;
  if (pass.push_words.size() > kMaxShadingPushWords)
    fail(ErrorCode::usage, "", "a shading pass has " + std::to_string(pass.push_words.size()) + " push words, more than " +
                                   std::to_string(kMaxShadingPushWords));
  return context.create_compute_pipeline(code, bindings,
                                         std::uint32_t(sizeof(gpu::UvRasterPush) + pass.push_words.size() * 4), constants);
}

bool uv_triangles_small(std::span<const glm::dvec2> uvs, std::span<const std::uint32_t> indices, int width,
                        int height, int max_tile) {
  for (std::size_t c = 0; c + 2 < indices.size(); c += 3) {
    float uv[3][2];
    for (int k = 0; k < 3; ++k) {
      if (indices[c + std::size_t(k)] >= uvs.size()) return false;
      uv[k][0] = float(uvs[indices[c + std::size_t(k)]].x);  // as world_triangles stores them
      uv[k][1] = float(uvs[indices[c + std::size_t(k)]].y);
    }
    if (!all_finite({&uv[0][0], 6})) return false;
    std::int64_t corner[3][2];
    int far = 0;
    const Snap snap = snap_corners(uv, width, height, corner, far);
    if (snap == Snap::too_far) return false;
    // What setup_triangle skips: no overlap with the texture, zero snapped area.
    if (snap == Snap::outside || double_area_of(corner) == 0) continue;
    const auto [x_min, x_max] = std::minmax({corner[0][0], corner[1][0], corner[2][0]});
    const auto [y_min, y_max] = std::minmax({corner[0][1], corner[1][1], corner[2][1]});
    if (!small_box(x_min, x_max, y_min, y_max, max_tile)) return false;
  }
  return true;
}

FrameMap bake_frames(VulkanContext& context, std::span<const RasterTriangle> triangles, const FrameOptions& options) {
  const ShadingPass frames = frames_pass(triangles);
  return std::move(rasterize_and_shade(context, triangles, options, {&frames, 1}).front());
}

}  // namespace kiln
