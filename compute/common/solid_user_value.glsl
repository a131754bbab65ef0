// solid_user_value: a user pattern's value as the bake's shaders take it (compute/solid_user_*_tail.glsl).
//
// lavapipe (gallivm) ends every loop of an invocation once its loops have taken 65,535 turns in all,
// whatever their conditions (docs/conventions.md, "User patterns"): a pattern whose loops ran into that
// limit ran them short, and its value is not the pattern's. A loop of two turns after the pattern takes
// only one then; the value becomes the NaN of KILN_LOOP_LIMIT_NAN_BITS, which the host reports as that
// (a pattern within the limit is unchanged; on a GPU the loop takes its two turns).
#ifndef KILN_SOLID_USER_VALUE_GLSL
#define KILN_SOLID_USER_VALUE_GLSL

vec4 kiln_user_value(float v) { return vec4(v); }
vec4 kiln_user_value(vec4 v) { return v; }
vec4 kiln_pattern_value(dvec3 p) {
  vec4 value = kiln_user_value(pattern(vec3(p)));
  // Two turns, from a value the compiler cannot know (at least one workgroup is dispatched), so that the
  // loop stays a loop.
  const int wanted = 1 + int(gl_NumWorkGroups.x != 0u);
  int turns = 0;
  for (int i = 0; i < wanted; ++i) ++turns;
  return turns == wanted ? value : vec4(uintBitsToFloat(KILN_LOOP_LIMIT_NAN_BITS));
}

#endif
