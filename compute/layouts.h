// Data layouts shared by the C++ host code and the GLSL compute shaders (STYLE.md 3): one truth.
// Included from C++ (with <cstdint>) and from GLSL (#include via GL_GOOGLE_include_directive).
#ifndef KILN_LAYOUTS_H
#define KILN_LAYOUTS_H

#ifdef __cplusplus
#include <cstdint>
namespace kiln::gpu {
using int32 = std::int32_t;
using float32 = float;
#define KILN_STRUCT struct
#else
#define int32 int
#define float32 float
#define KILN_STRUCT struct
#endif

// Each invocation of height_normal.comp walks a column strip of this many rows (NOTES.md: a register
// window sliding down 16 rows is the fastest stencil shape on lavapipe).
#define KILN_STRIP_ROWS 16
#define KILN_WORKGROUP_X 128
// Output columns per invocation in the same-size path (vec4 loads; the resample path does one).
#define KILN_COLUMNS_PER_INVOCATION 4
// The same-size path's height region starts this many texels left of the tile, and its pitch is a
// multiple of 4, so that every vec4 load is aligned.
#define KILN_SOURCE_LEFT_HALO 4

// Specialization constant ids of height_normal.comp.
#define KILN_SPEC_FILTER 0
#define KILN_SPEC_ENCODING 1
#define KILN_SPEC_Y_DOWN 2
#define KILN_SPEC_RESAMPLE 3

// Filter ids (docs/conventions.md, "Height to normal").
#define KILN_FILTER_CENTRAL 0
#define KILN_FILTER_SOBEL 1
#define KILN_FILTER_SCHARR 2
#define KILN_FILTER_PREWITT 3

#define KILN_ENCODING_UNORM 0
#define KILN_ENCODING_SIGNED 1

// Push constants of height_normal.comp. The height region of a tile is a row-major copy (pitch
// source_pitch, starting at texel source_offset of the band's height texel buffer) of the height map
// rectangle whose first texel is height texel (source_origin_x, source_origin_y), wrap mode already
// applied, so the shader never wraps. Output tile texel (0, 0) is output texel (tile_origin_x,
// tile_origin_y), stored at output_offset of the band's normal texel buffer, rows output_pitch apart.
KILN_STRUCT HeightNormalPush {
  int32 tile_origin_x;
  int32 tile_origin_y;
  int32 tile_width;
  int32 tile_height;
  int32 output_width;
  int32 output_height;
  int32 height_width;
  int32 height_height;
  int32 source_origin_x;
  int32 source_origin_y;
  float32 scale_u;  // height_scale * height_width / filter denominator: h_u per unit of filter sum
  float32 scale_v;  // height_scale * height_height / filter denominator
  int32 source_offset;
  int32 source_pitch;
  int32 output_offset;
  int32 output_pitch;
};

// ---- UV raster: uv_raster.comp (coverage), shading passes such as uv_raster_frames.comp, and
// uv_raster_jfa.comp (src/uv_raster.cpp; docs/conventions.md, "UV rasterization and frames") ----

// UV corners are snapped to 1/768 texel: fine enough for the 1/256 sub-texel precision rasterizers use,
// and 768 = 2^8 * 3 puts every sample point of 1, 4, 9 and 16 samples on the grid, so the edge tests
// are exact integer arithmetic (64-bit products from imulExtended, no shaderInt64 needed).
#define KILN_RASTER_SUBPIXELS 768
// Snapped coordinates lie in [-2^30, 2^30): every edge-function factor is a difference that fits int32.
#define KILN_RASTER_COORD_LIMIT 1073741824
// Workgroups are 8 x 8 texels of one tile (64 invocations: 8 subgroups of 8 on lavapipe), in the
// coverage pass and in every shading pass.
#define KILN_RASTER_GROUP 8
// Records in the band's input buffer (binding 0 of every raster shader, an rgba32i texel buffer), in
// 16-byte texels: a dispatch entry is 2 (tile rectangle x0 y0 w h; list first item and count, 1 when the
// list's first triangle covers every sample of the rectangle, so that it owns them all, 0), a
// triangle's setup 2 (snapped corners c0.xy c1.xy; c2.xy, flags, floatBitsToInt(1 / 2A)), a list item 2
// (for the coverage pass alone: the corners ordered so that the inside is on the positive side of every
// edge, c0.xy c1.xy; c2.xy, those edges' tie bits 0..2 | KILN_RASTER_SMALL, band-local triangle).
#define KILN_RASTER_ENTRY_TEXELS 2
#define KILN_RASTER_SETUP_TEXELS 2
#define KILN_RASTER_LIST_TEXELS 2
// The frames pass's attributes per triangle, rgba32f texels: P0 P1 P2 N0 N1 N2 T0 T1 T2, with |1 / 2A|
// (ShadingPass::inverse_area_float) in P0's w.
#define KILN_RASTER_ATTRIBUTE_TEXELS 9
#define KILN_RASTER_ATTR_INVERSE_AREA_FLOAT 3
// A frames texel is 12 floats, three vec4: (P.xyz, N.x) (N.yz, T.xy) (T.zw, mask, 0).
#define KILN_FRAME_TEXELS 3
// Setup flags: bit k set when a sample exactly on edge k (opposite corner k) is inside (top-left rule);
// KILN_RASTER_FLIPPED when the snapped UV triangle is clockwise in (x right, y down) texel space;
// KILN_RASTER_SMALL when every edge function fits int32 at every sample of the tiles the triangle is
// listed in (its texel box and a tile around it: src/uv_raster.cpp, small_box), so that the
// shader can skip the 64-bit products (almost every triangle of a real mesh; on a GPU: lavapipe runs both
// sides of an `if`, docs/benchmarks.md, "Uncompressed writes, fewer drivers, blocks of voxels", so there
// only KILN_SPEC_ALL_SMALL removes them).
#define KILN_RASTER_FLIPPED 8
#define KILN_RASTER_SMALL 16
// Specialization constant of the coverage pass and of every shading pass: sqrt(samples), so that sample
// loops unroll. A shading pass's own constants use ids >= 1.
#define KILN_SPEC_SAMPLES_PER_AXIS 0
// Specialization constant of every shading pass: 1 when the pass finds its owners itself (a bake with a
// single pass: no coverage pass, no owner map), 0 when it reads the coverage pass's owner map.
#define KILN_SPEC_FUSED_COVERAGE 100
// Specialization constant of the coverage pass and of every shading pass: 1 when every triangle of the
// bake that covers a sample has KILN_RASTER_SMALL, so that the edge functions' 64-bit path is not in the
// code at all (lavapipe runs both sides of the `small` test: at 4096² s4 that path was ~15 % of the mesh
// normal pass). The same values either way: the small path is the one those triangles take.
#define KILN_SPEC_ALL_SMALL 101
// The largest dispatch-grid z: a band with more non-empty tiles is dispatched in several pieces.
#define KILN_RASTER_MAX_ENTRIES_PER_DISPATCH 65535
// The owner map (binding 2, an r32i texel buffer): per band, element ((y - band_y0) * width + x) * S^2 + q
// holds the band-local index (into the setup records and the passes' attributes) of the triangle that
// owns sample q of texel (x, y), or -1 when no triangle covers it. Only texels of dispatched tiles are
// written; shading passes run on exactly those.
#define KILN_RASTER_NO_OWNER -1

// Shading passes (src/uv_raster.h ShadingPass; compute/common/shading_pass.glsl declares all of this):
//   binding 0  rgba32i  texel buffer  records: dispatch entries and triangle setups (above), read-only
//   binding 1  rgba32f  texel buffer  the pass's attributes: attribute_texels per band-local triangle
//   binding 2  r32i     texel buffer  the owner map, read-only
//   binding 3  storage buffer (std430) the pass's output: output_floats floats per texel, texel
//              (x, y) at float ((y - band_y0) * width + x) * output_floats (declare it float[] or, when
//              output_floats is a multiple of 4, vec4[]); every texel of the dispatch's tiles must be written
//   binding 4  rgba32f  texel buffer  the pass's extra per-band input (ShadingPass::fill_extra)
// Push constants: UvRasterPush; workgroup KILN_RASTER_GROUP^2, dispatch (tile / 8, rows / 8, entries).
#define KILN_SHADING_BINDING_RECORDS 0
#define KILN_SHADING_BINDING_ATTRIBUTES 1
#define KILN_SHADING_BINDING_OWNERS 2
#define KILN_SHADING_BINDING_OUTPUT 3
#define KILN_SHADING_BINDING_EXTRA 4

// Push constants of the coverage pass and of every shading pass, one band's dispatch. Offsets are in
// 16-byte texels of the records buffer. Dispatch z = entry - first_entry. The band holds image rows
// [band_y0, band_y0 + band_rows); its outputs' row 0 is image row band_y0.
KILN_STRUCT UvRasterPush {
  int32 first_entry;
  int32 entry_offset;
  int32 setup_offset;
  int32 list_offset;     // coverage only
  int32 band_y0;
  int32 band_rows;
  int32 width;           // image width: output rows are this many texels apart
  int32 height;          // image height
};

// uv_raster_jfa.comp: workgroups of 64 texels of one row; a dispatch covers up to this many rectangles.
#define KILN_JFA_GROUP_X 64
// uv_raster_jfa.comp's specialization constant 0: a jump-flooding step, or the exact two-pass search of
// a small padding (columns, then rows).
#define KILN_JFA_MODE_STEP 0
#define KILN_JFA_MODE_COLUMNS 1
#define KILN_JFA_MODE_ROWS 2
// Paddings up to this many texels use the exact two-pass search (its loads grow with the padding).
#define KILN_PAD_SEPARABLE_MAX 32
#define KILN_JFA_MAX_RECTS_PER_DISPATCH 65535

// Push constants of uv_raster_jfa.comp: one jump-flooding pass with offsets of `step` texels over a
// window of whole image rows [window_y0, window_y0 + rows), computing only the texels of the rectangles
// (x0, window row r0, width, height) from first_rect (dispatch z = rectangle - first_rect). Seeds are
// packed texel positions (y << 16) | x, -1 = none.
KILN_STRUCT UvJfaPush {
  int32 width;
  int32 rows;
  int32 window_y0;
  int32 step;
  int32 first_rect;
};

#ifdef __cplusplus
static_assert(sizeof(HeightNormalPush) == 64, "push constant layout must match GLSL std430");
static_assert(sizeof(UvRasterPush) == 32, "push constant layout must match GLSL std430");
static_assert(sizeof(UvJfaPush) == 20, "push constant layout must match GLSL std430");
}  // namespace kiln::gpu
#else
#undef int32
#undef float32
#endif
#undef KILN_STRUCT

#endif
