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
  if (kiln_colors > 0) return kiln_color(raw.x);
  return vec4(raw.x, 0.0, 0.0, 0.0);
}

// What a user pattern's texel or voxel stores, `stored` (after every loop of the invocation): the NaN of
// KILN_LOOP_LIMIT_NAN_BITS where the invocation's loops ran into lavapipe's limit. gallivm ends every loop
// once an invocation's loops have taken 65,535 turns in all, whatever their conditions (docs/conventions.md,
// "User patterns"); its counter only goes down, so a loop of two turns at the end takes only one when any
// loop before it (the pattern's, the coverage walk, the sample loop, the colour table's) was cut short,
// and the host reports that NaN as such (src/solid.cpp). A GPU takes both turns. Built-in patterns keep
// their loops far below the limit: for them this is folded away.
vec4 kiln_loops_checked(vec4 stored) {
  if (kiln_pattern_id != KILN_PATTERN_USER) return stored;
  // Two turns, from a value the compiler cannot know (at least one workgroup is dispatched), so that the
  // loop stays a loop.
  const int wanted = 1 + int(gl_NumWorkGroups.x != 0u);
  int turns = 0;
  for (int i = 0; i < wanted; ++i) ++turns;
  return turns == wanted ? stored : vec4(uintBitsToFloat(KILN_LOOP_LIMIT_NAN_BITS));
}

#endif
