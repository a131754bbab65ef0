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

// Appends bytes to buffer 0 (which must exist) as a new buffer view, 4-byte aligned; returns its index.
inline int append_view(tinygltf::Model& m, const void* bytes, std::size_t size, int target) {
  auto& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = data.size();
  v.byteLength = size;
  v.target = target;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + size);
  m.bufferViews.push_back(v);
  return int(m.bufferViews.size()) - 1;
}

inline int append_accessor(tinygltf::Model& m, int view, int component_type, bool normalized, int type,
                           std::size_t count) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component_type;
  a.normalized = normalized;
  a.type = type;
  a.count = count;
  m.accessors.push_back(a);
  return int(m.accessors.size()) - 1;
}

}  // namespace kiln
