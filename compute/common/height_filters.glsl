// Height derivative stencils of docs/conventions.md: along u, [s m s]^T (x) [-1 0 1]; along v the
// transpose. (s, m) = central (0, 1), sobel (1, 2), scharr (3, 10), prewitt (1, 1). The denominators
// (2, 8, 32, 6) and the texel counts are folded into HeightNormalPush.scale_u / scale_v.
#ifndef KILN_HEIGHT_FILTERS_GLSL
#define KILN_HEIGHT_FILTERS_GLSL

float filter_side_weight(int filter_id) {
  return filter_id == KILN_FILTER_SOBEL ? 1.0 : filter_id == KILN_FILTER_SCHARR ? 3.0
       : filter_id == KILN_FILTER_PREWITT ? 1.0 : 0.0;
}
float filter_middle_weight(int filter_id) {
  return filter_id == KILN_FILTER_SOBEL ? 2.0 : filter_id == KILN_FILTER_SCHARR ? 10.0 : 1.0;
}

// Unscaled derivative sums from a 3x3 neighbourhood: a = row above (j - 1), b = row j, c = row below
// (j + 1); each vec3 is (left, centre, right). Returns (sum along u, sum along v).
vec2 filter_sums(int filter_id, vec3 a, vec3 b, vec3 c) {
  float s = filter_side_weight(filter_id);
  float m = filter_middle_weight(filter_id);
  float du = (filter_id == KILN_FILTER_CENTRAL) ? (b.z - b.x)
                                                : s * (a.z - a.x) + m * (b.z - b.x) + s * (c.z - c.x);
  float dv = (filter_id == KILN_FILTER_CENTRAL) ? (c.y - a.y)
                                                : s * (c.x - a.x) + m * (c.y - a.y) + s * (c.z - a.z);
  return vec2(du, dv);
}

#endif
