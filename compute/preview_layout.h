// Push constants of the raster preview (shaders/preview.vert, shaders/preview.frag; src/preview.cpp),
// shared by C++ and GLSL (STYLE.md 3).
#ifndef KILN_PREVIEW_LAYOUT_H
#define KILN_PREVIEW_LAYOUT_H

// flags.x: what the fragment shader shows.
#define KILN_PREVIEW_LIT 0        // Blinn-Phong with the decoded normal map
#define KILN_PREVIEW_NORMALS 1    // the decoded world-space normal n as 0.5 n + 0.5
#define KILN_PREVIEW_GEOMETRIC 2  // Blinn-Phong with the vertex normal as given (the displaced mesh)
#define KILN_PREVIEW_PARALLAX 3   // LIT at the point parallax occlusion mapping finds

// Vertex layout: position (3), normal (3), tangent with w (4), vertex bitangent w N x T (3), uv (2).
#define KILN_PREVIEW_VERTEX_FLOATS 15

#ifdef __cplusplus
#include <cstdint>
namespace kiln::gpu {
struct PreviewPush {
  float view_proj[16];  // column-major, world to Vulkan clip space (y down, depth 0..1)
  float camera[4];      // xyz: the eye in world space; w: the height scale (parallax)
  float light[4];       // xyz: unit direction towards the light; w: parallax steps head-on
  float material[4];    // albedo, ambient, specular, shininess
  std::int32_t flags[4];  // mode, encoding (0 unorm, 1 signed), y down (0/1), bitangent (0 vertex, 1 pixel)
};
static_assert(sizeof(PreviewPush) == 128, "push constants must stay within the guaranteed 128 bytes");
}  // namespace kiln::gpu
#else
layout(push_constant) uniform PreviewPush {
  mat4 view_proj;
  vec4 camera;
  vec4 light;
  vec4 material;
  ivec4 flags;
} pc;
#endif

#endif
