// solid_user_atlas_tail: what follows a user pattern in the atlas shading pass (src/solid_user.cpp).
#include "common/solid_user_value.glsl"
#include "common/solid_atlas_main.glsl"
#include "common/solid_user_api_impl.glsl"
