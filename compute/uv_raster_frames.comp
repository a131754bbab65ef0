#version 460
// uv_raster_frames: the frames shading pass. Per texel, from the owner of each of its sample points
// (uv_raster.comp), the mean world position, the normalized mean shading normal and tangent, and the
// covered fraction of its samples (docs/conventions.md, "UV rasterization and frames").
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "layouts.h"
#include "common/shading_pass.glsl"

// A storage buffer: at 4096^2 on lavapipe its vec4 stores took 0.45 s less than rgba32f texel-buffer
// stores (the frames are 48 bytes a texel). The inputs stay in texel buffers, whose loads measured
// faster than storage-buffer loads (NOTES.md too).
layout(set = 0, binding = KILN_SHADING_BINDING_OUTPUT, std430) writeonly buffer Frames { vec4 frames[]; };

// normalize(v), or `fallback` when v has (almost) no length: NaN never reaches the output.
vec3 normalize_or(vec3 v, vec3 fallback) {
  float l2 = dot(v, v);
  return l2 > 1e-24 ? v * inversesqrt(l2) : fallback;
}

void main() {
  ivec2 texel;
  int index;
  if (!shading_texel(texel, index)) return;
  int out_index = KILN_FRAME_TEXELS * index;

  // Per covered sample, in sample order, the interpolated surface; a triangle's data is loaded again
  // only when the owner changes.
  vec3 position_sum = vec3(0.0), normal_sum = vec3(0.0), tangent_sum = vec3(0.0);
  vec3 first_normal = vec3(0.0), first_tangent = vec3(0.0);
  int covered = 0, negative_w = 0;
  int loaded = -1;
  RasterSetup s;
  float abs_inverse_area;  // |1 / 2A| (owner_barycentrics)
  vec3 P0, P1, P2, N0, N1, N2;
  vec4 T0, T1, T2;
  // Unrolled: a pass reading the owner map indexes no array with q, and NIR would keep the loop
  // (3x the instructions: docs/benchmarks.md, "Deflate level 1 by default; the walk is cheap in time").
  [[unroll]] for (int q = 0; q < SAMPLES; ++q) {
    int tri = sample_owner(index, q);
    if (tri < 0) continue;
    if (tri != loaded) {
      if (!WALK_EDGES) s = triangle_setup(tri);
      int a = KILN_RASTER_ATTRIBUTE_TEXELS * tri;
      vec4 p0 = imageLoad(attributes, a);
      P0 = p0.xyz, abs_inverse_area = p0.w;
      P1 = imageLoad(attributes, a + 1).xyz, P2 = imageLoad(attributes, a + 2).xyz;
      N0 = imageLoad(attributes, a + 3).xyz, N1 = imageLoad(attributes, a + 4).xyz,
      N2 = imageLoad(attributes, a + 5).xyz;
      T0 = imageLoad(attributes, a + 6), T1 = imageLoad(attributes, a + 7), T2 = imageLoad(attributes, a + 8);
      loaded = tri;
    }
    vec3 b = owner_barycentrics(s, abs_inverse_area, texel, q);
    // The corner with the largest barycentric (the lowest on ties) gives the fallbacks and, where the
    // corners' w disagree, the sample's w.
    int major = (b.x >= b.y && b.x >= b.z) ? 0 : (b.y >= b.z ? 1 : 2);
    vec3 major_normal = major == 0 ? N0 : (major == 1 ? N1 : N2);
    vec4 major_tangent = major == 0 ? T0 : (major == 1 ? T1 : T2);
    vec3 n = normalize_or(b.x * N0 + b.y * N1 + b.z * N2, major_normal);
    vec3 t = normalize_or(b.x * T0.xyz + b.y * T1.xyz + b.z * T2.xyz, major_tangent.xyz);
    if (covered == 0) {
      first_normal = n;
      first_tangent = t;
    }
    position_sum += b.x * P0 + b.y * P1 + b.z * P2;
    normal_sum += n;
    tangent_sum += t;
    negative_w += major_tangent.w < 0.0 ? 1 : 0;
    ++covered;
  }
  if (covered == 0) {
    frames[out_index] = vec4(0.0);
    frames[out_index + 1] = vec4(0.0);
    frames[out_index + 2] = vec4(0.0);
    return;
  }

  vec3 position = position_sum / float(covered);
  vec3 normal = normalize_or(normal_sum, first_normal);
  vec3 tangent = normalize_or(tangent_sum, first_tangent);
  float w = 2 * negative_w > covered ? -1.0 : 1.0;  // the majority of the samples; +1 on a tie
  float mask = float(covered) / float(SAMPLES);
  frames[out_index] = vec4(position, normal.x);
  frames[out_index + 1] = vec4(normal.yz, tangent.xy);
  frames[out_index + 2] = vec4(tangent.z, w, mask, 0.0);
}
