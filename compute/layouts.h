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

#ifdef __cplusplus
static_assert(sizeof(HeightNormalPush) == 64, "push constant layout must match GLSL std430");
}  // namespace kiln::gpu
#else
#undef int32
#undef float32
#endif
#undef KILN_STRUCT

#endif
