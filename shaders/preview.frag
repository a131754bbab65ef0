#version 460
// preview.frag: the raster preview's shading (docs/conventions.md, "Raster preview"). The normal map is
// decoded as an engine does (docs/conventions.md, "Tangent-space normal maps"): t = 2 rgb - 1 (unorm) or
// rgb (signed), t.y negated for --normal-y down, n = normalize(t.x T + t.y B + t.z N) with the
// interpolated, unnormalized T and N (MikkTSpace's pixel-shader rule) and B the interpolated vertex
// bitangent or w cross(N, T). One directional light plus ambient, Blinn-Phong, the diffuse term times the
// base colour texture (--base-color; white without one) at the fragment's own UV. Parallax occlusion mapping
// (docs/conventions.md, "Raster preview"): the relief carved below the surface, depth |s| (1 - h); the eye
// ray walks through it in texture space by layers, then a secant step between the last two.
#extension GL_GOOGLE_include_directive : require

#include "preview_layout.h"

layout(set = 0, binding = 0) uniform sampler2D normal_map;
layout(set = 0, binding = 1) uniform sampler2D height_map;
layout(set = 0, binding = 2) uniform sampler2D base_color;  // linear RGB; a white texel when none is given

layout(location = 0) in vec3 v_position;
layout(location = 1) in vec3 v_normal;
layout(location = 2) in vec4 v_tangent;
layout(location = 3) in vec3 v_bitangent;
layout(location = 4) in vec2 v_uv;

layout(location = 0) out vec4 out_color;

// The texture coordinate where the eye ray through this fragment meets the relief. P_u and P_v come from
// screen-space derivatives: [dP/dx dP/dy] = [P_u P_v] J, J the Jacobian of (u, v) over (x, y).
vec2 parallax_uv(vec3 N) {
  const float scale = abs(pc.camera.w);
  const bool inverted = pc.camera.w < 0.0;
  const vec3 dpdx = dFdx(v_position), dpdy = dFdy(v_position);
  const vec2 dudx = dFdx(v_uv), dudy = dFdy(v_uv);
  const float det = dudx.x * dudy.y - dudy.x * dudx.y;
  if (scale == 0.0 || abs(det) < 1e-30) return v_uv;
  const mat2 inv = mat2(dudy.y, -dudx.y, -dudy.x, dudx.x) / det;
  const vec3 p_u = dpdx * inv[0].x + dpdy * inv[0].y, p_v = dpdx * inv[1].x + dpdy * inv[1].y;
  const vec3 n = normalize(N);
  const vec3 d = normalize(v_position - pc.camera.xyz);
  const float dn = dot(d, n);
  if (dn >= -1e-4) return v_uv;
  // The ray's step along the surface per unit of depth, in (u, v): solve t = a P_u + b P_v (least squares).
  const vec3 t = (d - dn * n) / -dn;
  const float g11 = dot(p_u, p_u), g12 = dot(p_u, p_v), g22 = dot(p_v, p_v);
  const float g = g11 * g22 - g12 * g12;
  if (abs(g) < 1e-30) return v_uv;
  const vec2 per_depth = vec2(g22 * dot(t, p_u) - g12 * dot(t, p_v), g11 * dot(t, p_v) - g12 * dot(t, p_u)) / g;
  const int steps = int(pc.light.w * (2.0 + dn));  // steps head-on, twice at grazing angles
  const float layer = 1.0 / float(max(steps, 1));
  vec2 uv = v_uv, prev_uv = v_uv;
  float depth = 0.0, prev_gap = 0.0;
  for (int i = 0; i <= steps; ++i) {
    float h = textureLod(height_map, uv, 0.0).r;
    if (inverted) h = 1.0 - h;
    const float gap = (1.0 - h) - depth;  // > 0: the ray is still above the relief
    if (gap <= 0.0) {
      if (i == 0) return uv;
      return mix(prev_uv, uv, prev_gap / (prev_gap - gap));
    }
    prev_uv = uv, prev_gap = gap;
    depth += layer;
    uv += per_depth * (scale * layer);
  }
  return uv;
}

void main() {
  const int mode = pc.flags.x;
  vec3 n;
  if (mode == KILN_PREVIEW_GEOMETRIC) {
    n = normalize(v_normal);
  } else {
    const vec2 uv = mode == KILN_PREVIEW_PARALLAX ? parallax_uv(v_normal) : v_uv;
    const vec3 rgb = textureLod(normal_map, uv, 0.0).rgb;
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
  const vec3 colour = textureLod(base_color, v_uv, 0.0).rgb;
  out_color = vec4(albedo * colour * (ambient + ndl) + specular * spec, 1.0);
}
