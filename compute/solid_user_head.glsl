// solid_user_head: what precedes a user pattern (src/solid_user.cpp): the parameters and the prototypes
// of the user API, and no binding: the user's code can read nothing but its argument.
#include "solid_layout.h"
#include "common/solid_params.glsl"
#include "common/solid_user_api.glsl"
