// gltf_asset: the parsed glTF document behind a Scene, kept so that --mesh-out can write the asset
// back with only what kiln adds changed. Internal: the only header that exposes tinygltf.
#pragma once

#include <tiny_gltf.h>

#include <filesystem>

namespace kiln {

struct GltfAsset {
  tinygltf::Model model;
  std::filesystem::path folder;  // canonical folder of the asset (relative URIs resolve here)
  bool binary = false;           // read from a .glb
};

}  // namespace kiln
