#version 460
// height_normal: a height map becomes a tangent-space normal map on the unit quad.
// Bump mapping made permanent (Blinn 1978, docs/conventions.md "Height to normal"): on the unit quad
// P_u = +x, P_v = -y, n = +z, so the bump formula reduces to n' = normalize(-h_u, +h_v, 1), and the
// tangent frame is the identity, so the tangent-space normal is n' itself.
//
// Shape (NOTES.md, lavapipe measurements): storage texel buffers in and out (as fast as storage images
// there, and they need no copy: on a CPU or integrated device they are the host's own staging memory);
// each invocation walks a column strip of KILN_STRIP_ROWS rows keeping a 3x3 window in registers, so
// every height texel is loaded 3 times instead of 9. The alpha channel carries, per texel, the angle
// between the normal computed here and the one decoded from what the file stores; the host reduces it
// to the report's file-loss figures and never writes it.
#extension GL_GOOGLE_include_directive : require

#include "layouts.h"
#include "common/height_filters.glsl"
#include "common/normal_encoding.glsl"

#ifndef KILN_HALF_OUTPUT
#error "KILN_HALF_OUTPUT (1: RGBA half texels, 0: RGBA float texels) is set by the build"
#endif

layout(local_size_x = KILN_WORKGROUP_X, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = KILN_SPEC_FILTER) const int FILTER_ID = KILN_FILTER_CENTRAL;
layout(constant_id = KILN_SPEC_ENCODING) const int ENCODING = KILN_ENCODING_UNORM;
layout(constant_id = KILN_SPEC_Y_DOWN) const bool Y_DOWN = false;
layout(constant_id = KILN_SPEC_RESAMPLE) const bool RESAMPLE = false;

layout(set = 0, binding = 0, r32f) uniform readonly imageBuffer height_texels;
layout(set = 0, binding = 2, rgba32f) uniform readonly imageBuffer height_quads;  // the same memory
#if KILN_HALF_OUTPUT
// RGBA halves packed by hand (a uvec2 per texel): NOTES.md measures storage-buffer stores of uvec
// faster than format-converting image stores on lavapipe.
layout(set = 0, binding = 1, std430) writeonly buffer Normals { uvec2 normal_texels[]; };
#else
layout(set = 0, binding = 1, std430) writeonly buffer Normals { vec4 normal_texels[]; };
#endif

layout(push_constant) uniform Push { HeightNormalPush p; };

float height_at(int x, int y) { return imageLoad(height_texels, p.source_offset + y * p.source_pitch + x).r; }
vec4 row4(int x, int y) {
  return vec4(height_at(x - 1, y), height_at(x, y), height_at(x + 1, y), height_at(x + 2, y));
}

void store_normal(ivec2 texel, vec2 sums) {
  float h_u = p.scale_u * sums.x;
  float h_v = p.scale_v * sums.y;
  vec3 t = normalize(vec3(-h_u, h_v, 1.0));
  vec3 stored = encode_normal(t, ENCODING, Y_DOWN);
  int index = p.output_offset + texel.y * p.output_pitch + texel.x;
#if KILN_HALF_OUTPUT
  vec3 kept;
  uint hx = to_half(stored.x, kept.x), hy = to_half(stored.y, kept.y), hz = to_half(stored.z, kept.z);
  float loss = small_angle_degrees(t, decode_normal_unnormalized(kept, ENCODING, Y_DOWN));
  float kept_loss;
  normal_texels[index] = uvec2(hx | (hy << 16), hz | (to_half(loss, kept_loss) << 16));
#else
  float loss = small_angle_degrees(t, decode_normal_unnormalized(stored, ENCODING, Y_DOWN));
  normal_texels[index] = vec4(stored, loss);
#endif
}

int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// Bilinear position of output texel i over a height axis: x = ((2i + 1) N - No) / (2 No), split
// exactly into floor and fraction with integers (sizes are capped at 32768 so this fits in int).
void sample_position(int i, int output_size, int height_size, out int x0, out float fx) {
  int numerator = (2 * i + 1) * height_size - output_size;
  int denominator = 2 * output_size;
  x0 = floor_div(numerator, denominator);
  fx = float(numerator - x0 * denominator) / float(denominator);
}

// Same size: four output columns per invocation. Output columns x .. x + 3 of the tile read source
// columns x + 3 .. x + 8 (the region starts 4 texels left of the tile and its pitch is a multiple of
// 4), which are three aligned vec4 loads per row: 0.75 loads per texel instead of 3.
void load_row6(int quad_index, int y, out float row[6]) {
  int base = (p.source_offset + y * p.source_pitch) / 4 + quad_index;
  vec4 l = imageLoad(height_quads, base);
  vec4 c = imageLoad(height_quads, base + 1);
  vec4 r = imageLoad(height_quads, base + 2);
  row = float[6](l.w, c.x, c.y, c.z, c.w, r.x);
}

void bake_same_size() {
  int q = int(gl_GlobalInvocationID.x);
  int x = KILN_COLUMNS_PER_INVOCATION * q;
  int y0 = int(gl_GlobalInvocationID.y) * KILN_STRIP_ROWS;
  if (x >= p.tile_width || y0 >= p.tile_height) return;
  int rows = min(KILN_STRIP_ROWS, p.tile_height - y0);
  int sy = y0 + p.tile_origin_y - p.source_origin_y;
  float a[6], b[6], c[6];
  load_row6(q, sy - 1, a);
  load_row6(q, sy, b);
  for (int r = 0; r < rows; ++r) {
    load_row6(q, sy + r + 1, c);
    for (int k = 0; k < KILN_COLUMNS_PER_INVOCATION; ++k)
      if (x + k < p.tile_width)
        store_normal(ivec2(x + k, y0 + r), filter_sums(FILTER_ID, vec3(a[k], a[k + 1], a[k + 2]),
                                                      vec3(b[k], b[k + 1], b[k + 2]),
                                                      vec3(c[k], c[k + 1], c[k + 2])));
    a = b;
    b = c;
  }
}

// Another output size: the filter at the 4 height texels around each texel centre, bilinearly.
void bake_resampled() {
  int x = int(gl_GlobalInvocationID.x);
  int y0 = int(gl_GlobalInvocationID.y) * KILN_STRIP_ROWS;
  if (x >= p.tile_width || y0 >= p.tile_height) return;
  int rows = min(KILN_STRIP_ROWS, p.tile_height - y0);
  int hx;
  float fx;
  sample_position(x + p.tile_origin_x, p.output_width, p.height_width, hx, fx);
  int lx = hx - p.source_origin_x;
  for (int r = 0; r < rows; ++r) {
    int hy;
    float fy;
    sample_position(y0 + r + p.tile_origin_y, p.output_height, p.height_height, hy, fy);
    int ly = hy - p.source_origin_y;
    vec4 r0 = row4(lx, ly - 1), r1 = row4(lx, ly), r2 = row4(lx, ly + 1), r3 = row4(lx, ly + 2);
    vec2 s00 = filter_sums(FILTER_ID, r0.xyz, r1.xyz, r2.xyz);
    vec2 s10 = filter_sums(FILTER_ID, r0.yzw, r1.yzw, r2.yzw);
    vec2 s01 = filter_sums(FILTER_ID, r1.xyz, r2.xyz, r3.xyz);
    vec2 s11 = filter_sums(FILTER_ID, r1.yzw, r2.yzw, r3.yzw);
    store_normal(ivec2(x, y0 + r), mix(mix(s00, s10, fx), mix(s01, s11, fx), fy));
  }
}

void main() {
  if (RESAMPLE)
    bake_resampled();
  else
    bake_same_size();
}
