// gltf_writer: writes a Scene's asset back with per-corner tangents (and flat normals) added.
#pragma once

#include <filesystem>
#include <vector>

#include "gltf_scene.h"

namespace kiln {

// Object-space frames of one primitive's corners (3 per triangle, in the primitive's triangle order).
struct PrimitiveFrames {
  std::vector<glm::vec4> tangents;  // xyz unit, w = +-1
  std::vector<glm::vec3> normals;   // flat face normals; only for primitives without NORMAL
  bool generated = false;           // MikkTSpace ran (false: the file's own TANGENTs were valid)
};

// `frames[i]` belongs to scene.primitives[i]. Writes .gltf (buffers embedded as data: URIs) or .glb,
// atomically. Throws Failure(ErrorCode::output).
void write_mesh_with_tangents(const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                              const std::filesystem::path& destination);

}  // namespace kiln
