#version 460
// mesh_normal: the mesh normal-map shading pass (docs/conventions.md, "Normal maps on a mesh"). Per
// sample point of a texel: the owner triangle's smooth normal, P_u and P_v, the filtered height
// derivatives sampled bilinearly at the sample's (u, v), the bump formula, and the result in the
// tangent frame an engine decodes with and in the primitive's own coordinates; per texel the
// normalized mean of the covered samples, rounded as the file stores it, with its error figures.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "layouts.h"
#include "mesh_normal_layout.h"
#include "common/shading_pass.glsl"
#include "common/analytic.glsl"
#include "common/mesh_bump.glsl"
#include "common/normal_encoding.glsl"

layout(constant_id = KILN_MN_SPEC_ANALYTIC) const int ANALYTIC = KILN_ANALYTIC_NONE;
layout(constant_id = KILN_MN_SPEC_BITANGENT) const int PIXEL_BITANGENT = 0;
layout(constant_id = KILN_MN_SPEC_ENCODING) const int ENCODING = KILN_ENCODING_UNORM;
layout(constant_id = KILN_MN_SPEC_Y_DOWN) const int Y_DOWN = 0;
layout(constant_id = KILN_MN_SPEC_TS_FORMAT) const int TS_FORMAT = KILN_MN_FORMAT_HALF;
layout(constant_id = KILN_MN_SPEC_OS_FORMAT) const int OS_FORMAT = KILN_MN_FORMAT_HALF;
layout(constant_id = KILN_MN_SPEC_WANT_OS) const int WANT_OS = 1;
layout(constant_id = KILN_MN_SPEC_HEIGHT_WIDTH) const int HEIGHT_WIDTH = 1;
layout(constant_id = KILN_MN_SPEC_HEIGHT_HEIGHT) const int HEIGHT_HEIGHT = 1;
layout(constant_id = KILN_MN_SPEC_TO_HEIGHT_X) const float TO_HEIGHT_X = 1.0;
layout(constant_id = KILN_MN_SPEC_TO_HEIGHT_Y) const float TO_HEIGHT_Y = 1.0;
layout(constant_id = KILN_MN_SPEC_ANALYTIC_SCALE) const float ANALYTIC_SCALE = 1.0;
layout(constant_id = KILN_MN_SPEC_ALIGNED) const int ALIGNED = 0;
const int WINDOW_COLS = HEIGHT_WIDTH + 2 * KILN_MN_WINDOW_MARGIN;

layout(set = 0, binding = KILN_SHADING_BINDING_OUTPUT, std430) writeonly buffer Normals { vec4 normals[]; };

vec3 normalize_or(vec3 v, vec3 fallback) {
  float l2 = dot(v, v);
  return l2 > 1e-30 && !isinf(l2) ? v * inversesqrt(l2) : fallback;
}

// The value the file holds for x, and (through `value`) what a reader takes it for.
float quantize(float x, int format, out float value) {
  if (format == KILN_MN_FORMAT_HALF) {
    to_half(x, value);
    return value;
  }
  if (format == KILN_MN_FORMAT_UNORM16) {
    float k = roundEven(clamp(x, 0.0, 1.0) * 65535.0);
    value = k / 65535.0;
    return k;
  }
  value = x;
  return x;
}

vec3 quantize3(vec3 x, int format, out vec3 value) {
  vec3 stored;
  stored.x = quantize(x.x, format, value.x);
  stored.y = quantize(x.y, format, value.y);
  stored.z = quantize(x.z, format, value.z);
  return stored;
}

float angle_between(vec3 a, vec3 b) {
  float la = dot(a, a), lb = dot(b, b);
  if (!(la > 0.0) || !(lb > 0.0)) return 0.0;
  return degrees(atan(length(cross(a, b)), dot(a, b)));
}

// The derivative window (mesh_normal_layout.h, src/height_derivatives.h), clamped to its texels.
int g_row0, g_rows;
vec4 window_texel(int col, int row) {
  int c = clamp(col - KILN_MN_WINDOW_COL0, 0, WINDOW_COLS - 1), r = clamp(row - g_row0, 0, g_rows - 1);
  return imageLoad(extra, r * WINDOW_COLS + c);
}

void main() {
  ivec2 texel;
  int index;
  if (!shading_texel(texel, index)) return;
  {
    // Window rows (mesh_normal_layout.h): below 2^32 for sides up to 32768.
    uint y0 = uint(p.band_y0), y1 = uint(p.band_y0 + p.band_rows), hh = uint(HEIGHT_HEIGHT), ho = uint(p.height);
    g_row0 = int((2u * y0 * hh + ho) / (2u * ho)) - 2;
    g_rows = int((2u * y1 * hh + ho) / (2u * ho)) + 1 - g_row0 + 1;
  }
  const vec2 to_height = vec2(TO_HEIGHT_X, TO_HEIGHT_Y);
  bool estimate = texel.y % KILN_MN_ESTIMATE_ROWS == 0;

  vec3 ts_sum = vec3(0.0), ts_true_sum = vec3(0.0);
  float discretization = -1.0;
  vec3 os_sum = vec3(0.0), os_true_sum = vec3(0.0);
  vec3 t_mean = vec3(0.0), b_mean = vec3(0.0), n_mean = vec3(0.0);
  int covered = 0, flags = 0, loaded = -1;
  RasterSetup s;
  vec3 N0, N1, N2, T0, T1, T2, pu, pv, o0, o1, o2;
  vec3 w3;  // the corners' tangent signs
  float abs_inverse_area;  // |1 / 2A| (owner_barycentrics)
  // ALIGNED with S > 1: the 3 x 3 window texels around the texel, loaded at its first covered sample
  // (9 loads where the samples' bilinear lookups would make 4 S^2).
  vec4 around[9];
  bool loaded_around = false;
  // Unrolled: a pass reading the owner map indexes no array with q, and NIR would keep the loop
  // (3x the instructions: docs/benchmarks.md, "Deflate level 1 by default; the walk is cheap in time").
  [[unroll]] for (int q = 0; q < SAMPLES; ++q) {
    int tri = sample_owner(index, q);
    if (tri < 0) continue;
    if (tri != loaded) {
      if (!WALK_EDGES) s = triangle_setup(tri);
      int a = KILN_MN_ATTRIBUTE_TEXELS * tri;
      vec4 n0 = imageLoad(attributes, a + KILN_MN_ATTR_NORMAL_PU), n1 = imageLoad(attributes, a + KILN_MN_ATTR_NORMAL_PU + 1),
           n2 = imageLoad(attributes, a + KILN_MN_ATTR_NORMAL_PU + 2);
      N0 = n0.xyz, N1 = n1.xyz, N2 = n2.xyz;
      pu = vec3(n0.w, n1.w, n2.w);
      vec4 t0 = imageLoad(attributes, a + KILN_MN_ATTR_TANGENT), t1 = imageLoad(attributes, a + KILN_MN_ATTR_TANGENT + 1),
           t2 = imageLoad(attributes, a + KILN_MN_ATTR_TANGENT + 2);
      T0 = t0.xyz, T1 = t1.xyz, T2 = t2.xyz;
      w3 = vec3(t0.w, t1.w, t2.w);
      vec4 pv_area = imageLoad(attributes, a + KILN_MN_ATTR_PV);
      pv = pv_area.xyz;
      abs_inverse_area = pv_area.w;
      if (WANT_OS != 0) {
        o0 = imageLoad(attributes, a + KILN_MN_ATTR_OBJECT).xyz;
        o1 = imageLoad(attributes, a + KILN_MN_ATTR_OBJECT + 1).xyz;
        o2 = imageLoad(attributes, a + KILN_MN_ATTR_OBJECT + 2).xyz;
      }
      loaded = tri;
    }
    vec3 b = owner_barycentrics(s, abs_inverse_area, texel, q);
    // The frame as the engine interpolates it (docs/conventions.md): not normalized.
    vec3 N = b.x * N0 + b.y * N1 + b.z * N2;
    vec3 T = b.x * T0 + b.y * T1 + b.z * T2;
    vec3 B;
    if (PIXEL_BITANGENT != 0) {
      float w = dot(b, w3) < 0.0 ? -1.0 : 1.0;
      B = w * cross(N, T);
    } else {
      B = b.x * w3.x * cross(N0, T0) + b.y * w3.y * cross(N1, T1) + b.z * w3.z * cross(N2, T2);
    }
    int major = (b.x >= b.y && b.x >= b.z) ? 0 : (b.y >= b.z ? 1 : 2);
    vec3 n = normalize_or(N, major == 0 ? N0 : (major == 1 ? N1 : N2));

    // The sample's (u, v) = (nu / du, nv / dv), exactly; its place among the height texels.
    int nu = 2 * (texel.x * S + q % S) + 1, du = 2 * S * p.width;
    int nv = 2 * (texel.y * S + q / S) + 1, dv = 2 * S * p.height;
    vec4 d;
    if (ALIGNED != 0 && S > 1) {
      // h = texel + c with c = (2 a + 1) / (2 S) - 0.5 exactly (S a power of two): the same floor and
      // fraction as below, from constants, and the same four texels, from `around`.
      if (!loaded_around) {
        for (int dy = 0; dy < 3; ++dy)
          for (int dx = 0; dx < 3; ++dx) around[3 * dy + dx] = window_texel(texel.x - 1 + dx, texel.y - 1 + dy);
        loaded_around = true;
      }
      vec2 c = vec2(float(2 * (q % S) + 1), float(2 * (q / S) + 1)) / float(2 * S) - 0.5;
      ivec2 o = ivec2(c.x < 0.0 ? 0 : 1, c.y < 0.0 ? 0 : 1);  // floor(c) + 1: i0's place in `around`
      vec2 f = vec2(c.x < 0.0 ? c.x + 1.0 : c.x, c.y < 0.0 ? c.y + 1.0 : c.y);
      d = mix(mix(around[3 * o.y + o.x], around[3 * o.y + o.x + 1], f.x),
              mix(around[3 * o.y + o.x + 3], around[3 * o.y + o.x + 4], f.x), f.y);
    } else {
      vec2 h = vec2(float(nu), float(nv)) * to_height - 0.5;
      vec2 h0 = floor(h);
      vec2 f = h - h0;
      ivec2 i0 = ivec2(h0);
      d = window_texel(i0.x, i0.y);
      if (f.x != 0.0 || f.y != 0.0) {
        vec4 d10 = window_texel(i0.x + 1, i0.y), d01 = window_texel(i0.x, i0.y + 1), d11 = window_texel(i0.x + 1, i0.y + 1);
        d = mix(mix(d, d10, f.x), mix(d01, d11, f.x), f.y);
      }
    }

    vec3 bumped;
    if (!bump_normal(n, pu, pv, d.xy, bumped)) flags |= KILN_MN_FLAG_SINGULAR_BUMP;
    vec3 t;
    if (!to_tangent_space(T, B, N, bumped, t)) flags |= KILN_MN_FLAG_SINGULAR_FRAME;
    ts_sum += t;
    if (WANT_OS != 0)
      os_sum += normalize_or(vec3(dot(o0, bumped), dot(o1, bumped), dot(o2, bumped)), vec3(0.0, 0.0, 1.0));
    // The filter's discretization at sample 0 (when covered): the angle between its bumped normal and
    // the reference stencil's (docs/conventions.md). Only the unrolled loop's first copy has this code.
    if (estimate && q == 0) {
      vec3 bumped_ref;
      bump_normal(n, pu, pv, d.zw, bumped_ref);
      discretization = angle_between(bumped, bumped_ref);
    }
    if (ANALYTIC != KILN_ANALYTIC_NONE) {
      vec3 bumped_true, t_true;
      bump_normal(n, pu, pv, ANALYTIC_SCALE * analytic_derivatives(ANALYTIC, nu, du, nv, dv), bumped_true);
      to_tangent_space(T, B, N, bumped_true, t_true);
      ts_true_sum += t_true;
      if (WANT_OS != 0)
        os_true_sum += normalize_or(vec3(dot(o0, bumped_true), dot(o1, bumped_true), dot(o2, bumped_true)), vec3(0.0, 0.0, 1.0));
    }
    t_mean += T;
    b_mean += B;
    n_mean += N;
    ++covered;
  }

  int o = (WANT_OS != 0 ? 3 : 2) * index;  // vec4s a texel (mesh_normal_layout.h)
  if (covered == 0) {
    // Background (docs/conventions.md): +z in tangent space, 0 in object space, mask 0.
    vec3 value;
    vec3 stored = quantize3(encode_normal(vec3(0.0, 0.0, 1.0), ENCODING, Y_DOWN != 0), TS_FORMAT, value);
    normals[o] = vec4(stored, 0.0);
    if (WANT_OS != 0) {
      normals[o + 1] = vec4(0.0);
      normals[o + 2] = vec4(0.0, -1.0, -1.0, -1.0);
    } else {
      normals[o + 1] = vec4(0.0, -1.0, -1.0, 0.0);
    }
    return;
  }
  // The texel's frame: the mean of its samples' (for one sample, exactly the engine's).
  mat3 M = mat3(t_mean, b_mean, n_mean);
  vec3 ts = normalize_or(ts_sum, vec3(0.0, 0.0, 1.0));
  vec3 ts_value;
  vec3 ts_stored = quantize3(encode_normal(ts, ENCODING, Y_DOWN != 0), TS_FORMAT, ts_value);
  vec3 ts_decoded = decode_normal_unnormalized(ts_value, ENCODING, Y_DOWN != 0);
  vec3 world = M * ts;
  float ts_loss = angle_between(world, M * ts_decoded);

  vec3 os_stored = vec3(0.0), os_decoded = vec3(0.0);
  float os_loss = 0.0;
  if (WANT_OS != 0) {
    vec3 os = normalize_or(os_sum, vec3(0.0, 0.0, 1.0));
    vec3 os_value;
    os_stored = quantize3(0.5 * os + 0.5, OS_FORMAT, os_value);
    os_decoded = 2.0 * os_value - 1.0;
    os_loss = angle_between(os, os_decoded);
  }
  float ts_truth = -1.0, os_truth = -1.0;
  if (ANALYTIC != KILN_ANALYTIC_NONE) {
    ts_truth = angle_between(M * ts_decoded, M * normalize_or(ts_true_sum, vec3(0.0, 0.0, 1.0)));
    if (WANT_OS != 0) os_truth = angle_between(os_decoded, os_true_sum);
  }
  float mask = float(covered) / float(SAMPLES);
  normals[o] = vec4(ts_stored, mask + 2.0 * float(flags));
  if (WANT_OS != 0) {
    normals[o + 1] = vec4(os_stored, ts_loss);
    normals[o + 2] = vec4(os_loss, discretization, ts_truth, os_truth);
  } else {
    normals[o + 1] = vec4(ts_loss, discretization, ts_truth, 0.0);
  }
}
