// solid_user_value: a user pattern's value as the bake's shaders take it (compute/solid_user_*_tail.glsl);
// whether its loops ran whole is checked at the end of main() (kiln_loops_checked, common/solid_color.glsl).
#ifndef KILN_SOLID_USER_VALUE_GLSL
#define KILN_SOLID_USER_VALUE_GLSL

vec4 kiln_user_value(float v) { return vec4(v); }
vec4 kiln_user_value(vec4 v) { return v; }
vec4 kiln_pattern_value(dvec3 p) { return kiln_user_value(pattern(vec3(p))); }

#endif
