// solid_user_volume_tail: what follows a user pattern in the volume shader (src/solid_user.cpp).
vec4 kiln_user_value(float v) { return vec4(v); }
vec4 kiln_user_value(vec4 v) { return v; }
vec4 kiln_pattern_value(dvec3 p) { return kiln_user_value(pattern(vec3(p))); }
#include "common/solid_volume_main.glsl"
#include "common/solid_user_api_impl.glsl"
