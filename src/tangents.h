// tangents: per-corner tangent frames by MikkTSpace (Mikkelsen 2008, "Simulation of Wrinkled Surfaces
// Revisited"), kiln's own implementation of the algorithm, run on (u, 1 - v) as Blender and the glTF
// exporters do (docs/conventions.md, "Tangent frames").
#pragma once

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>
#include <span>
#include <vector>

namespace kiln {

struct TangentInput {
  std::span<const glm::vec3> positions;    // per vertex, object space
  std::span<const glm::vec3> normals;      // per vertex, unit length
  std::span<const glm::vec2> uvs;          // per vertex, glTF convention (v = 0 at the top)
  std::span<const std::uint32_t> indices;  // 3 per triangle, into the vertex arrays
};

// Per-corner tangents, 3 per triangle in triangle order: xyz of unit length, w = +1 or -1 so that the
// bitangent w * cross(N, T) points to image up (decreasing v). Corners MikkTSpace cannot give a
// tangent to get its fallback. Indices must be in range (the caller validates them).
std::vector<glm::vec4> mikktspace_tangents(const TangentInput& input);

}  // namespace kiln
