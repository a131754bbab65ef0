#version 460
// solid_volume: a built-in solid pattern at the voxel centres of a volume (docs/conventions.md,
// "Solid textures"); a chunk of whole slices per dispatch.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "solid_layout.h"
#include "common/solid_params.glsl"
#define KILN_VOLUME_COLUMNS
#include "common/solid_volume_main.glsl"
#include "common/solid_pattern.glsl"

vec4 kiln_pattern_value(dvec3 p) { return vec4(kiln_builtin_pattern(p)); }
