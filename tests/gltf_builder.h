// Builds small glTF assets for tests: JSON with nlohmann, binary data packed by hand, written as
// .gltf (external .bin or data: URI) or .glb. Deliberately permissive, so tests can break any part.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace kiln::test {

inline std::string base64(const std::vector<std::uint8_t>& data) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < data.size(); i += 3) {
    std::uint32_t v = std::uint32_t(data[i]) << 16;
    if (i + 1 < data.size()) v |= std::uint32_t(data[i + 1]) << 8;
    if (i + 2 < data.size()) v |= data[i + 2];
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < data.size() ? table[(v >> 6) & 63] : '=';
    out += i + 2 < data.size() ? table[v & 63] : '=';
  }
  return out;
}

struct GltfBuilder {
  nlohmann::json json = {{"asset", {{"version", "2.0"}}}, {"bufferViews", nlohmann::json::array()},
                         {"accessors", nlohmann::json::array()}};
  std::vector<std::uint8_t> bin;

  template <class T>
  int add_view(const std::vector<T>& values, int stride = 0) {
    while (bin.size() % 4) bin.push_back(0);
    nlohmann::json view = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", values.size() * sizeof(T)}};
    if (stride) view["byteStride"] = stride;
    const auto* bytes = reinterpret_cast<const std::uint8_t*>(values.data());
    bin.insert(bin.end(), bytes, bytes + values.size() * sizeof(T));
    json["bufferViews"].push_back(view);
    return int(json["bufferViews"].size()) - 1;
  }
  int add_accessor(int view, int component_type, std::size_t count, const char* type, bool normalized = false,
                   std::size_t byte_offset = 0) {
    nlohmann::json a = {{"bufferView", view}, {"componentType", component_type}, {"count", count}, {"type", type}};
    if (normalized) a["normalized"] = true;
    if (byte_offset) a["byteOffset"] = byte_offset;
    json["accessors"].push_back(a);
    return int(json["accessors"].size()) - 1;
  }

  // A unit quad in the xy plane: positions (u, 1 - v, 0), normal +z, UVs (u, v); two triangles.
  static GltfBuilder quad(bool normals = true) {
    GltfBuilder b;
    const std::vector<float> p = {0, 1, 0, 1, 1, 0, 1, 0, 0, 0, 0, 0};
    const std::vector<float> uv = {0, 0, 1, 0, 1, 1, 0, 1};
    const std::vector<float> n = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    const std::vector<std::uint16_t> idx = {0, 3, 2, 0, 2, 1};
    nlohmann::json attributes = {{"POSITION", b.add_accessor(b.add_view(p), 5126, 4, "VEC3")},
                                 {"TEXCOORD_0", b.add_accessor(b.add_view(uv), 5126, 4, "VEC2")}};
    if (normals) attributes["NORMAL"] = b.add_accessor(b.add_view(n), 5126, 4, "VEC3");
    const int indices = b.add_accessor(b.add_view(idx), 5123, 6, "SCALAR");
    b.json["meshes"] = {{{"primitives", {{{"attributes", attributes}, {"indices", indices}}}}}};
    b.json["nodes"] = {{{"mesh", 0}, {"name", "quad"}}};
    b.json["scenes"] = {{{"nodes", {0}}}};
    b.json["scene"] = 0;
    return b;
  }

  nlohmann::json& primitive(int mesh = 0, int p = 0) { return json["meshes"][mesh]["primitives"][p]; }

  // .gltf with its buffer in `bin_name` beside it, or as a data: URI when bin_name is empty.
  void write_gltf(const std::filesystem::path& path, const std::string& bin_name = "") {
    nlohmann::json j = json;
    j["buffers"] = {{{"byteLength", bin.size()}}};
    if (bin_name.empty()) {
      j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
    } else {
      j["buffers"][0]["uri"] = bin_name;
      std::ofstream(path.parent_path() / bin_name, std::ios::binary)
          .write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
    }
    std::ofstream(path) << j.dump();
  }

  void write_glb(const std::filesystem::path& path) {
    nlohmann::json j = json;
    std::vector<std::uint8_t> data = bin;
    while (data.size() % 4) data.push_back(0);
    j["buffers"] = {{{"byteLength", bin.size()}}};
    std::string text = j.dump();
    while (text.size() % 4) text += ' ';
    const std::uint32_t total = std::uint32_t(12 + 8 + text.size() + 8 + data.size());
    std::ofstream out(path, std::ios::binary);
    auto u32 = [&](std::uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    out.write("glTF", 4);
    u32(2);
    u32(total);
    u32(std::uint32_t(text.size()));
    u32(0x4E4F534A);  // JSON
    out.write(text.data(), std::streamsize(text.size()));
    u32(std::uint32_t(data.size()));
    u32(0x004E4942);  // BIN
    out.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
  }
};

}  // namespace kiln::test
