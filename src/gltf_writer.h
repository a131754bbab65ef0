// gltf_writer: writes a Scene's asset back with per-corner tangents (and flat normals) added.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "gltf_scene.h"

namespace kiln {

// Object-space frames of one primitive's corners (3 per triangle, in the primitive's triangle order).
struct PrimitiveFrames {
  std::vector<glm::vec4> tangents;  // xyz unit, w = +-1
  std::vector<glm::vec3> normals;   // flat face normals; only for primitives without NORMAL
  bool generated = false;           // MikkTSpace ran (false: the file's own TANGENTs were valid)
};

// A baked tangent-space normal map to record as the baked primitives' material normalTexture. glTF's
// normalTexture is tangent space, +Y up (OpenGL), unorm-encoded, decoded with the vertex bitangent
// w · cross(N, T) of the MikkTSpace TANGENTs written beside it (glTF 2.0 §3.9.3; docs/conventions.md):
// only a bake with exactly those options may be recorded (the caller checks).
struct NormalTexture {
  std::vector<std::uint8_t> png;  // the PNG file's bytes (encode_png16)
  int tex_coord = 0;              // TEXCOORD_n the bake used (--uv)
  // .gltf only: the sibling file's name in the output's folder; "" gives "<stem>_normal.png".
  std::string file_name;
};

// `frames[i]` belongs to scene.primitives[i]. Writes .gltf (buffers embedded as data: URIs) or .glb,
// atomically. With `normal_texture`, every material of a baked primitive gets it as normalTexture
// {index, texCoord} (scale 1); a material also used by a primitive that was not baked is copied first,
// so that primitive keeps its look; baked primitives without a material share one new default
// material. A .glb embeds the PNG (a buffer view, mimeType image/png); a .gltf references a sibling
// file, written completely before either file is renamed into place, the PNG first. Throws
// Failure(ErrorCode::output), or ErrorCode::usage when the sibling's name is taken by an image of the
// asset or is not a plain file name. Returns the size of the .gltf or .glb in bytes.
std::uint64_t write_mesh_with_tangents(const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                                       const std::filesystem::path& destination,
                                       const NormalTexture* normal_texture = nullptr);

// The sibling PNG a .gltf `destination` would reference: `texture.file_name` in its folder, or
// "<stem>_normal.png" there.
std::filesystem::path normal_texture_path(const std::filesystem::path& destination, const NormalTexture& texture);

}  // namespace kiln
