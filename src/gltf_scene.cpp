// gltf_scene: glTF 2.0 in (tinygltf), validated as untrusted input, flattened into triangle lists.
// Spec references: glTF 2.0 §3.6 (buffers, buffer views, accessors, sparse accessors), §3.7.2.1
// (primitive topologies), §3.5.3 (node transforms), §3.11 (normalized integers), KHR_mesh_quantization.
#include "gltf_scene.h"
#include "bake_record.h"

#include <strings.h>
#include <tiny_gltf.h>

#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "failure.h"
#include "gltf_asset.h"

namespace kiln {
namespace {

constexpr std::size_t kMaxJsonDepth = 256;

// What tinygltf would pass over silently (it keeps a default where a value is malformed): glTF 1.0, a
// required extension that stores the geometry in another form, a negative offset or count, a node
// transform of the wrong length. Throws naming the asset and the object.
void check_document(const nlohmann::json& j, const std::string& name) {
  if (!j.is_object()) fail(ErrorCode::input, name, "is not a glTF asset (its JSON is not an object)");
  if (j.contains("asset") && j["asset"].is_object() && j["asset"].contains("version") &&
      j["asset"]["version"].is_string()) {
    const std::string version = j["asset"]["version"];
    if (version.rfind("2.", 0) != 0)
      fail(ErrorCode::input, name, "is glTF " + version.substr(0, 16) + "; kiln reads glTF 2.0");
  }
  if (j.contains("extensionsRequired") && j["extensionsRequired"].is_array())
    for (const auto& e : j["extensionsRequired"])
      if (e == "KHR_draco_mesh_compression" || e == "EXT_meshopt_compression" || e == "KHR_meshopt_compression")
        fail(ErrorCode::input, name,
             "requires " + e.get<std::string>() + ", which kiln does not decode; export it without mesh compression");
  auto non_negative = [&](const char* list, std::initializer_list<const char*> keys) {
    if (!j.contains(list) || !j[list].is_array()) return;
    for (std::size_t i = 0; i < j[list].size(); ++i)
      for (const char* key : keys) {
        const auto& item = j[list][i];
        if (item.is_object() && item.contains(key) && item[key].is_number() && item[key].get<double>() < 0)
          fail(ErrorCode::input, name,
               std::string(list).substr(0, std::strlen(list) - 1) + " " + std::to_string(i) + ": " + key + " " +
                   item[key].dump() + " is negative");
      }
  };
  non_negative("accessors", {"byteOffset", "count", "bufferView"});
  non_negative("bufferViews", {"byteOffset", "byteLength", "byteStride", "buffer"});
  non_negative("buffers", {"byteLength"});
  if (j.contains("nodes") && j["nodes"].is_array())
    for (std::size_t i = 0; i < j["nodes"].size(); ++i) {
      const auto& node = j["nodes"][i];
      if (!node.is_object()) continue;
      for (const auto& [key, length] : {std::pair{"matrix", 16}, std::pair{"rotation", 4}, std::pair{"scale", 3},
                                        std::pair{"translation", 3}})
        if (node.contains(key) && (!node[key].is_array() || node[key].size() != std::size_t(length)))
          fail(ErrorCode::input, name,
               "node " + std::to_string(i) + ": " + key + " has " +
                   (node[key].is_array() ? std::to_string(node[key].size()) + " numbers" : std::string("no array")) +
                   ", not " + std::to_string(length));
    }
}

// The deepest nesting of arrays and objects in a JSON text (brackets inside strings not counted).
std::size_t json_nesting_depth(std::string_view text) {
  std::size_t depth = 0, deepest = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

namespace fs = std::filesystem;

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}


// Reads performed by tinygltf go through these callbacks: confined to the asset's folder, capped.
struct Confinement {
  fs::path folder;  // canonical
  std::uint64_t max_bytes = 0;
  std::string refused;  // the first refusal, for the error message
};

bool inside(const Confinement& c, const std::string& path, fs::path& resolved) {
  std::error_code ec;
  resolved = fs::weakly_canonical(fs::path(path), ec);
  if (ec) return false;
  auto [end, _] = std::mismatch(c.folder.begin(), c.folder.end(), resolved.begin(), resolved.end());
  return end == c.folder.end();
}

bool confined_exists(const std::string& path, void* user) {
  auto& c = *static_cast<Confinement*>(user);
  fs::path resolved;
  std::error_code ec;
  if (inside(c, path, resolved)) return fs::is_regular_file(resolved, ec);
  if (fs::exists(path, ec) && c.refused.empty())
    c.refused = fs::path(path).filename().string() + " lies outside the asset's folder (through a link)";
  return false;
}

std::string no_expansion(const std::string& path, void*) { return path; }  // never expand ~ or $VARS

bool confined_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  auto& c = *static_cast<Confinement*>(user);
  fs::path resolved;
  if (!inside(c, path, resolved)) {
    if (c.refused.empty()) c.refused = fs::path(path).filename().string() + " lies outside the asset's folder";
    if (err) *err = "refused";
    return false;
  }
  std::error_code ec;
  const std::uint64_t size = fs::file_size(resolved, ec);
  if (ec) {
    if (err) *err = "file not found: " + fs::path(path).filename().string();
    return false;
  }
  if (size > c.max_bytes) {
    if (c.refused.empty()) c.refused = resolved.filename().string() + " is larger than the cap";
    if (err) *err = "too large";
    return false;
  }
  note_input_file(resolved);
  std::ifstream in(resolved, std::ios::binary);
  out->resize(size);
  if (size && !in.read(reinterpret_cast<char*>(out->data()), std::streamsize(size))) {
    if (err) *err = "cannot read " + resolved.filename().string();
    return false;
  }
  return true;
}

bool refuse_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err = "writing is not allowed while loading";
  return false;
}

// Images are not needed to bake and are untrusted: kept as they are, never decoded.
bool keep_image_undecoded(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*,
                          int, void*) {
  return true;
}

int component_size(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0;
  }
}

// One component as double: §3.11 normalized integers, or the integer value itself.
double read_component(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const auto v = static_cast<std::int8_t>(p[0]);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

class Reader {
 public:
  Reader(const tinygltf::Model& model, std::string file, const SceneOptions& options)
      : model_(model), file_(std::move(file)), options_(options) {}

  [[noreturn]] void fail_at(const std::string& where, const std::string& what) const {
    fail(ErrorCode::input, file_, where + ": " + what);
  }

  // The bytes [offset, offset + size) of buffer view `view`, checked against the view and its buffer.
  const unsigned char* view_bytes(const std::string& where, int view, std::uint64_t offset, std::uint64_t size,
                                  const std::string& who) const {
    if (view < 0 || view >= int(model_.bufferViews.size()))
      fail_at(where, who + " names buffer view " + std::to_string(view) + ", which does not exist");
    const tinygltf::BufferView& v = model_.bufferViews[view];
    if (v.buffer < 0 || v.buffer >= int(model_.buffers.size()))
      fail_at(where, "buffer view " + std::to_string(view) + " names buffer " + std::to_string(v.buffer) +
                         ", which does not exist");
    const std::uint64_t buffer_size = model_.buffers[v.buffer].data.size();
    if (v.byteOffset > buffer_size || v.byteLength > buffer_size - v.byteOffset)
      fail_at(where, "buffer view " + std::to_string(view) + " reads past the end of buffer " +
                         std::to_string(v.buffer));
    if (offset > v.byteLength || size > v.byteLength - offset)
      fail_at(where, who + " reads past the end of buffer view " + std::to_string(view) + " (buffer " +
                         std::to_string(v.buffer) + ")");
    return model_.buffers[v.buffer].data.data() + v.byteOffset + offset;
  }

  // Every element of accessor `index` as up to 4 doubles, sparse substitution applied, values finite.
  std::vector<glm::dvec4> read(const std::string& where, int index, const char* semantic,
                               std::initializer_list<int> types, bool allow_integers) const {
    const std::string who = "accessor " + std::to_string(index) + " (" + semantic + ")";
    if (index < 0 || index >= int(model_.accessors.size()))
      fail_at(where, std::string(semantic) + " names accessor " + std::to_string(index) + ", which does not exist");
    const tinygltf::Accessor& a = model_.accessors[index];
    const int components = component_count(a.type);
    const int csize = component_size(a.componentType);
    if (std::find(types.begin(), types.end(), a.type) == types.end() || components == 0)
      fail_at(where, who + " has the wrong type for " + semantic);
    if (csize == 0) fail_at(where, who + " has an unknown component type " + std::to_string(a.componentType));
    if (!allow_integers && a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !a.normalized &&
        !quantized_)
      fail_at(where, who + " must be float or normalized integers (or the file must use KHR_mesh_quantization)");
    if (a.count == 0) fail_at(where, who + " is empty");
    if (a.count > options_.max_accessor_elements)
      fail_at(where, who + " has " + std::to_string(a.count) + " elements, more than kiln accepts (" +
                         std::to_string(options_.max_accessor_elements) + ")");
    const std::uint64_t element = std::uint64_t(components) * csize;
    std::vector<glm::dvec4> values(a.count, glm::dvec4(0.0));
    if (a.bufferView >= 0) {
      const tinygltf::BufferView& v = view_checked(where, a.bufferView, who);
      const std::uint64_t stride = v.byteStride ? v.byteStride : element;
      if (v.byteStride && (v.byteStride < element || v.byteStride > 252 || v.byteStride % 4 != 0))
        fail_at(where, "buffer view " + std::to_string(a.bufferView) + " has byteStride " +
                           std::to_string(v.byteStride) + ", invalid for " + who);
      const std::uint64_t span = stride * (a.count - 1) + element;
      const unsigned char* base = view_bytes(where, a.bufferView, a.byteOffset, span, who);
      for (std::size_t k = 0; k < a.count; ++k)
        for (int c = 0; c < components; ++c)
          values[k][c] = read_component(base + k * stride + std::size_t(c) * csize, a.componentType, a.normalized);
    }
    if (a.sparse.isSparse) apply_sparse(where, index, a, components, csize, values);
    for (std::size_t k = 0; k < values.size(); ++k)
      for (int c = 0; c < components; ++c)
        if (!std::isfinite(values[k][c]))
          fail_at(where, who + " holds " + (std::isnan(values[k][c]) ? "NaN" : "an infinite value") +
                             " at element " + std::to_string(k));
    return values;
  }

  std::vector<std::uint32_t> read_indices(const std::string& where, int index) const {
    if (index < 0 || index >= int(model_.accessors.size()))
      fail_at(where, "indices name accessor " + std::to_string(index) + ", which does not exist");
    const tinygltf::Accessor& a = model_.accessors[index];
    if (a.type != TINYGLTF_TYPE_SCALAR || a.normalized ||
        (a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
         a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
         a.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
      fail_at(where, "accessor " + std::to_string(index) + " (indices) must hold unsigned byte, short or int scalars");
    std::vector<glm::dvec4> values = read(where, index, "indices", {TINYGLTF_TYPE_SCALAR}, true);
    std::vector<std::uint32_t> out(values.size());
    for (std::size_t k = 0; k < values.size(); ++k) out[k] = std::uint32_t(values[k].x);
    return out;
  }

  bool quantized_ = false;

 private:
  const tinygltf::BufferView& view_checked(const std::string& where, int view, const std::string& who) const {
    view_bytes(where, view, 0, 0, who);  // validates the view and its buffer
    return model_.bufferViews[view];
  }

  void apply_sparse(const std::string& where, int index, const tinygltf::Accessor& a, int components, int csize,
                    std::vector<glm::dvec4>& values) const {
    const std::string who = "accessor " + std::to_string(index) + " (sparse)";
    const auto& s = a.sparse;
    if (s.count <= 0 || std::size_t(s.count) > a.count)
      fail_at(where, who + " has a sparse count of " + std::to_string(s.count) + " for " + std::to_string(a.count) +
                         " elements");
    const int isize = component_size(s.indices.componentType);
    if (s.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        s.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        s.indices.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail_at(where, who + " has sparse indices that are not unsigned integers");
    if (s.indices.byteOffset < 0 || s.values.byteOffset < 0) fail_at(where, who + " has a negative byteOffset");
    const unsigned char* idx =
        view_bytes(where, s.indices.bufferView, std::uint64_t(s.indices.byteOffset), std::uint64_t(s.count) * isize,
                   who);
    const std::uint64_t element = std::uint64_t(components) * csize;
    const unsigned char* val =
        view_bytes(where, s.values.bufferView, std::uint64_t(s.values.byteOffset), std::uint64_t(s.count) * element,
                   who);
    std::int64_t previous = -1;
    for (int k = 0; k < s.count; ++k) {
      const auto i = std::int64_t(read_component(idx + std::size_t(k) * isize, s.indices.componentType, false));
      if (i >= std::int64_t(a.count) || i <= previous)
        fail_at(where, who + " has sparse index " + std::to_string(i) + " out of range or out of order");
      previous = i;
      for (int c = 0; c < components; ++c)
        values[std::size_t(i)][c] =
            read_component(val + std::size_t(k) * element + std::size_t(c) * csize, a.componentType, a.normalized);
    }
  }

  const tinygltf::Model& model_;
  std::string file_;
  const SceneOptions& options_;
};

glm::dmat4 local_transform(const tinygltf::Node& n) {
  if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());  // column-major, as glTF
  glm::dmat4 t(1.0), r(1.0), s(1.0);
  if (n.translation.size() == 3) t[3] = glm::dvec4(n.translation[0], n.translation[1], n.translation[2], 1.0);
  if (n.rotation.size() == 4)
    r = glm::mat4_cast(glm::dquat(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]));  // (w, x, y, z)
  if (n.scale.size() == 3) {
    s[0][0] = n.scale[0];
    s[1][1] = n.scale[1];
    s[2][2] = n.scale[2];
  }
  return t * r * s;  // §3.5.3: T * R * S
}

// Triangle corners of a primitive's vertex sequence (§3.7.2.1).
std::vector<std::uint32_t> triangulate(const std::vector<std::uint32_t>& v, int mode) {
  std::vector<std::uint32_t> out;
  if (mode == TINYGLTF_MODE_TRIANGLES) return v;
  if (v.size() < 3) return out;
  const std::size_t n = v.size() - 2;
  out.reserve(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      out.push_back(v[i]);
      out.push_back(v[i + 1 + i % 2]);
      out.push_back(v[i + 2 - i % 2]);
    } else {  // fan
      out.push_back(v[i + 1]);
      out.push_back(v[i + 2]);
      out.push_back(v[0]);
    }
  }
  return out;
}

}  // namespace

std::string percent_decode(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && hex_value(s[i + 1]) >= 0 && hex_value(s[i + 2]) >= 0) {
      out += char(hex_value(s[i + 1]) * 16 + hex_value(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

std::string check_uri(const std::string& uri) {
  if (uri.rfind("data:", 0) == 0) return "";
  if (uri.empty()) return "is empty";
  const std::size_t colon = uri.find(':');
  const std::size_t slash = uri.find_first_of("/\\");
  if (colon != std::string::npos && (slash == std::string::npos || colon < slash))
    return "has the scheme " + uri.substr(0, colon) + ":, and only data: URIs and relative paths are allowed";
  const std::string decoded = percent_decode(uri);
  if (decoded.find('\0') != std::string::npos) return "holds a NUL character";
  if (decoded[0] == '/' || decoded[0] == '\\') return "is an absolute path; use a path relative to the asset";
  const fs::path normal = fs::path(decoded).lexically_normal();
  if (normal.empty() || *normal.begin() == "..") return "escapes the asset's folder";
  return "";
}

Scene load_scene(const fs::path& path, const SceneOptions& options) {
  const std::string name = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(ErrorCode::input, name, "does not exist; check the path");
  if (!fs::is_regular_file(path, ec)) fail(ErrorCode::input, name, "is not a regular file");
  const std::uint64_t size = fs::file_size(path, ec);
  if (size > options.max_file_bytes)
    fail(ErrorCode::input, name, "is larger than kiln accepts (" + std::to_string(options.max_file_bytes) + " bytes)");
  std::vector<unsigned char> bytes(size);
  note_input_file(path);
  {
    std::ifstream in(path, std::ios::binary);
    if (size && !in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(size)))
      fail(ErrorCode::input, name, "cannot be read");
  }

  // The JSON (of a .gltf, or a .glb's first chunk) is checked before tinygltf sees it: URIs, mainly.
  const bool binary = size >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  if (!binary && strcasecmp(path.extension().c_str(), ".glb") == 0)
    fail(ErrorCode::input, name,
         size == 0 ? std::string("is empty, not a .glb")
                   : "is not a .glb (it does not begin with the magic 'glTF'; a .gltf is JSON and named .gltf)");
  std::string json_text;
  if (binary) {
    if (size < 20) fail(ErrorCode::input, name, "is a truncated .glb (no JSON chunk)");
    std::uint32_t header[5];
    std::memcpy(header, bytes.data(), 20);
    if (header[1] != 2) fail(ErrorCode::input, name, "is a .glb of version " + std::to_string(header[1]) + ", not 2");
    if (header[2] > size) fail(ErrorCode::input, name, "is a truncated .glb (its header says " +
                                                           std::to_string(header[2]) + " bytes)");
    if (header[4] != 0x4E4F534A || header[3] > size - 20)
      fail(ErrorCode::input, name, "is a truncated or malformed .glb (bad JSON chunk)");
    json_text.assign(reinterpret_cast<const char*>(bytes.data()) + 20, header[3]);
  } else {
    json_text.assign(bytes.begin(), bytes.end());
  }
  // tinygltf copies extras and extensions recursively, a level of the stack per level of nesting: 20000
  // brackets in 40 KB overflowed it. An asset nests a dozen levels; kMaxJsonDepth is far beyond any.
  if (const std::size_t depth = json_nesting_depth(json_text); depth > kMaxJsonDepth)
    fail(ErrorCode::input, name,
         "nests its JSON " + std::to_string(depth) + " levels deep; at most " + std::to_string(kMaxJsonDepth));
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    std::string what = e.what();
    fail(ErrorCode::input, name, "is not valid glTF JSON (" + what.substr(what.find(']') + 2) + ")");
  }
  for (const char* list : {"buffers", "images"}) {
    if (!json.is_object() || !json.contains(list) || !json[list].is_array()) continue;
    for (std::size_t i = 0; i < json[list].size(); ++i) {
      const auto& item = json[list][i];
      if (!item.is_object() || !item.contains("uri") || !item["uri"].is_string()) continue;
      const std::string uri = item["uri"];
      const std::string problem = check_uri(uri);
      if (!problem.empty())
        fail(ErrorCode::input, name,
             std::string(list).substr(0, std::string(list).size() - 1) + " " + std::to_string(i) + ": URI \"" +
                 uri.substr(0, 80) + "\" " + problem);
    }
  }
  check_document(json, name);
  bool quantized = false;
  if (json.is_object() && json.contains("extensionsRequired") && json["extensionsRequired"].is_array())
    for (const auto& e : json["extensionsRequired"])
      if (e == "KHR_mesh_quantization") quantized = true;
  if (json.is_object() && json.contains("extensionsUsed") && json["extensionsUsed"].is_array())
    for (const auto& e : json["extensionsUsed"])
      if (e == "KHR_mesh_quantization") quantized = true;

  // tinygltf, with reads confined to the asset's folder and images left undecoded.
  Confinement confinement;
  confinement.folder = fs::weakly_canonical(fs::absolute(path).parent_path(), ec);
  confinement.max_bytes = options.max_file_bytes;
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks({confined_exists, no_expansion, confined_read, refuse_write, &confinement});
  loader.SetImageLoader(keep_image_undecoded, nullptr);
  auto asset = std::make_shared<GltfAsset>();
  asset->folder = confinement.folder;
  asset->binary = binary;
  tinygltf::Model& model = asset->model;
  std::string err, warn;
  const std::string base = confinement.folder.string();
  const bool loaded =
      binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), base)
             : loader.LoadASCIIFromString(&model, &err, &warn, json_text.c_str(), unsigned(json_text.size()), base);
  if (!loaded) {
    if (!confinement.refused.empty()) fail(ErrorCode::input, name, confinement.refused);
    // tinygltf's messages carry absolute paths: keep them relative to the asset.
    for (std::size_t at; (at = err.find(base + "/")) != std::string::npos;) err.erase(at, base.size() + 1);
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    for (char& c : err)
      if (c == '\n') c = ' ';
    // A data: URI in the message stands for its payload: "data:MIME;base64,... (N characters)".
    // (A scan, not std::regex, which recurses once a character: a 200,000-character payload overflowed
    // the stack.)
    auto payload_char = [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/' || c == '=' || c == '%';
    };
    std::string shortened;
    std::size_t last = 0;
    for (std::size_t at = err.find("data:"); at != std::string::npos; at = err.find("data:", at + 1)) {
      std::size_t comma = at + 5;
      while (comma < err.size() && err[comma] != ',' && !std::isspace(static_cast<unsigned char>(err[comma]))) ++comma;
      if (comma >= err.size() || err[comma] != ',') continue;
      std::size_t end = comma + 1;
      while (end < err.size() && payload_char(err[end])) ++end;
      if (end - comma - 1 < 16) continue;
      shortened += err.substr(last, comma + 1 - last) + "... (" + std::to_string(end - comma - 1) + " characters)";
      last = at = end;
    }
    err = shortened + err.substr(last);
    if (err.size() > 240) err = err.substr(0, 240) + "...";
    fail(ErrorCode::input, name, "is not a glTF asset kiln can read (" + err + ")");
  }

  Reader reader(model, name, options);
  reader.quantized_ = quantized;
  Scene scene;
  scene.file = name;
  scene.asset = asset;

  // Roots: the default scene's nodes (or scene 0, or every root node when the file has no scene).
  std::vector<int> roots;
  if (!model.scenes.empty()) {
    const int s = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (s >= int(model.scenes.size())) fail(ErrorCode::input, name, "its default scene does not exist");
    roots = model.scenes[s].nodes;
  } else {
    std::vector<bool> child(model.nodes.size(), false);
    for (const auto& n : model.nodes)
      for (int c : n.children)
        if (c >= 0 && c < int(child.size())) child[c] = true;
    for (std::size_t i = 0; i < model.nodes.size(); ++i)
      if (!child[i]) roots.push_back(int(i));
  }

  std::set<int> on_path;
  bool in_subtree_wanted = options.node.empty();
  bool found_node = options.node.empty();
  std::function<void(int, const glm::dmat4&, int, bool)> visit = [&](int index, const glm::dmat4& parent, int depth,
                                                                       bool wanted) {
    if (index < 0 || index >= int(model.nodes.size()))
      fail(ErrorCode::input, name, "node " + std::to_string(index) + " does not exist");
    if (depth > options.max_node_depth || on_path.count(index))
      fail(ErrorCode::input, name, "node " + std::to_string(index) + " is part of a cycle or too deep a hierarchy");
    on_path.insert(index);
    const tinygltf::Node& node = model.nodes[index];
    const glm::dmat4 world = parent * local_transform(node);
    for (double v : node.matrix)
      if (!std::isfinite(v)) fail(ErrorCode::input, name, "node " + std::to_string(index) + " has a non-finite matrix");
    if (!options.node.empty() && node.name == options.node) {
      wanted = true;
      found_node = true;
    }
    if (node.camera >= 0) {  // the preview's --camera gltf[:N]
      if (node.camera >= int(model.cameras.size()))
        fail(ErrorCode::input, name, "node " + std::to_string(index) + " names camera " + std::to_string(node.camera) +
                                         ", which does not exist");
      const tinygltf::Camera& cam = model.cameras[std::size_t(node.camera)];
      if (cam.type == "perspective") {
        SceneCamera c;
        c.name = cam.name.empty() ? node.name : cam.name;
        c.node = index;
        c.eye = glm::dvec3(world[3]);
        const glm::dvec3 forward = -glm::dvec3(world[2]), up = glm::dvec3(world[1]);
        c.yfov = cam.perspective.yfov;
        c.znear = cam.perspective.znear;
        c.zfar = cam.perspective.zfar;
        const bool finite = std::isfinite(c.eye.x) && std::isfinite(c.eye.y) && std::isfinite(c.eye.z) &&
                            std::isfinite(c.yfov) && std::isfinite(c.znear) && std::isfinite(c.zfar);
        if (!finite || !(c.yfov > 0.0 && c.yfov < 3.1) || !(c.znear > 0.0) || (c.zfar != 0.0 && !(c.zfar > c.znear)) ||
            !(glm::length(forward) > 0.0) || !(glm::length(glm::cross(forward, up)) > 0.0))
          fail(ErrorCode::input, name, "camera " + std::to_string(node.camera) + " (node " + std::to_string(index) +
                                           ") has a degenerate placement or projection");
        c.forward = glm::normalize(forward);
        c.up = glm::normalize(up);
        scene.cameras.push_back(std::move(c));
      }
    }
    if (wanted && node.mesh >= 0) {
      if (node.mesh >= int(model.meshes.size()))
        fail(ErrorCode::input, name, "node " + std::to_string(index) + " names mesh " + std::to_string(node.mesh) +
                                         ", which does not exist");
      const tinygltf::Mesh& mesh = model.meshes[node.mesh];
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
        const tinygltf::Primitive& prim = mesh.primitives[p];
        const std::string where = "mesh " + std::to_string(node.mesh) + " primitive " + std::to_string(p);
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            prim.mode != TINYGLTF_MODE_TRIANGLE_FAN && prim.mode != -1) {
          scene.notes.push_back(where + ": skipped, not triangles (mode " + std::to_string(prim.mode) + ")");
          continue;
        }
        const int mode = prim.mode == -1 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        // --mesh-out points this material at the normal map: an index past the list is refused here, as
        // the glTF validator does, rather than written through.
        if (prim.material >= int(model.materials.size()) || prim.material < -1)
          reader.fail_at(where, "names material " + std::to_string(prim.material) + ", which does not exist (" +
                                    std::to_string(model.materials.size()) + " materials)");
        ScenePrimitive out;
        out.mesh = node.mesh;
        out.primitive = int(p);
        out.node = index;
        out.node_name = node.name;
        out.world = world;
        out.mode = mode == TINYGLTF_MODE_TRIANGLES ? "triangles"
                   : mode == TINYGLTF_MODE_TRIANGLE_STRIP ? "triangle strip" : "triangle fan";
        auto attribute = [&](const char* semantic) {
          auto it = prim.attributes.find(semantic);
          return it == prim.attributes.end() ? -1 : it->second;
        };
        if (attribute("POSITION") < 0) reader.fail_at(where, "has no POSITION");
        for (const auto& v : reader.read(where, attribute("POSITION"), "POSITION", {TINYGLTF_TYPE_VEC3}, false))
          out.positions.emplace_back(v);
        const std::string uv_name = "TEXCOORD_" + std::to_string(options.uv_set);
        if (attribute(uv_name.c_str()) < 0)
          reader.fail_at(where, "has no " + uv_name + "; pass --uv N for another UV set, or add UVs");
        for (const auto& v : reader.read(where, attribute(uv_name.c_str()), uv_name.c_str(), {TINYGLTF_TYPE_VEC2}, false))
          out.uvs.emplace_back(v);
        if (attribute("NORMAL") >= 0)
          for (const auto& v : reader.read(where, attribute("NORMAL"), "NORMAL", {TINYGLTF_TYPE_VEC3}, false))
            out.normals.emplace_back(v);
        // §3.7.2.1: without NORMAL the normals are flat, and any TANGENT is then ignored.
        if (attribute("TANGENT") >= 0 && !out.normals.empty())
          for (const auto& v : reader.read(where, attribute("TANGENT"), "TANGENT", {TINYGLTF_TYPE_VEC4}, false))
            out.tangents.push_back(v);
        const std::size_t vertices = out.positions.size();
        if (out.uvs.size() != vertices || (!out.normals.empty() && out.normals.size() != vertices) ||
            (!out.tangents.empty() && out.tangents.size() != vertices))
          reader.fail_at(where, "its attributes have different counts");
        if (options.check_all_attributes) {
          auto check = [&](const std::string& semantic, int accessor) {
            const std::size_t count =
                reader.read(where, accessor, semantic.c_str(),
                            {TINYGLTF_TYPE_SCALAR, TINYGLTF_TYPE_VEC2, TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4}, true)
                    .size();
            if (count != vertices)
              reader.fail_at(where, "accessor " + std::to_string(accessor) + " (" + semantic + ") has " +
                                        std::to_string(count) + " elements, POSITION " + std::to_string(vertices));
          };
          for (const auto& [semantic, accessor] : prim.attributes)
            if (semantic != "POSITION" && semantic != uv_name && semantic != "NORMAL" && semantic != "TANGENT")
              check(semantic, accessor);
          for (std::size_t t = 0; t < prim.targets.size(); ++t)
            for (const auto& [semantic, accessor] : prim.targets[t]) check("target " + std::to_string(t) + " " + semantic, accessor);
        }
        std::vector<std::uint32_t> sequence;
        if (prim.indices >= 0) {
          sequence = reader.read_indices(where, prim.indices);
          for (std::size_t k = 0; k < sequence.size(); ++k)
            if (sequence[k] >= vertices)
              reader.fail_at(where, "accessor " + std::to_string(prim.indices) + " (indices) holds index " +
                                        std::to_string(sequence[k]) + " at element " + std::to_string(k) + ", but there are " +
                                        std::to_string(vertices) + " vertices");
        } else {
          sequence.resize(vertices);
          for (std::size_t k = 0; k < vertices; ++k) sequence[k] = std::uint32_t(k);
        }
        if (mode == TINYGLTF_MODE_TRIANGLES && sequence.size() % 3 != 0)
          reader.fail_at(where, "has " + std::to_string(sequence.size()) + " triangle corners, not a multiple of 3");
        out.indices = triangulate(sequence, mode);
        scene.triangles += out.indices.size() / 3;
        if (scene.triangles > options.max_triangles)
          fail(ErrorCode::input, name, "has more than " + std::to_string(options.max_triangles) + " triangles");
        scene.primitives.push_back(std::move(out));
      }
    }
    for (int c : node.children) visit(c, world, depth + 1, wanted);
    on_path.erase(index);
  };
  for (int r : roots) visit(r, glm::dmat4(1.0), 0, in_subtree_wanted);
  if (!found_node) fail(ErrorCode::usage, name, "has no node named \"" + options.node + "\" in its default scene");
  if (scene.primitives.empty()) fail(ErrorCode::input, name, "has no triangle mesh in its default scene");
  return scene;
}

}  // namespace kiln

namespace kiln {

std::expected<MeshInfo, Error> inspect_mesh(const std::filesystem::path& file, const MeshOptions& options) {
  try {
    if (options.uv_set < 0 || options.uv_set > 7)
      return std::unexpected(Error{ErrorCode::usage, "", "--uv must be within [0, 7]"});
    SceneOptions scene_options;
    scene_options.uv_set = options.uv_set;
    scene_options.node = options.node;
    const Scene scene = load_scene(file, scene_options);
    MeshInfo info;
    info.file = scene.file;
    info.triangles = scene.triangles;
    info.notes = scene.notes;
    for (const ScenePrimitive& p : scene.primitives)
      info.primitives.push_back({p.mesh, p.primitive, p.node, p.node_name, p.mode, p.positions.size(),
                                 p.indices.size() / 3, !p.normals.empty(), !p.tangents.empty()});
    return info;
  } catch (const Failure& f) {
    return std::unexpected(f.error());
  } catch (const std::bad_alloc&) {
    return std::unexpected(Error{ErrorCode::input, file.string(), "needs more memory than is available"});
  } catch (const std::exception& e) {
    return std::unexpected(Error{ErrorCode::input, file.string(), std::string("cannot be read: ") + e.what()});
  }
}

std::string mesh_info_json(const MeshInfo& info) {
  nlohmann::json prims = nlohmann::json::array();
  for (const PrimitiveInfo& p : info.primitives)
    prims.push_back({{"mesh", p.mesh}, {"primitive", p.primitive}, {"node", p.node}, {"node_name", p.node_name},
                     {"mode", p.mode}, {"vertices", p.vertices}, {"triangles", p.triangles},
                     {"has_normals", p.has_normals}, {"has_tangents", p.has_tangents}});
  return nlohmann::json{{"file", info.file}, {"triangles", info.triangles}, {"primitives", prims},
                        {"notes", info.notes}}
             .dump(2) +
         "\n";
}

void fail_on_triangle(const Scene& scene, std::size_t index, const std::string& what) {
  std::size_t first = 0;
  for (const ScenePrimitive& p : scene.primitives) {
    const std::size_t count = p.indices.size() / 3;
    if (index < first + count)
      fail(ErrorCode::input, scene.file,
           "mesh " + std::to_string(p.mesh) + " primitive " + std::to_string(p.primitive) + " (node " +
               (p.node_name.empty() ? std::to_string(p.node) : "'" + p.node_name + "'") + ") triangle " +
               std::to_string(index - first) + " " + what);
    first += count;
  }
  fail(ErrorCode::input, scene.file, "triangle " + std::to_string(index) + " " + what);
}

}  // namespace kiln
