#version 460
// preview.frag: the raster preview's shading (docs/conventions.md, "Raster preview"). The normal map is
// decoded as an engine does (docs/conventions.md, "Tangent-space normal maps"): t = 2 rgb - 1 (unorm) or
// rgb (signed), t.y negated for --normal-y down, n = normalize(t.x T + t.y B + t.z N) with the
// interpolated, unnormalized T and N (MikkTSpace's pixel-shader rule) and B the interpolated vertex
// bitangent or w cross(N, T). One directional light plus ambient, Blinn-Phong.
#extension GL_GOOGLE_include_directive : require

#include "preview_layout.h"

layout(set = 0, binding = 0) uniform sampler2D normal_map;

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec3 v_bitangent;
layout(location = 4) in vec2 v_uv;

layout(location = 0) out vec4 out_color;

void main() {
  const int mode = pc.flags.x;
  vec3 n;
  if (mode == KILN_PREVIEW_GEOMETRIC) {
    n = normalize(v_normal);
  } else {
    const vec3 rgb = texture(normal_map, v_uv).rgb;
    vec3 t = pc.flags.y == 0 ? 2.0 * rgb - 1.0 : rgb;
    if (pc.flags.z != 0) t.y = -t.y;
    const vec3 N = v_normal, T = v_tangent.xyz;
    const vec3 B = pc.flags.w == 0 ? v_bitangent : (v_tangent.w < 0.0 ? -1.0 : 1.0) * cross(N, T);
    n = normalize(t.x * T + t.y * B + t.z * N);
  }
  if (mode == KILN_PREVIEW_NORMALS) {
    out_color = vec4(0.5 * n + 0.5, 1.0);
    return;
  }
  const vec3 L = pc.light.xyz;
  const vec3 V = normalize(pc.camera.xyz - v_position);
  const vec3 H = normalize(L + V);
  const float ndl = max(dot(n, L), 0.0);
  const float spec = ndl > 0.0 ? pow(max(dot(n, H), 0.0), pc.material.w) : 0.0;
  const float albedo = pc.material.x, ambient = pc.material.y, specular = pc.material.z;
  out_color = vec4(vec3(albedo * (ambient + ndl) + specular * spec), 1.0);
}
