// solid_user_volume_tail: what follows a user pattern in the volume shader (src/solid_user.cpp).
#include "common/solid_user_value.glsl"
#include "common/solid_volume_main.glsl"
#include "common/solid_user_api_impl.glsl"
