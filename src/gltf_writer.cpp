// gltf_writer: --mesh-out. Writes the input asset back with TANGENT (and flat NORMAL where it had
// none) on every baked primitive: triangle order and the corner order inside each triangle kept,
// vertices split only where a vertex's corners need different tangents or normals, every other part
// of the document (materials, nodes, images, unknown extensions) passed through by tinygltf; and,
// when given, the baked normal map recorded as the baked primitives' normalTexture (glTF 2.0 §3.9.3).
#include "gltf_writer.h"
#include "bake_record.h"

#include <glm/geometric.hpp>

#include <cstring>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_map>

#include "failure.h"
#include "gltf_asset.h"
#include "kiln/kiln.h"
#include "output_file.h"
#include "file_names.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

int component_bytes(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    default: return 4;
  }
}

// Every element of an accessor as tightly packed bytes, stride removed and sparse values substituted.
// The loader has already checked this document's accessors (SceneOptions::check_all_attributes); the
// checks here only guard against misuse.
std::vector<unsigned char> packed_elements(const tinygltf::Model& m, const tinygltf::Accessor& a) {
  const int components = tinygltf::GetNumComponentsInType(std::uint32_t(a.type));
  if (components <= 0 || a.count == 0) fail(ErrorCode::internal, "", "an accessor of no elements while writing");
  const std::size_t element = std::size_t(components) * std::size_t(component_bytes(a.componentType));
  std::vector<unsigned char> out(a.count * element, 0);
  if (a.bufferView >= 0) {
    const tinygltf::BufferView& v = m.bufferViews.at(std::size_t(a.bufferView));
    const auto& data = m.buffers.at(std::size_t(v.buffer)).data;
    const std::size_t stride = v.byteStride ? v.byteStride : element;
    for (std::size_t k = 0; k < a.count; ++k) {
      const std::size_t at = v.byteOffset + a.byteOffset + k * stride;
      if (at + element > data.size()) fail(ErrorCode::internal, "", "accessor outside its buffer while writing");
      std::memcpy(out.data() + k * element, data.data() + at, element);
    }
  }
  if (a.sparse.isSparse) {
    const auto& si = m.bufferViews.at(std::size_t(a.sparse.indices.bufferView));
    const auto& sv = m.bufferViews.at(std::size_t(a.sparse.values.bufferView));
    const auto& idata = m.buffers.at(std::size_t(si.buffer)).data;
    const auto& vdata = m.buffers.at(std::size_t(sv.buffer)).data;
    const int isize = component_bytes(a.sparse.indices.componentType);
    for (int k = 0; k < a.sparse.count; ++k) {
      const std::size_t index_at = si.byteOffset + std::size_t(a.sparse.indices.byteOffset) + std::size_t(k) * isize;
      const std::size_t value_at = sv.byteOffset + std::size_t(a.sparse.values.byteOffset) + std::size_t(k) * element;
      if (isize <= 0 || index_at + std::size_t(isize) > idata.size() || value_at + element > vdata.size())
        fail(ErrorCode::internal, "", "sparse accessor outside its buffer while writing");
      std::uint32_t index = 0;
      std::memcpy(&index, idata.data() + index_at, std::size_t(isize));
      if (index >= a.count) fail(ErrorCode::internal, "", "sparse index outside its accessor while writing");
      std::memcpy(out.data() + std::size_t(index) * element, vdata.data() + value_at, element);
    }
  }
  return out;
}

// A new accessor holding, for each new vertex, the element of `source` at its original vertex.
int gather_accessor(tinygltf::Model& m, int source, const std::vector<std::uint32_t>& original, bool bounds) {
  const tinygltf::Accessor a = m.accessors.at(std::size_t(source));
  const std::vector<unsigned char> packed = packed_elements(m, a);
  const std::size_t element = packed.size() / a.count;
  std::vector<unsigned char> out(original.size() * element);
  for (std::size_t k = 0; k < original.size(); ++k) {
    if (original[k] >= a.count) fail(ErrorCode::internal, "", "a vertex outside an accessor while writing");
    std::memcpy(out.data() + k * element, packed.data() + std::size_t(original[k]) * element, element);
  }
  const int view = append_view(m, out.data(), out.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
  const int index = append_accessor(m, view, a.componentType, a.normalized, a.type, original.size());
  if (bounds || !a.minValues.empty() || !a.maxValues.empty()) {
    // POSITION requires min and max (glTF §5.1.1); recompute them for the gathered elements.
    const int n = tinygltf::GetNumComponentsInType(std::uint32_t(a.type));
    std::vector<double> lo(std::size_t(n), 1e300), hi(std::size_t(n), -1e300);
    for (std::size_t k = 0; k < original.size(); ++k)
      for (int c = 0; c < n; ++c) {
        double v = 0;
        const unsigned char* p = out.data() + k * element + std::size_t(c) * component_bytes(a.componentType);
        if (a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
          float f;
          std::memcpy(&f, p, 4);
          v = f;
        } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_SHORT) {
          std::int16_t s;
          std::memcpy(&s, p, 2);
          v = s;
        } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
          std::uint16_t s;
          std::memcpy(&s, p, 2);
          v = s;
        } else if (a.componentType == TINYGLTF_COMPONENT_TYPE_BYTE) {
          v = static_cast<std::int8_t>(*p);
        } else {
          v = *p;
        }
        lo[std::size_t(c)] = std::min(lo[std::size_t(c)], v);
        hi[std::size_t(c)] = std::max(hi[std::size_t(c)], v);
      }
    m.accessors[std::size_t(index)].minValues = lo;
    m.accessors[std::size_t(index)].maxValues = hi;
  }
  return index;
}

// Images keep their URIs (never re-encoded); relative URIs are rewritten for the output's folder.
bool keep_image_uri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) {
  return false;  // tinygltf then writes the image's original uri
}

struct CornerKey {
  std::uint32_t vertex;
  float t[4];
  float n[3];
  bool operator==(const CornerKey& o) const {
    return vertex == o.vertex && std::memcmp(t, o.t, sizeof t) == 0 && std::memcmp(n, o.n, sizeof n) == 0;
  }
};
struct CornerHash {
  std::size_t operator()(const CornerKey& k) const {
    std::size_t h = k.vertex;
    std::uint32_t bits[7];
    std::memcpy(bits, k.t, 16);
    std::memcpy(bits + 4, k.n, 12);
    for (std::uint32_t b : bits) h = h * 1000003u ^ b;
    return h;
  }
};

// A file name as a relative URI reference (RFC 3986 §2): everything but the unreserved characters
// percent-encoded, so spaces and UTF-8 names survive every reader.
std::string uri_of_file_name(const std::string& name) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : name) {
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '.' ||
        c == '_' || c == '~') {
      out += char(c);
    } else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

// Adds the normal map's image and texture and points the baked primitives' materials at it.
void record_normal_texture(tinygltf::Model& m, const std::set<std::pair<int, int>>& baked,
                           const NormalTexture& normal, int image_view, const std::string& image_uri) {
  tinygltf::Image image;
  image.name = "kiln normal map";
  if (image_view >= 0) {
    image.bufferView = image_view;
    image.mimeType = "image/png";
  } else {
    image.uri = image_uri;
  }
  m.images.push_back(image);
  tinygltf::Texture texture;
  texture.name = "kiln normal map";
  texture.source = int(m.images.size()) - 1;  // no sampler: glTF's default, repeat and linear filtering
  m.textures.push_back(texture);
  tinygltf::NormalTextureInfo info;
  info.index = int(m.textures.size()) - 1;
  info.texCoord = normal.tex_coord;
  info.scale = 1.0;

  // A material that a primitive kiln did not bake also uses (a line, a node outside --node) keeps its
  // look there: the baked primitives get a copy.
  std::set<int> used_elsewhere;
  for (std::size_t i = 0; i < m.meshes.size(); ++i)
    for (std::size_t j = 0; j < m.meshes[i].primitives.size(); ++j)
      if (!baked.contains({int(i), int(j)}) && m.meshes[i].primitives[j].material >= 0)
        used_elsewhere.insert(m.meshes[i].primitives[j].material);
  std::map<int, int> material_for;  // original material -> the one carrying the normal map
  int default_material = -1;
  for (const auto& [mesh, primitive] : baked) {
    tinygltf::Primitive& p = m.meshes.at(std::size_t(mesh)).primitives.at(std::size_t(primitive));
    if (p.material < 0) {
      if (default_material < 0) {
        tinygltf::Material d;  // tinygltf's defaults are glTF's default material (§3.9.6)
        d.name = "kiln default material";
        d.normalTexture = info;
        m.materials.push_back(d);
        default_material = int(m.materials.size()) - 1;
      }
      p.material = default_material;
      continue;
    }
    auto [it, added] = material_for.emplace(p.material, p.material);
    if (added) {
      if (used_elsewhere.contains(p.material)) {
        tinygltf::Material copy = m.materials.at(std::size_t(p.material));
        m.materials.push_back(std::move(copy));
        it->second = int(m.materials.size()) - 1;
      }
      m.materials[std::size_t(it->second)].normalTexture = info;
    }
    p.material = it->second;
  }
}

// Extensions known to refer to no accessor or buffer view by index (others may: EXT_mesh_gpu_instancing's
// attributes are accessors), so that dropping and renumbering those is safe beside them.
bool refers_to_no_data(const std::string& extension) {
  static const std::set<std::string> known = {"KHR_texture_transform", "KHR_lights_punctual", "KHR_mesh_quantization",
                                              "KHR_texture_basisu",    "EXT_texture_webp",    "KHR_materials_variants",
                                              "KHR_xmp_json_ld"};
  return extension.rfind("KHR_materials_", 0) == 0 || known.contains(extension);
}

// Drops the accessors and buffer views that nothing refers to any more (the rewritten primitives' old
// vertex and index data) and packs the views kept, in their order, into one buffer: without it every
// --mesh-out carried its input's geometry twice. Left as it is beside an extension that might refer to
// data by index.
void drop_unreferenced_data(tinygltf::Model& m) {
  for (const std::string& e : m.extensionsUsed)
    if (!refers_to_no_data(e)) return;
  for (const tinygltf::Node& n : m.nodes)
    if (!n.extensions.empty()) return;  // (EXT_mesh_gpu_instancing's accessors), declared or not
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives)
      for (const auto& [name, value] : p.extensions)
        if (!refers_to_no_data(name)) return;
  // Every index the renumbering follows in range first (kiln's reader checks only what it reads: a
  // skin's or an animation's accessor, a sparse accessor's views, an unread primitive's attributes may
  // point anywhere); otherwise the document is left as it is.
  const auto accessor_ok = [&](int a) { return a >= -1 && a < int(m.accessors.size()); };
  const auto view_ok = [&](int v) { return v >= -1 && v < int(m.bufferViews.size()); };
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives) {
      for (const auto& [semantic, a] : p.attributes)
        if (!accessor_ok(a)) return;
      for (const auto& target : p.targets)
        for (const auto& [semantic, a] : target)
          if (!accessor_ok(a)) return;
      if (!accessor_ok(p.indices)) return;
    }
  for (const tinygltf::Skin& skin : m.skins)
    if (!accessor_ok(skin.inverseBindMatrices)) return;
  for (const tinygltf::Animation& animation : m.animations)
    for (const tinygltf::AnimationSampler& sampler : animation.samplers)
      if (!accessor_ok(sampler.input) || !accessor_ok(sampler.output)) return;
  for (const tinygltf::Accessor& a : m.accessors)
    if (!view_ok(a.bufferView) ||
        (a.sparse.isSparse && (a.sparse.indices.bufferView < 0 || a.sparse.values.bufferView < 0 ||
                               !view_ok(a.sparse.indices.bufferView) || !view_ok(a.sparse.values.bufferView))))
      return;
  for (const tinygltf::Image& image : m.images)
    if (!view_ok(image.bufferView)) return;
  for (const tinygltf::BufferView& v : m.bufferViews)
    if (v.buffer < 0 || std::size_t(v.buffer) >= m.buffers.size() ||
        v.byteOffset + v.byteLength > m.buffers[std::size_t(v.buffer)].data.size())
      return;

  std::vector<bool> accessor_used(m.accessors.size(), false), view_used(m.bufferViews.size(), false);
  auto use_accessor = [&](int a) {
    if (a >= 0 && std::size_t(a) < accessor_used.size()) accessor_used[std::size_t(a)] = true;
  };
  for (const tinygltf::Mesh& mesh : m.meshes)
    for (const tinygltf::Primitive& p : mesh.primitives) {
      for (const auto& [semantic, a] : p.attributes) use_accessor(a);
      for (const auto& target : p.targets)
        for (const auto& [semantic, a] : target) use_accessor(a);
      use_accessor(p.indices);
    }
  for (const tinygltf::Skin& skin : m.skins) use_accessor(skin.inverseBindMatrices);
  for (const tinygltf::Animation& animation : m.animations)
    for (const tinygltf::AnimationSampler& sampler : animation.samplers) use_accessor(sampler.input), use_accessor(sampler.output);
  auto use_view = [&](int v) {
    if (v >= 0 && std::size_t(v) < view_used.size()) view_used[std::size_t(v)] = true;
  };
  for (std::size_t a = 0; a < m.accessors.size(); ++a) {
    if (!accessor_used[a]) continue;
    use_view(m.accessors[a].bufferView);
    if (m.accessors[a].sparse.isSparse)
      use_view(m.accessors[a].sparse.indices.bufferView), use_view(m.accessors[a].sparse.values.bufferView);
  }
  for (const tinygltf::Image& image : m.images) use_view(image.bufferView);

  // The kept views' bytes, 4-byte aligned (no component is larger), in one buffer.
  tinygltf::Buffer packed;
  std::vector<int> new_view(m.bufferViews.size(), -1);
  std::vector<tinygltf::BufferView> views;
  for (std::size_t v = 0; v < m.bufferViews.size(); ++v) {
    if (!view_used[v]) continue;
    tinygltf::BufferView view = m.bufferViews[v];
    const std::vector<unsigned char>& from = m.buffers[std::size_t(view.buffer)].data;  // checked above
    while (packed.data.size() % 4) packed.data.push_back(0);
    const std::size_t offset = packed.data.size();
    packed.data.insert(packed.data.end(), from.begin() + std::ptrdiff_t(view.byteOffset),
                       from.begin() + std::ptrdiff_t(view.byteOffset + view.byteLength));
    view.buffer = 0;
    view.byteOffset = offset;
    new_view[v] = int(views.size());
    views.push_back(view);
  }
  std::vector<int> new_accessor(m.accessors.size(), -1);
  std::vector<tinygltf::Accessor> accessors;
  for (std::size_t a = 0; a < m.accessors.size(); ++a) {
    if (!accessor_used[a]) continue;
    tinygltf::Accessor accessor = m.accessors[a];
    if (accessor.bufferView >= 0) accessor.bufferView = new_view[std::size_t(accessor.bufferView)];
    if (accessor.sparse.isSparse) {
      accessor.sparse.indices.bufferView = new_view[std::size_t(accessor.sparse.indices.bufferView)];
      accessor.sparse.values.bufferView = new_view[std::size_t(accessor.sparse.values.bufferView)];
    }
    new_accessor[a] = int(accessors.size());
    accessors.push_back(std::move(accessor));
  }
  auto renumber = [&](int& a) {
    if (a >= 0) a = new_accessor[std::size_t(a)];
  };
  for (tinygltf::Mesh& mesh : m.meshes)
    for (tinygltf::Primitive& p : mesh.primitives) {
      for (auto& [semantic, a] : p.attributes) renumber(a);
      for (auto& target : p.targets)
        for (auto& [semantic, a] : target) renumber(a);
      renumber(p.indices);
    }
  for (tinygltf::Skin& skin : m.skins) renumber(skin.inverseBindMatrices);
  for (tinygltf::Animation& animation : m.animations)
    for (tinygltf::AnimationSampler& sampler : animation.samplers) renumber(sampler.input), renumber(sampler.output);
  for (tinygltf::Image& image : m.images)
    if (image.bufferView >= 0) image.bufferView = new_view[std::size_t(image.bufferView)];
  m.accessors = std::move(accessors);
  m.bufferViews = std::move(views);
  if (packed.data.empty()) {
    m.buffers.clear();  // a buffer must hold at least one byte (glTF 2.0, buffer.byteLength)
  } else {
    m.buffers.assign(1, std::move(packed));
  }
}

}  // namespace

fs::path normal_texture_path(const fs::path& destination, const NormalTexture& texture) {
  const std::string name =
      texture.file_name.empty() ? destination.stem().string() + "_normal.png" : texture.file_name;
  return destination.parent_path() / name;
}

std::uint64_t write_mesh_with_tangents(const Scene& scene, const std::vector<PrimitiveFrames>& frames,
                                       const fs::path& destination, const NormalTexture* normal_texture) {
  if (!scene.asset) fail(ErrorCode::internal, "", "the scene has no document to write");
  tinygltf::Model model = scene.asset->model;  // a copy: the scene stays as read
  if (model.buffers.empty()) model.buffers.emplace_back();
  for (tinygltf::Buffer& b : model.buffers) b.uri.clear();  // all data is written inside the output

  // Relative image URIs must still point at the same files from the output's folder.
  std::error_code ec;
  const fs::path out_folder = fs::weakly_canonical(fs::absolute(destination).parent_path(), ec);
  for (tinygltf::Image& image : model.images)
    if (!image.uri.empty() && image.uri.rfind("data:", 0) != 0)
      image.uri = fs::relative(scene.asset->folder / image.uri, out_folder, ec).generic_string();

  std::map<std::pair<int, int>, bool> written;
  for (std::size_t i = 0; i < scene.primitives.size(); ++i) {
    const ScenePrimitive& sp = scene.primitives[i];
    if (written[{sp.mesh, sp.primitive}]) continue;  // an instanced mesh is written once
    written[{sp.mesh, sp.primitive}] = true;
    const PrimitiveFrames& f = frames.at(i);
    tinygltf::Primitive& prim = model.meshes.at(std::size_t(sp.mesh)).primitives.at(std::size_t(sp.primitive));
    const bool flat = sp.normals.empty();

    // New vertices: one per distinct (original vertex, tangent, normal) among the corners.
    std::unordered_map<CornerKey, std::uint32_t, CornerHash> vertex_of;
    std::vector<std::uint32_t> original, corner_vertex(sp.indices.size());
    std::vector<float> tangents, normals;
    for (std::size_t c = 0; c < sp.indices.size(); ++c) {
      // + 0.0f turns -0 into +0, so equal values weld whatever the sign of their zeros.
      CornerKey key{sp.indices[c],
                    {f.tangents[c].x + 0.0f, f.tangents[c].y + 0.0f, f.tangents[c].z + 0.0f, f.tangents[c].w},
                    {0, 0, 0}};
      if (flat) {
        key.n[0] = f.normals[c].x + 0.0f;
        key.n[1] = f.normals[c].y + 0.0f;
        key.n[2] = f.normals[c].z + 0.0f;
      }
      auto [it, added] = vertex_of.emplace(key, std::uint32_t(original.size()));
      if (added) {
        original.push_back(key.vertex);
        tangents.insert(tangents.end(), key.t, key.t + 4);
        normals.insert(normals.end(), key.n, key.n + 3);
      }
      corner_vertex[c] = it->second;
    }
    std::map<std::string, int> attributes;
    for (const auto& [semantic, accessor] : prim.attributes)
      if (semantic != "TANGENT") attributes[semantic] = gather_accessor(model, accessor, original, semantic == "POSITION");
    for (auto& target : prim.targets)
      for (auto& [semantic, accessor] : target) accessor = gather_accessor(model, accessor, original, semantic == "POSITION");
    const int tangent_view = append_view(model, tangents.data(), tangents.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
    attributes["TANGENT"] =
        append_accessor(model, tangent_view, TINYGLTF_COMPONENT_TYPE_FLOAT, false, TINYGLTF_TYPE_VEC4, original.size());
    if (flat) {
      const int normal_view = append_view(model, normals.data(), normals.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
      attributes["NORMAL"] =
          append_accessor(model, normal_view, TINYGLTF_COMPONENT_TYPE_FLOAT, false, TINYGLTF_TYPE_VEC3, original.size());
    }
    prim.attributes = attributes;
    const int index_view =
        append_view(model, corner_vertex.data(), corner_vertex.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    prim.indices = append_accessor(model, index_view, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, false, TINYGLTF_TYPE_SCALAR,
                                   corner_vertex.size());
    prim.mode = TINYGLTF_MODE_TRIANGLES;  // strips and fans were expanded, corner order kept
  }

  const bool binary = lower_extension(destination) == ".glb";

  // The sibling PNG of a .gltf is written in full (unnamed) before anything is renamed into place.
  std::optional<OutputFile> sibling;
  fs::path sibling_path;
  if (normal_texture) {
    std::set<std::pair<int, int>> baked;
    for (const auto& [key, done] : written) baked.insert(key);
    if (binary) {
      const int view = append_view(model, normal_texture->png.data(), normal_texture->png.size(), 0);
      record_normal_texture(model, baked, *normal_texture, view, "");
    } else {
      const std::string& name = normal_texture->file_name;
      if (!name.empty() && (name == "." || name == ".." || name.find('/') != std::string::npos))
        fail(ErrorCode::usage, name, "the normal map beside a .gltf needs a plain file name, without folders");
      sibling_path = normal_texture_path(destination, *normal_texture);
      const fs::path target = fs::weakly_canonical(fs::absolute(sibling_path), ec);
      for (std::size_t i = 0; i < model.images.size(); ++i) {
        const std::string& uri = model.images[i].uri;
        if (!uri.empty() && uri.rfind("data:", 0) != 0 && fs::weakly_canonical(out_folder / percent_decode(uri), ec) == target)
          fail(ErrorCode::usage, sibling_path.string(),
               "is image " + std::to_string(i) + " of the asset; choose another name for the normal map");
      }
      bool taken = target == fs::weakly_canonical(fs::absolute(destination), ec) ||
                   target == fs::weakly_canonical(fs::absolute(scene.file), ec);
      for (const tinygltf::Buffer& b : scene.asset->model.buffers)
        if (!b.uri.empty() && b.uri.rfind("data:", 0) != 0)
          taken = taken || target == fs::weakly_canonical(scene.asset->folder / percent_decode(b.uri), ec);
      if (taken)
        fail(ErrorCode::usage, sibling_path.string(),
             "is the mesh output or one of its inputs; choose another name for the normal map");
      record_normal_texture(model, baked, *normal_texture, -1, uri_of_file_name(sibling_path.filename().string()));
      sibling.emplace(sibling_path);
      sibling->write_at(0, normal_texture->png.data(), normal_texture->png.size());
    }
  }

  if (std::string record = bake_record_for(destination); !record.empty()) {
    tinygltf::Value::Object extras;
    if (model.asset.extras.IsObject())
      for (const std::string& k : model.asset.extras.Keys()) extras[k] = model.asset.extras.Get(k);
    extras[kRecordAttribute] = tinygltf::Value(std::move(record));
    model.asset.extras = tinygltf::Value(std::move(extras));
  }

  drop_unreferenced_data(model);
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter(keep_image_uri, nullptr);
  std::ostringstream stream;
  if (!writer.WriteGltfSceneToStream(&model, stream, !binary, binary))
    fail(ErrorCode::output, destination.string(), "tinygltf could not serialize the asset");
  const std::string text = stream.str();
  OutputFile file(destination);
  file.write_at(0, text.data(), text.size());
  // PNG first: a reader that sees the new .gltf finds its image. Only a failure between the two renames
  // (or a kill there) leaves the new PNG beside the old .gltf; a failure of the second removes it. In a
  // ScopedCommit both renames wait for the scope, in this order, and a failure leaves the old files.
  if (sibling) sibling->commit();
  try {
    file.commit();
  } catch (const Failure&) {
    if (sibling && !ScopedCommit::active()) fs::remove(sibling_path, ec);
    throw;
  }
  return file.size();
}

}  // namespace kiln
