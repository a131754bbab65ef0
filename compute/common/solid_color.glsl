// solid_color: the colour table of a solid texture and what a pattern stores (docs/conventions.md,
// "Solid textures"). Included after the user's code (a user pattern never sees a binding): the shader
// defines KILN_SOLID_TABLE(k), the table's texel k, first.
#ifndef KILN_SOLID_COLOR_GLSL
#define KILN_SOLID_COLOR_GLSL

// The colour table (positions ascending), clamped at its ends, linear between entries.
vec4 kiln_color(float v) {
  float t = kiln_signed != 0 ? 0.5 * (v + 1.0) : v;
  vec4 previous = KILN_SOLID_TABLE(1);
  float previous_position = KILN_SOLID_TABLE(0).x;
  if (t <= previous_position) return previous;
  for (int k = 1; k < kiln_colors; ++k) {
    float position = KILN_SOLID_TABLE(KILN_SOLID_TABLE_TEXELS * k).x;
    vec4 color = KILN_SOLID_TABLE(KILN_SOLID_TABLE_TEXELS * k + 1);
    if (t <= position) {
      float span = position - previous_position;
      return span > 0.0 ? mix(previous, color, (t - previous_position) / span) : color;
    }
    previous = color;
    previous_position = position;
  }
  return previous;
}

// What the pattern stores: RGBA through the table, or the raw value in x.
vec4 kiln_solid_output(vec4 raw) {
  if (kiln_rgba != 0) return raw;
  // A user pattern's loop-limit NaN (common/solid_user_value.glsl) stays that NaN, which the table's
  // clamp would turn into a colour.
  if (kiln_pattern_id == KILN_PATTERN_USER && kiln_colors > 0 && floatBitsToUint(raw.x) == KILN_LOOP_LIMIT_NAN_BITS)
    return raw;
  if (kiln_colors > 0) return kiln_color(raw.x);
  return vec4(raw.x, 0.0, 0.0, 0.0);
}

#endif
