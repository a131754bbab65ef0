// mesh_frames: per-corner object-space frames, from the file or from MikkTSpace.
#include "mesh_frames.h"

#include <glm/geometric.hpp>

#include <cmath>

#include "tangents.h"

namespace kiln {

bool tangents_valid(const ScenePrimitive& p) {
  if (p.tangents.empty() || p.tangents.size() != p.positions.size()) return false;
  for (const glm::dvec4& t : p.tangents) {
    if (!std::isfinite(t.x) || !std::isfinite(t.y) || !std::isfinite(t.z) || !std::isfinite(t.w)) return false;
    if (std::fabs(glm::length(glm::dvec3(t)) - 1.0) > 1e-3 || std::fabs(std::fabs(t.w) - 1.0) > 1e-6) return false;
  }
  return true;
}

std::vector<PrimitiveFrames> corner_frames(const Scene& scene, bool recompute) {
  std::vector<PrimitiveFrames> out;
  out.reserve(scene.primitives.size());
  for (const ScenePrimitive& p : scene.primitives) {
    PrimitiveFrames f;
    const std::size_t corners = p.indices.size();
    if (!recompute && tangents_valid(p)) {
      for (std::uint32_t v : p.indices) f.tangents.emplace_back(p.tangents[v]);
      out.push_back(std::move(f));
      continue;
    }
    // MikkTSpace on float data, as the reference implementation works. Without NORMAL every corner
    // gets its face's normal, so the corners are unwelded first.
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::vec2> uvs;
    std::vector<std::uint32_t> indices;
    if (p.normals.empty()) {
      for (std::size_t c = 0; c < corners; c += 3) {
        const glm::dvec3 a = p.positions[p.indices[c]], b = p.positions[p.indices[c + 1]],
                         d = p.positions[p.indices[c + 2]];
        glm::dvec3 n = glm::cross(b - a, d - a);
        const double length = glm::length(n);
        n = length > 0 ? n / length : glm::dvec3(0, 0, 1);
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t v = p.indices[c + k];
          positions.emplace_back(p.positions[v]);
          uvs.emplace_back(p.uvs[v]);
          normals.emplace_back(n);
          f.normals.emplace_back(n);
          indices.push_back(std::uint32_t(c + k));
        }
      }
    } else {
      for (std::size_t v = 0; v < p.positions.size(); ++v) {
        positions.emplace_back(p.positions[v]);
        normals.emplace_back(p.normals[v]);
        uvs.emplace_back(p.uvs[v]);
      }
      indices = p.indices;
    }
    f.tangents = mikktspace_tangents({positions, normals, uvs, indices});
    f.generated = true;
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace kiln
