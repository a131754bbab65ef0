// Analytic test meshes as in-memory Scenes (src/gltf_scene.h): a UV sphere and a torus whose second
// half is a mirrored UV island, with exact normals; built in double.
#pragma once

#include <cmath>
#include <numbers>

#include "gltf_scene.h"

namespace kiln::test {

// Unit sphere: u = longitude / 2 pi, v = colatitude / pi (v = 0 at the north pole, +y). The seam
// column is duplicated (u = 0 and 1); each pole has one vertex per segment at its segment's middle u.
inline Scene uv_sphere(int segments, int rings, const glm::dmat4& world = glm::dmat4(1.0), double radius = 1.0) {
  Scene scene;
  scene.file = "uv sphere";
  ScenePrimitive p;
  p.world = world;
  auto vertex = [&](double u, double v) {
    const double phi = 2 * std::numbers::pi * u, theta = std::numbers::pi * v;
    const glm::dvec3 n(std::sin(theta) * std::cos(phi), std::cos(theta), -std::sin(theta) * std::sin(phi));
    p.positions.push_back(radius * n);
    p.normals.push_back(n);
    p.uvs.push_back({u, v});
    return std::uint32_t(p.positions.size() - 1);
  };
  std::vector<std::uint32_t> grid;
  for (int i = 1; i < rings; ++i)
    for (int j = 0; j <= segments; ++j) grid.push_back(vertex(double(j) / segments, double(i) / rings));
  auto at = [&](int i, int j) { return grid[std::size_t(i - 1) * (segments + 1) + std::size_t(j)]; };
  for (int j = 0; j < segments; ++j) {
    const std::uint32_t north = vertex((j + 0.5) / segments, 0.0), south = vertex((j + 0.5) / segments, 1.0);
    p.indices.insert(p.indices.end(), {north, at(1, j), at(1, j + 1)});
    p.indices.insert(p.indices.end(), {at(rings - 1, j), south, at(rings - 1, j + 1)});
  }
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      p.indices.insert(p.indices.end(), {at(i, j), at(i + 1, j), at(i, j + 1)});
      p.indices.insert(p.indices.end(), {at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)});
    }
  p.mode = "triangles";
  scene.triangles = p.indices.size() / 3;
  scene.primitives.push_back(std::move(p));
  return scene;
}

// Torus (major radius 1, minor 0.4, around +y): the half phi in [0, pi] maps to u in [0, 0.5] with u
// growing with phi; the half [pi, 2 pi] maps to u in [0.5, 1] mirrored (u falls as phi grows), so its
// MikkTSpace frames have w = -1. v = tube angle / 2 pi.
inline Scene mirrored_torus(int segments, int tube) {
  Scene scene;
  scene.file = "mirrored torus";
  ScenePrimitive p;
  auto vertex = [&](double phi, double theta, double u, double v) {
    const glm::dvec3 centre(std::cos(phi), 0.0, -std::sin(phi));
    const glm::dvec3 n = std::cos(theta) * centre + glm::dvec3(0, std::sin(theta), 0);
    p.positions.push_back(centre + 0.4 * n);
    p.normals.push_back(n);
    p.uvs.push_back({u, v});
    return std::uint32_t(p.positions.size() - 1);
  };
  const int half = segments / 2;
  for (int side = 0; side < 2; ++side) {
    std::vector<std::uint32_t> grid;
    for (int j = 0; j <= half; ++j)
      for (int k = 0; k <= tube; ++k) {
        const double s = double(j) / half;
        const double phi = std::numbers::pi * (side + s);
        const double u = side == 0 ? 0.5 * s : 1.0 - 0.5 * s;
        grid.push_back(vertex(phi, 2 * std::numbers::pi * k / tube, u, double(k) / tube));
      }
    auto at = [&](int j, int k) { return grid[std::size_t(j) * (tube + 1) + std::size_t(k)]; };
    for (int j = 0; j < half; ++j)
      for (int k = 0; k < tube; ++k) {
        p.indices.insert(p.indices.end(), {at(j, k), at(j, k + 1), at(j + 1, k)});
        p.indices.insert(p.indices.end(), {at(j + 1, k), at(j, k + 1), at(j + 1, k + 1)});
      }
  }
  p.mode = "triangles";
  scene.triangles = p.indices.size() / 3;
  scene.primitives.push_back(std::move(p));
  return scene;
}

}  // namespace kiln::test
