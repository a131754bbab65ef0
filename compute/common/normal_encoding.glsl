// Tangent-space normal encoding of docs/conventions.md and the engine's decode, used to measure
// what the written file loses.
#ifndef KILN_NORMAL_ENCODING_GLSL
#define KILN_NORMAL_ENCODING_GLSL

// t: unit tangent-space normal -> stored rgb.
vec3 encode_normal(vec3 t, int encoding, bool y_down) {
  if (y_down) t.y = -t.y;
  return encoding == KILN_ENCODING_UNORM ? 0.5 * t + 0.5 : t;
}

// Stored rgb -> unit tangent-space normal, as an engine decodes it.
vec3 decode_normal(vec3 rgb, int encoding, bool y_down) {
  vec3 t = encoding == KILN_ENCODING_UNORM ? 2.0 * rgb - 1.0 : rgb;
  if (y_down) t.y = -t.y;
  return normalize(t);
}

// Round to what an rgba16f texel keeps (round to nearest even, as the store conversion does).
vec3 quantize_half(vec3 v) {
  return vec3(unpackHalf2x16(packHalf2x16(v.xy)), unpackHalf2x16(packHalf2x16(vec2(v.z, 0.0))).x);
}

// Angle between two unit vectors in degrees; atan2 form, accurate for tiny angles.
float angle_degrees(vec3 a, vec3 b) {
  return degrees(atan(length(cross(a, b)), dot(a, b)));
}

#endif
