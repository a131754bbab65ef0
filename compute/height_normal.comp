#version 460
// height_normal: a height map becomes a tangent-space normal map on the unit quad.
// Bump mapping made permanent (Blinn 1978, docs/conventions.md "Height to normal"): on the unit quad
// P_u = +x, P_v = -y, n = +z, so the bump formula reduces to n' = normalize(-h_u, +h_v, 1), and the
// tangent frame is the identity, so the tangent-space normal is n' itself.
//
// Shape (NOTES.md, lavapipe measurements): storage image in, storage image out, each invocation walks
// a column strip of KILN_STRIP_ROWS rows keeping a 3x3 window in registers, so every height texel is
// loaded 3 times instead of 9. The alpha channel carries, per texel, the angle between the normal
// computed here and the one decoded from what the file stores; the host reduces it to the report's
// file-loss figures and never writes it.
#extension GL_GOOGLE_include_directive : require

#include "layouts.h"
#include "common/height_filters.glsl"
#include "common/normal_encoding.glsl"

#ifndef KILN_OUTPUT_FORMAT
#error "KILN_OUTPUT_FORMAT (rgba16f or rgba32f) is set by the build"
#endif

layout(local_size_x = KILN_WORKGROUP_X, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = KILN_SPEC_FILTER) const int FILTER_ID = KILN_FILTER_CENTRAL;
layout(constant_id = KILN_SPEC_ENCODING) const int ENCODING = KILN_ENCODING_UNORM;
layout(constant_id = KILN_SPEC_Y_DOWN) const bool Y_DOWN = false;
layout(constant_id = KILN_SPEC_HALF_OUTPUT) const bool HALF_OUTPUT = true;
layout(constant_id = KILN_SPEC_RESAMPLE) const bool RESAMPLE = false;

layout(set = 0, binding = 0, r32f) uniform readonly image2D height_tile;
layout(set = 0, binding = 1, KILN_OUTPUT_FORMAT) uniform writeonly image2D normal_tile;

layout(push_constant) uniform Push { HeightNormalPush p; };

float height_at(int x, int y) { return imageLoad(height_tile, ivec2(x, y)).r; }
vec3 row3(int x, int y) { return vec3(height_at(x - 1, y), height_at(x, y), height_at(x + 1, y)); }
vec4 row4(int x, int y) {
  return vec4(height_at(x - 1, y), height_at(x, y), height_at(x + 1, y), height_at(x + 2, y));
}

void store_normal(ivec2 texel, vec2 sums) {
  float h_u = p.scale_u * sums.x;
  float h_v = p.scale_v * sums.y;
  vec3 t = normalize(vec3(-h_u, h_v, 1.0));
  vec3 stored = encode_normal(t, ENCODING, Y_DOWN);
  vec3 kept = HALF_OUTPUT ? quantize_half(stored) : stored;
  float loss = angle_degrees(t, decode_normal(kept, ENCODING, Y_DOWN));
  imageStore(normal_tile, texel, vec4(stored, loss));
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

void main() {
  int x = int(gl_GlobalInvocationID.x);
  int y0 = int(gl_GlobalInvocationID.y) * KILN_STRIP_ROWS;
  if (x >= p.tile_width || y0 >= p.tile_height) return;
  int rows = min(KILN_STRIP_ROWS, p.tile_height - y0);

  if (!RESAMPLE) {
    // Output texel (x, y) of the tile reads height tile texel (sx, sy) and its 8 neighbours.
    int sx = x + p.tile_origin_x - p.source_origin_x;
    int sy = y0 + p.tile_origin_y - p.source_origin_y;
    vec3 a = row3(sx, sy - 1);
    vec3 b = row3(sx, sy);
    for (int r = 0; r < rows; ++r) {
      vec3 c = row3(sx, sy + r + 1);
      store_normal(ivec2(x, y0 + r), filter_sums(FILTER_ID, a, b, c));
      a = b;
      b = c;
    }
  } else {
    // Another output size: the filter at the 4 height texels around the texel centre, bilinearly.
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
}
