#version 460
// solid: the solid-texture shading pass of a mesh's atlas with a built-in pattern
// (common/solid_atlas_main.glsl; docs/conventions.md, "Solid textures").
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

#include "solid_layout.h"
#include "common/solid_params.glsl"
#include "common/solid_atlas_main.glsl"
#include "common/solid_pattern.glsl"

vec4 kiln_pattern_value(dvec3 p) { return vec4(kiln_builtin_pattern(p)); }
