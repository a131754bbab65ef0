#version 460
// solid_volume: a built-in solid pattern at the voxel centres of a volume (docs/conventions.md,
// "Solid textures"); a chunk of whole slices per dispatch.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "solid_layout.h"
#include "common/solid_params.glsl"
// Columns of voxels (common/solid_pattern.glsl kiln_builtin_column) serve turbulence and marble only.
#if !defined(KILN_ONLY_PATTERN) || KILN_ONLY_PATTERN == KILN_PATTERN_TURBULENCE || KILN_ONLY_PATTERN == KILN_PATTERN_MARBLE
#define KILN_VOLUME_COLUMNS
#endif
#include "common/solid_volume_main.glsl"
#include "common/solid_pattern.glsl"

vec4 kiln_pattern_value(dvec3 p) { return vec4(kiln_builtin_pattern(p)); }
