#version 460
// preview.vert: the raster preview's vertex stage (src/preview.cpp): world-space attributes passed on.
#extension GL_GOOGLE_include_directive : require

#include "preview_layout.h"

layout(location = 0) in vec3 in_position;
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec4 in_tangent;
layout(location = 3) in vec3 in_bitangent;
layout(location = 4) in vec2 in_uv;

layout(location = 0) out vec3 v_position;
layout(location = 1) out vec3 v_normal;
layout(location = 2) out vec4 v_tangent;
layout(location = 3) out vec3 v_bitangent;
layout(location = 4) out vec2 v_uv;

void main() {
  v_position = in_position;
  v_normal = in_normal;
  v_tangent = in_tangent;
  v_bitangent = in_bitangent;
  v_uv = in_uv;
  gl_Position = pc.view_proj * vec4(in_position, 1.0);
}
