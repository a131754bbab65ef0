// mesh_frames: the object-space tangent frame of every corner of a scene's primitives: the file's own
// TANGENTs when they are valid (docs/conventions.md), else MikkTSpace; flat normals for primitives
// without NORMAL.
#pragma once

#include <vector>

#include "gltf_scene.h"
#include "gltf_writer.h"

namespace kiln {

// A TANGENT is valid when every one is finite, of unit length within 1e-3 and has |w| = 1.
bool tangents_valid(const ScenePrimitive& primitive);

// One PrimitiveFrames per scene primitive. `recompute`: ignore the file's TANGENTs.
std::vector<PrimitiveFrames> corner_frames(const Scene& scene, bool recompute);

}  // namespace kiln
