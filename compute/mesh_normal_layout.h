// Layout of the mesh normal shading pass (compute/mesh_normal.comp, src/mesh_normal.cpp), shared by
// C++ and GLSL. The pass is a uv_raster shading pass (compute/common/shading_pass.glsl): its bindings
// and push constants are those; what is its own is below.
#ifndef KILN_MESH_NORMAL_LAYOUT_H
#define KILN_MESH_NORMAL_LAYOUT_H

// Specialization constant ids (0 is the raster's samples per axis).
#define KILN_MN_SPEC_ANALYTIC 1    // KILN_ANALYTIC_* of analytic_fields.h: the truth to compare with
#define KILN_MN_SPEC_BITANGENT 2   // 0 vertex, 1 pixel
#define KILN_MN_SPEC_ENCODING 3    // KILN_ENCODING_* (layouts.h)
#define KILN_MN_SPEC_Y_DOWN 4      // 0 up, 1 down
#define KILN_MN_SPEC_TS_FORMAT 5   // KILN_MN_FORMAT_* of the tangent-space output
#define KILN_MN_SPEC_OS_FORMAT 6   // and of the object-space output

// What a stored value is rounded to, so that the error figures describe exactly what the file holds.
#define KILN_MN_FORMAT_FLOAT 0
#define KILN_MN_FORMAT_HALF 1   // the nearest half (ties to even); the texel holds the half's value
#define KILN_MN_FORMAT_UNORM16 2  // round(clamp(x, 0, 1) * 65535); the texel holds the integer

// Attributes of a triangle (rgba32f texels), packed so that the tangent-space pass loads 7 texels (on
// lavapipe each load is a gather, issued at every sample: both sides of the reload's `if` run):
// (N0.xyz, P_u.x) (N1.xyz, P_u.y) (N2.xyz, P_u.z), the corners' world normals and P_u; (T_k.xyz, w_k)
// for k = 0..2, the tangents; (P_v.xyz, |1 / 2A|), |1 / 2A| of the snapped UV triangle set by the
// rasterizer (ShadingPass::inverse_area_float, for owner_barycentrics); then the rows of the linear map
// from world to the primitive's own coordinates for normals (the transpose of the node's linear part; xyz).
#define KILN_MN_ATTR_NORMAL_PU 0
#define KILN_MN_ATTR_TANGENT 3
#define KILN_MN_ATTR_PV 6
#define KILN_MN_ATTR_INVERSE_AREA_FLOAT (4 * KILN_MN_ATTR_PV + 3)
#define KILN_MN_ATTR_OBJECT 7
#define KILN_MN_ATTRIBUTE_TEXELS 10

// The extra input: the band's window of height derivatives (h_u, h_v, r_u, r_v per height texel,
// row-major, src/height_derivatives.h). Its columns are KILN_MN_WINDOW_COL0 .. W_h + 1 (the whole
// width and two texels of slack on each side); for output rows [y0, y1) of H_o rows and a height map of
// H_h rows, its rows are (2 y0 H_h + H_o) / (2 H_o) - 2 .. (2 y1 H_h + H_o) / (2 H_o) + 1 in integer
// division (the rows bilinear sampling reads, floor(v H_h - 0.5) and the next, and one of slack each
// side). The device derives the window from these constants and the band's push constants, so no
// header is loaded per invocation.
#define KILN_MN_WINDOW_COL0 -2
#define KILN_MN_WINDOW_MARGIN 2
// Specialization constants of the window and of the sampling (floats as their bits).
#define KILN_MN_SPEC_HEIGHT_WIDTH 8    // W_h: height-map texels per row
#define KILN_MN_SPEC_HEIGHT_HEIGHT 9   // H_h: height-map rows
#define KILN_MN_SPEC_TO_HEIGHT_X 10    // float: height-map texels per unit of a sample's nu (W_h / (2 S W))
#define KILN_MN_SPEC_TO_HEIGHT_Y 11    // float: the same along y (H_h / (2 S H))
#define KILN_MN_SPEC_ANALYTIC_SCALE 12 // float: the analytic field's height scale
#define KILN_MN_SPEC_ALIGNED 13        // 1: the height map has the output's size and S is 1, 2 or 4, so
                                       //   a texel's samples read only the 3 x 3 window texels around it

// The output: 12 floats a texel (three vec4) with an object-space output:
//   0-2 tangent-space stored values, 3 mask + 2 * flags (KILN_MN_FLAG_*),
//   4-6 object-space stored values, 7 the tangent-space file loss (degrees), 8 the object-space one,
//   9 discretization estimate (degrees; -1 on rows it is not estimated on), 10 error of the
//   tangent-space file against the analytic truth, 11 of the object-space file (-1 without one);
// 8 floats (two vec4) without one: 0-3 as above, 4 the tangent-space file loss, 5 the discretization
// estimate, 6 the analytic error, 7 unused.
// The maps keep the first 4 floats (7 with an object-space output); the figures go to statistics.
#define KILN_MN_OUTPUT_FLOATS 12
#define KILN_MN_OUTPUT_FLOATS_TS 8
#define KILN_MN_OUT_TS_LOSS 7
#define KILN_MN_OUT_OS_LOSS 8
#define KILN_MN_OUT_DISCRETIZATION 9
#define KILN_MN_OUT_TS_TRUTH 10
#define KILN_MN_OUT_OS_TRUTH 11
#define KILN_MN_OUT_TS_LOSS_TS 4
#define KILN_MN_OUT_DISCRETIZATION_TS 5
#define KILN_MN_OUT_TS_TRUTH_TS 6
#define KILN_MN_MASK_CHANNEL 3
#define KILN_MN_OS_CHANNEL 4
#define KILN_MN_MAP_FLOATS_TS 4
#define KILN_MN_MAP_FLOATS_OS 7
// The discretization estimate is evaluated on every KILN_MN_ESTIMATE_ROWS-th row, at each texel's sample
// 0 (a whole subgroup row of a tile takes the branch or none does, so a GPU skips it on the other rows;
// lavapipe runs its arithmetic on every row, masked, so it is kept to one sample of the unrolled loop).
#define KILN_MN_ESTIMATE_ROWS 4
#define KILN_MN_SPEC_WANT_OS 7   // 0: no object-space output: its work is skipped
#define KILN_MN_FLAG_SINGULAR_BUMP 1   // some sample kept the smooth normal: the bump determinant vanished
#define KILN_MN_FLAG_SINGULAR_FRAME 2  // some sample's [T B N] was singular: stored as +z

#endif
