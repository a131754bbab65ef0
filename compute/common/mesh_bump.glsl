// The bump formula on a mesh and the tangent-frame encode of docs/conventions.md ("Height to normal",
// "Tangent-space normal maps"), for the mesh normal shading pass.
#ifndef KILN_MESH_BUMP_GLSL
#define KILN_MESH_BUMP_GLSL

// A frame is singular, and the smooth normal is kept, when the smooth normal is within 0.06 degrees of
// the triangle's plane (|det| <= 1e-3 |P_u x P_v|): the bump formula divides by that determinant.
const float KILN_SINGULAR_BUMP = 1e-3;
// The interpolated [T B N] is singular when its determinant is below 1e-6 of |T| |B| |N|.
const float KILN_SINGULAR_FRAME = 1e-6;

// n' = normalize(n - g), g = (h_u R1 + h_v R2) / det, R1 = P_v x n, R2 = n x P_u, det = P_u . R1.
// Returns false (and n) where the determinant is singular.
bool bump_normal(vec3 n, vec3 pu, vec3 pv, vec2 dh, out vec3 bumped) {
  // h_u R1 + h_v R2 = (h_u P_v - h_v P_u) x n, and det = n . (P_u x P_v): one cross product a sample.
  vec3 face = cross(pu, pv);
  float det = dot(n, face);
  bumped = n;
  if (!(abs(det) > KILN_SINGULAR_BUMP * length(face))) return false;
  vec3 m = n - cross(dh.x * pv - dh.y * pu, n) / det;
  float l2 = dot(m, m);
  if (!(l2 > 0.0) || isinf(l2)) return false;
  bumped = m * inversesqrt(l2);
  return true;
}

// The tangent-space vector t = normalize([T B N]^-1 w) by the adjugate (no division but the norm). The
// singular test in squares (T and N are unit vectors interpolated, B about as long: no overflow).
// Returns false (and +z: the decode then gives the smooth normal) where [T B N] is singular.
bool to_tangent_space(vec3 T, vec3 B, vec3 N, vec3 w, out vec3 t) {
  vec3 bn = cross(B, N), nt = cross(N, T), tb = cross(T, B);
  float det = dot(T, bn);
  t = vec3(0.0, 0.0, 1.0);
  if (!(det * det > KILN_SINGULAR_FRAME * KILN_SINGULAR_FRAME * dot(T, T) * dot(B, B) * dot(N, N))) return false;
  vec3 m = vec3(dot(bn, w), dot(nt, w), dot(tb, w)) * sign(det);
  float l2 = dot(m, m);
  if (!(l2 > 0.0) || isinf(l2)) return false;
  t = m * inversesqrt(l2);
  return true;
}

#endif
