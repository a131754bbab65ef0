// Tangent-space normal encoding of docs/conventions.md and the engine's decode, used to measure
// what the written file loses.
#ifndef KILN_NORMAL_ENCODING_GLSL
#define KILN_NORMAL_ENCODING_GLSL

// t: unit tangent-space normal -> stored rgb.
vec3 encode_normal(vec3 t, int encoding, bool y_down) {
  if (y_down) t.y = -t.y;
  return encoding == KILN_ENCODING_UNORM ? 0.5 * t + 0.5 : t;
}

// Stored rgb -> tangent-space normal as an engine decodes it, before its normalization.
vec3 decode_normal_unnormalized(vec3 rgb, int encoding, bool y_down) {
  vec3 t = encoding == KILN_ENCODING_UNORM ? 2.0 * rgb - 1.0 : rgb;
  if (y_down) t.y = -t.y;
  return t;
}

// Rounds x to the nearest half-float value, ties to even, by integer arithmetic (packHalf2x16 is ~4x
// slower on lavapipe); returns the IEEE half bits and sets `kept` to the rounded value. Valid for
// |x| <= 65504: normal halves keep 10 mantissa bits; below 2^-14 the half grid is uniform with step
// 2^-24 (the mantissa m then reaches 1024 = the smallest normal's bits when it rounds up). The shader
// stores these bits, so the file holds exactly the value the loss figure was computed from.
uint to_half(float x, out float kept) {
  uint bits = floatBitsToUint(x);
  uint sign = (bits >> 16) & 0x8000u;
  uint rounded = (bits + 0x0FFFu + ((bits >> 13) & 1u)) & 0xFFFFE000u;
  float m = roundEven(abs(x) * 16777216.0);
  bool tiny = abs(x) < 6.103515625e-05;
  kept = tiny ? uintBitsToFloat(floatBitsToUint(m * (1.0 / 16777216.0)) | (sign << 16)) : uintBitsToFloat(rounded);
  return sign | (tiny ? uint(m) : ((rounded & 0x7fffffffu) - 0x38000000u) >> 13);
}

// Angle between two unit vectors in degrees; atan2 form, accurate for tiny angles.
float angle_degrees(vec3 a, vec3 b) {
  return degrees(atan(length(cross(a, b)), dot(a, b)));
}

// The angle in degrees between a unit vector t and a vector d (not normalized) less than 90 degrees
// from it, cheaply: sin = |t x d| / |d| in one square root, then asin by its series x + x^3 / 6
// (relative error below 1e-6 up to 5 degrees; file losses are hundredths of a degree).
float small_angle_degrees(vec3 t, vec3 d) {
  vec3 c = cross(t, d);
  float s = sqrt(dot(c, c) / dot(d, d));
  return degrees(s + s * s * s * (1.0 / 6.0));
}

#endif
