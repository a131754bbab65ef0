// gltf_scene: reads a glTF 2.0 asset (.gltf with external or data: buffers, or .glb) as untrusted
// input with tinygltf, and flattens its default scene into triangle lists: every accessor and buffer
// view bounds-checked against its buffer, counts capped, URIs confined to the asset's folder, node
// transforms composed in double precision. Every problem is a Failure(ErrorCode::input) naming the
// file, mesh, primitive and accessor.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace kiln {

struct SceneOptions {
  int uv_set = 0;                                   // TEXCOORD_n to use (--uv)
  std::string node;                                 // "": the whole default scene; else only this subtree
  std::uint64_t max_file_bytes = 2ull << 30;        // the .gltf/.glb and each external buffer
  std::uint64_t max_triangles = 50'000'000;         // over the whole scene
  std::uint64_t max_accessor_elements = 100'000'000;
  int max_node_depth = 256;
  // Also read and check every other attribute and morph target of the primitives loaded (--mesh-out
  // copies them into its output), each with POSITION's count.
  bool check_all_attributes = false;
};

// One glTF primitive as a triangle list, in its mesh's own (object) space.
struct ScenePrimitive {
  int mesh = 0;
  int primitive = 0;
  int node = 0;
  std::string node_name;
  glm::dmat4 world{1.0};               // the node's transform in the default scene
  std::vector<glm::dvec3> positions;   // object space
  std::vector<glm::dvec3> normals;     // object space; empty when the primitive has no NORMAL
  std::vector<glm::dvec2> uvs;         // TEXCOORD_uv_set, glTF convention (v = 0 at the top)
  std::vector<glm::dvec4> tangents;    // TANGENT; empty when absent (or ignored: no NORMAL)
  std::vector<std::uint32_t> indices;  // 3 per triangle (strips and fans expanded), all < positions.size()
  std::string mode;                    // "triangles", "triangle strip", "triangle fan"
};

struct GltfAsset;  // src/gltf_asset.h

// A perspective camera of the default scene (glTF 2.0 §3.10): placed by its node's world transform, it
// looks down its local -z with +y up.
struct SceneCamera {
  std::string name;          // the camera's name, else its node's
  int node = -1;
  glm::dvec3 eye{0.0}, forward{0.0, 0.0, -1.0}, up{0.0, 1.0, 0.0};  // world space; forward and up unit
  double yfov = 0.7;         // radians
  double znear = 0.01;
  double zfar = 0.0;         // 0: infinite (the preview then fits the far plane to the mesh)
};

struct Scene {
  std::string file;
  std::shared_ptr<const GltfAsset> asset;  // the parsed document, for writing it back
  std::vector<SceneCamera> cameras;        // perspective cameras on nodes of the default scene, in node order
  std::vector<ScenePrimitive> primitives;
  std::uint64_t triangles = 0;
  std::vector<std::string> notes;  // what was skipped and why (non-triangle primitives, meshless nodes)
};

// Throws Failure(ErrorCode::input).
Scene load_scene(const std::filesystem::path& file, const SceneOptions& options);

// Throws the input error of the scene's triangle `index`, the triangles counted primitive by primitive
// in order (as every stage lists them): "FILE: mesh M primitive P (node N) triangle T what".
[[noreturn]] void fail_on_triangle(const Scene& scene, std::size_t index, const std::string& what);

// Checks one URI of an asset in `folder` (buffers and images): data: URIs, and relative paths that stay
// inside the folder, are allowed. Returns an empty string, or what is wrong with it.
std::string check_uri(const std::string& uri);

// A URI with its %XX escapes decoded (RFC 3986 §2.1); a malformed escape is kept as it is.
std::string percent_decode(const std::string& s);

}  // namespace kiln
