// --mesh-out: the asset written back with TANGENT (and flat NORMAL) added, triangle and corner order
// kept, everything else passed through, and accepted by the Khronos glTF-Validator.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <set>
#include <fstream>

#include <nlohmann/json.hpp>

#include "failure.h"
#include "gltf_builder.h"
#include "gltf_scene.h"
#include "gltf_writer.h"
#include "mesh_frames.h"
#include "png_writer.h"
#include "test_support.h"

namespace kiln {
namespace {

using test::GltfBuilder;
using test::TempDir;

BakeResult bake_mesh(const std::filesystem::path& in, const std::filesystem::path& out, bool recompute = false) {
  BakeRequest r;
  r.mesh_path = in;
  r.mesh_out_path = out;
  r.recompute_tangents = recompute;
  auto result = bake(r);
  EXPECT_TRUE(result) << (result ? "" : result.error().describe());
  return result ? *result : BakeResult{};
}

// The Khronos glTF-Validator's verdict: 0 when it reports no error (scripts/install-deps.sh installs it).
int validator_errors(const std::filesystem::path& file, std::string* output = nullptr) {
  const std::string modules = std::string(KILN_SOURCE_DIR) + "/.cache/gltf-validator";
  const std::string log = file.string() + ".validator.txt";
  auto quoted = [](const std::string& s) { return "'" + s + "'"; };  // test paths hold no quotes
  const std::string command = "node " + quoted(std::string(KILN_SOURCE_DIR) + "/tests/tools/validate_gltf.cjs") + " " +
                              quoted(modules) + " " + quoted(file.string()) + " > " + quoted(log) + " 2>&1";
  const int status = std::system(command.c_str());
  if (output) *output = test::read_file(log);
  std::filesystem::remove(log);
  return WEXITSTATUS(status);
}

// Corner positions in triangle order: what "triangle order and corner order kept" means.
std::vector<glm::dvec3> corner_positions(const Scene& s) {
  std::vector<glm::dvec3> out;
  for (const ScenePrimitive& p : s.primitives)
    for (std::uint32_t v : p.indices) out.push_back(p.positions[v]);
  return out;
}

// The GLB's JSON chunk and the length of its BIN chunk.
std::pair<nlohmann::json, std::uint32_t> glb_parts(const std::filesystem::path& path) {
  const std::string bytes = test::read_file(path);
  std::uint32_t json_length = 0, bin_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  if (bytes.size() >= 20 + json_length + 8) std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
  return {nlohmann::json::parse(bytes.substr(20, json_length)), bin_length};
}

// The rewritten primitives' old vertex and index data is dropped: every accessor of the output is a
// primitive's, every view an accessor's, and the BIN chunk is their bytes with 4-byte alignment, so
// the bundled rock (117 KB in) comes out at the size of its new data alone. Beside an extension kiln
// does not know, which might refer to data by index, everything is kept.
TEST(MeshOut, CarriesNoDataNothingRefersTo) {
  TempDir dir;
  const std::filesystem::path rock = std::filesystem::path(KILN_SOURCE_DIR) / "samples/rock.glb";
  bake_mesh(rock, dir / "out.glb");
  const auto [json, bin] = glb_parts(dir / "out.glb");
  std::set<int> accessors, views;
  for (const auto& mesh : json["meshes"])
    for (const auto& p : mesh["primitives"]) {
      for (const auto& [semantic, a] : p["attributes"].items()) accessors.insert(a.get<int>());
      if (p.contains("indices")) accessors.insert(p["indices"].get<int>());
    }
  EXPECT_EQ(accessors.size(), json["accessors"].size());
  std::uint64_t bytes = 0;
  for (const auto& a : json["accessors"]) views.insert(a["bufferView"].get<int>());
  EXPECT_EQ(views.size(), json["bufferViews"].size());
  for (const auto& v : json["bufferViews"]) bytes += (v["byteLength"].get<std::uint64_t>() + 3) / 4 * 4;
  EXPECT_LE(bin, bytes + 3);
  EXPECT_EQ(json["buffers"].size(), 1u);
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.glb", &report), 0) << report;

  GltfBuilder b = GltfBuilder::quad();
  b.json["extensionsUsed"] = {"EXT_kiln_unknown"};
  b.write_glb(dir / "unknown.glb");
  bake_mesh(dir / "unknown.glb", dir / "unknown_out.glb");
  const auto [kept, kept_bin] = glb_parts(dir / "unknown_out.glb");
  const auto [in, in_bin] = glb_parts(dir / "unknown.glb");
  EXPECT_GT(kept["accessors"].size(), in["accessors"].size());  // the old ones and the new
  EXPECT_GT(kept_bin, in_bin);
}

// The renumbering follows every reference: a morph target (re-gathered with the rewritten primitive), an
// animation of the node's weights (its sampler's input and output accessors), and a mesh no node uses
// (written as it was) whose POSITION is a sparse accessor, with no view of its own and its indices and
// values in views. Each still reads the same data after the old is dropped, and the validator accepts
// the file.
TEST(MeshOut, DroppingOldDataKeepsMorphTargetsSparseAccessorsAndAnimations) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  const int morph_in = b.add_accessor(b.add_view(std::vector<float>{0, 0, 0.5f, 0, 0, 0, 0, 0, 0.25f, 0, 0, 0}),
                                      5126, 4, "VEC3");
  b.json["accessors"][std::size_t(morph_in)]["min"] = {0, 0, 0};
  b.json["accessors"][std::size_t(morph_in)]["max"] = {0, 0, 0.5};
  b.primitive()["targets"] = {{{"POSITION", morph_in}}};
  b.json["meshes"][0]["weights"] = {0.0};
  const int times = b.add_accessor(b.add_view(std::vector<float>{0, 1}), 5126, 2, "SCALAR");
  b.json["accessors"][std::size_t(times)]["min"] = {0.0};
  b.json["accessors"][std::size_t(times)]["max"] = {1.0};
  const int weights = b.add_accessor(b.add_view(std::vector<float>{0, 1}), 5126, 2, "SCALAR");
  b.json["animations"] = {{{"samplers", {{{"input", times}, {"output", weights}}}},
                           {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}}}};
  const int sparse_indices = b.add_view(std::vector<std::uint16_t>{0, 2});  // increasing, as glTF requires
  const int sparse_values = b.add_view(std::vector<float>{0, 0, 0.5f, 0, 0, 0.25f});
  nlohmann::json sparse = {{"componentType", 5126}, {"count", 3}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {0, 0, 0.5}}};
  sparse["sparse"] = {{"count", 2},
                      {"indices", {{"bufferView", sparse_indices}, {"componentType", 5123}}},
                      {"values", {{"bufferView", sparse_values}}}};
  b.json["accessors"].push_back(sparse);
  b.json["meshes"].push_back({{"primitives", {{{"attributes", {{"POSITION", int(b.json["accessors"].size()) - 1}}}}}}});
  b.write_glb(dir / "in.glb");
  bake_mesh(dir / "in.glb", dir / "out.glb");

  const auto [json, bin] = glb_parts(dir / "out.glb");
  const std::string bytes = test::read_file(dir / "out.glb");
  std::uint32_t json_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  const std::size_t bin_start = 20 + json_length + 8;
  auto floats_of_view = [&](std::size_t view, std::size_t count) {
    std::vector<float> out(count);
    const auto& v = json["bufferViews"][view];
    EXPECT_GE(v["byteLength"].get<std::size_t>(), count * 4);
    std::memcpy(out.data(), bytes.data() + bin_start + v.value("byteOffset", std::size_t(0)), count * 4);
    return out;
  };
  const auto& accessors = json["accessors"];
  for (const auto& a : accessors) {
    if (a.contains("bufferView")) {
      EXPECT_LT(a["bufferView"].get<std::size_t>(), json["bufferViews"].size());
    }
  }
  // The morph target, dense, in the new vertex order (old 0, 3, 2, 1: the corners' first appearances).
  const auto& prim = json["meshes"][0]["primitives"][0];
  ASSERT_EQ(prim["targets"].size(), 1u);
  const auto& morph = accessors[prim["targets"][0]["POSITION"].get<std::size_t>()];
  const std::vector<float> morph_values = floats_of_view(morph["bufferView"].get<std::size_t>(), 12);
  EXPECT_EQ(morph_values[2], 0.5f);
  EXPECT_EQ(morph_values[8], 0.25f);
  // The animation's accessors.
  const auto& sampler = json["animations"][0]["samplers"][0];
  EXPECT_EQ(floats_of_view(accessors[sampler["input"].get<std::size_t>()]["bufferView"].get<std::size_t>(), 2),
            (std::vector<float>{0, 1}));
  EXPECT_EQ(accessors[sampler["output"].get<std::size_t>()]["count"], 2);
  // The unused mesh's sparse accessor: its values through the renumbered view.
  const auto& kept = accessors[json["meshes"][1]["primitives"][0]["attributes"]["POSITION"].get<std::size_t>()];
  ASSERT_TRUE(kept.contains("sparse"));
  EXPECT_FALSE(kept.contains("bufferView"));
  const std::vector<float> values = floats_of_view(kept["sparse"]["values"]["bufferView"].get<std::size_t>(), 6);
  EXPECT_EQ(values[2], 0.5f);
  EXPECT_EQ(values[5], 0.25f);
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.glb", &report), 0) << report;
}

TEST(MeshOut, AddsTangentsKeepsCornerOrderAndValidates) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.json["materials"] = {{{"name", "rock"}, {"extensions", {{"EXT_kiln_unknown", {{"answer", 42}}}}}}};
  b.json["extensionsUsed"] = {"EXT_kiln_unknown"};
  b.primitive()["material"] = 0;
  b.json["nodes"][0]["extras"] = {{"note", "kept"}};
  b.write_glb(dir / "in.glb");
  const BakeResult r = bake_mesh(dir / "in.glb", dir / "out.glb");
  ASSERT_TRUE(r.mesh);
  EXPECT_EQ(r.mesh->primitives_generated, 1u);

  const Scene in = load_scene(dir / "in.glb", {});
  const Scene out = load_scene(dir / "out.glb", {});
  EXPECT_EQ(corner_positions(out), corner_positions(in));
  ASSERT_EQ(out.primitives.size(), 1u);
  ASSERT_FALSE(out.primitives[0].tangents.empty());
  const std::vector<PrimitiveFrames> frames = corner_frames(in, false);
  for (std::size_t c = 0; c < out.primitives[0].indices.size(); ++c) {
    const glm::dvec4 t = out.primitives[0].tangents[out.primitives[0].indices[c]];
    EXPECT_EQ(glm::vec4(t), frames[0].tangents[c]) << c;
  }
  const std::string text = test::read_file(dir / "out.glb");
  for (const char* kept : {"EXT_kiln_unknown", "\"answer\":42", "\"rock\"", "\"note\":\"kept\""})
    EXPECT_NE(text.find(kept), std::string::npos) << kept;
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.glb", &report), 0) << report;
}

TEST(MeshOut, FlatNormalsWhereTheFileHasNone) {
  TempDir dir;
  GltfBuilder::quad(false).write_gltf(dir / "in.gltf", "in.bin");
  const BakeResult r = bake_mesh(dir / "in.gltf", dir / "out.gltf");
  EXPECT_EQ(r.mesh->primitives_flat, 1u);
  const Scene out = load_scene(dir / "out.gltf", {});
  ASSERT_EQ(out.primitives[0].normals.size(), out.primitives[0].positions.size());
  for (const glm::dvec3& n : out.primitives[0].normals) EXPECT_EQ(n, glm::dvec3(0, 0, 1));
  EXPECT_EQ(out.primitives[0].positions.size(), 4u);  // one normal per vertex here: nothing to split
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.gltf", &report), 0) << report;
}

TEST(MeshOut, StripsBecomeListsInTheSameCornerOrderAndInstancesAreWrittenOnce) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.primitive().erase("indices");
  b.primitive()["mode"] = 5;
  b.json["nodes"] = {{{"mesh", 0}}, {{"mesh", 0}, {"translation", {3, 0, 0}}}};
  b.json["scenes"] = {{{"nodes", {0, 1}}}};
  b.write_glb(dir / "in.glb");
  bake_mesh(dir / "in.glb", dir / "out.glb");
  const Scene in = load_scene(dir / "in.glb", {});
  const Scene out = load_scene(dir / "out.glb", {});
  EXPECT_EQ(corner_positions(out), corner_positions(in));
  EXPECT_EQ(out.primitives[0].mode, "triangles");
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.glb", &report), 0) << report;
}

TEST(MeshOut, ValidTangentsAreKeptUnlessRecomputeIsAsked) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  // Deliberately not what MikkTSpace gives (+x): kiln must keep the file's own.
  const std::vector<float> t = {0, 1, 0, -1, 0, 1, 0, -1, 0, 1, 0, -1, 0, 1, 0, -1};
  b.primitive()["attributes"]["TANGENT"] = b.add_accessor(b.add_view(t), 5126, 4, "VEC4");
  b.write_glb(dir / "in.glb");
  BakeResult r = bake_mesh(dir / "in.glb", dir / "out.glb");
  EXPECT_EQ(r.mesh->primitives_with_valid_tangents, 1u);
  bool skipped = false;
  for (const StageReport& s : r.stages)
    if (s.name == "tangents") skipped = !s.ran && s.reason.find("valid TANGENT") != std::string::npos;
  EXPECT_TRUE(skipped);
  const Scene kept = load_scene(dir / "out.glb", {});
  EXPECT_EQ(kept.primitives[0].tangents[0], glm::dvec4(0, 1, 0, -1));
  r = bake_mesh(dir / "in.glb", dir / "re.glb", true);
  EXPECT_EQ(r.mesh->primitives_generated, 1u);
  EXPECT_NE(load_scene(dir / "re.glb", {}).primitives[0].tangents[0], glm::dvec4(0, 1, 0, -1));
}

TEST(MeshOut, InvalidTangentsAreRegenerated) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  const std::vector<float> t = {2, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 0.5f};  // not unit, |w| != 1
  b.primitive()["attributes"]["TANGENT"] = b.add_accessor(b.add_view(t), 5126, 4, "VEC4");
  b.write_glb(dir / "in.glb");
  EXPECT_EQ(bake_mesh(dir / "in.glb", dir / "out.glb").mesh->primitives_generated, 1u);
}

TEST(MeshOut, RefusesToOverwriteItsInputAndOddExtensions) {
  TempDir dir;
  GltfBuilder::quad().write_glb(dir / "in.glb");
  BakeRequest r;
  r.mesh_path = dir / "in.glb";
  r.mesh_out_path = dir / "in.glb";
  auto same = bake(r);
  ASSERT_FALSE(same);
  EXPECT_EQ(same.error().code, ErrorCode::usage);
  r.mesh_out_path = dir / "out.obj";
  auto obj = bake(r);
  ASSERT_FALSE(obj);
  EXPECT_EQ(obj.error().code, ErrorCode::usage);
  r.mesh_path.clear();
  r.mesh_out_path = dir / "out.glb";
  EXPECT_FALSE(bake(r));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"in.glb"});
}


// ---------------------------------------------------------------------------------------------
// The baked normal map recorded as normalTexture.

// A small flat tangent-space normal map (0.5, 0.5, 1) as PNG bytes.
NormalTexture flat_normal_map(int tex_coord) {
  PngLayout layout;
  layout.width = 8;
  layout.height = 4;
  layout.attributes = {{"kiln:map", "normal"}};
  std::vector<std::uint16_t> texels;
  for (int k = 0; k < 8 * 4; ++k) texels.insert(texels.end(), {32768, 32768, 65535});
  NormalTexture t;
  t.png = encode_png16(layout, texels.data(), 6, 8 * 6);
  t.tex_coord = tex_coord;
  return t;
}

// What the lead's bake will do after baking: the asset written back with tangents and the map.
void write_with_normal_map(const std::filesystem::path& in, const std::filesystem::path& out,
                           const NormalTexture& texture) {
  SceneOptions options;
  options.uv_set = texture.tex_coord;
  options.check_all_attributes = true;  // as the bake's --mesh-out
  const Scene scene = load_scene(in, options);
  write_mesh_with_tangents(scene, corner_frames(scene, false), out, &texture);
}

// The JSON of a .gltf, or of a .glb's first chunk; `bin` gets a .glb's binary chunk.
nlohmann::json document(const std::filesystem::path& file, std::string* bin = nullptr) {
  const std::string bytes = test::read_file(file);
  if (file.extension() != ".glb") return nlohmann::json::parse(bytes);
  auto u32 = [&](std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, bytes.data() + at, 4);
    return std::size_t(v);
  };
  const std::size_t json_length = u32(12);
  if (bin) *bin = bytes.substr(20 + json_length + 8, u32(20 + json_length));
  return nlohmann::json::parse(bytes.substr(20, json_length));
}

// The quad with TEXCOORD_1 = TEXCOORD_0 mirrored in u, an existing textured material, a sampler, and
// an 8-bit PNG image beside the asset.
GltfBuilder textured_quad(const std::filesystem::path& folder) {
  GltfBuilder b = GltfBuilder::quad();
  const std::vector<float> uv1 = {1, 0, 0, 0, 0, 1, 1, 1};
  b.primitive()["attributes"]["TEXCOORD_1"] = b.add_accessor(b.add_view(uv1), 5126, 4, "VEC2");
  test::Image base;
  base.width = base.height = 2;
  base.channels = 3;
  base.texels.assign(12, 0.5f);
  test::write_png(folder / "base color.png", base, 8);
  b.json["images"] = {{{"uri", "base%20color.png"}}};
  b.json["samplers"] = {{{"magFilter", 9728}, {"wrapS", 33071}}};
  b.json["textures"] = {{{"source", 0}, {"sampler", 0}}};
  b.json["materials"] = {
      {{"name", "rock"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}},
      {{"name", "unrelated"}, {"pbrMetallicRoughness", {{"roughnessFactor", 0.25}}}}};
  b.primitive()["material"] = 0;
  return b;
}

TEST(MeshOutNormalTexture, GlbWithoutMaterialsGetsAnEmbeddedImageAndADefaultMaterial) {
  TempDir dir;
  GltfBuilder::quad().write_glb(dir / "in.glb");
  const NormalTexture texture = flat_normal_map(0);
  write_with_normal_map(dir / "in.glb", dir / "out.glb", texture);
  std::string bin;
  const nlohmann::json j = document(dir / "out.glb", &bin);
  ASSERT_EQ(j["materials"].size(), 1u);
  EXPECT_EQ(j["meshes"][0]["primitives"][0]["material"], 0);
  EXPECT_EQ(j["materials"][0]["normalTexture"], nlohmann::json({{"index", 0}}));  // texCoord 0, scale 1: defaults
  EXPECT_EQ(j["textures"][0]["source"], 0);
  const nlohmann::json& image = j["images"][0];
  EXPECT_EQ(image["mimeType"], "image/png");
  EXPECT_FALSE(image.contains("uri"));
  const nlohmann::json& view = j["bufferViews"][image["bufferView"].get<int>()];
  EXPECT_FALSE(view.contains("byteStride"));
  EXPECT_FALSE(view.contains("target"));
  EXPECT_EQ(bin.substr(view["byteOffset"].get<std::size_t>(), view["byteLength"].get<std::size_t>()),
            std::string(texture.png.begin(), texture.png.end()));
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"in.glb", "out.glb"}));
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.glb", &report), 0) << report;
  EXPECT_EQ(report.find("IMAGE"), std::string::npos) << report;  // it read the 16-bit PNG as image/png
}

TEST(MeshOutNormalTexture, GltfGetsASiblingPngAndKeepsExistingTexturesWithTexCoord1) {
  TempDir dir;
  std::filesystem::create_directory(dir / "out");
  GltfBuilder b = textured_quad(dir.path());
  // A line primitive (not baked) that shares material 0: it must not get the normal map.
  nlohmann::json line = b.primitive();
  line["mode"] = 1;
  nlohmann::json& position = b.json["accessors"][line["attributes"]["POSITION"].get<int>()];
  position["min"] = {0, 0, 0};  // the line keeps the input's accessors: they must be valid glTF
  position["max"] = {1, 1, 0};
  b.json["meshes"][0]["primitives"].push_back(line);
  b.write_gltf(dir / "in.gltf", "in.bin");
  const NormalTexture texture = flat_normal_map(1);
  write_with_normal_map(dir / "in.gltf", dir / "out" / "my rock.gltf", texture);

  EXPECT_EQ(test::read_file(dir / "out" / "my rock_normal.png"), std::string(texture.png.begin(), texture.png.end()));
  const nlohmann::json j = document(dir / "out" / "my rock.gltf");
  ASSERT_EQ(j["images"].size(), 2u);
  EXPECT_EQ(j["images"][0]["uri"], "../base%20color.png");  // kept, relative to the output's folder
  EXPECT_EQ(j["images"][1]["uri"], "my%20rock_normal.png");
  EXPECT_EQ(j["samplers"].size(), 1u);
  ASSERT_EQ(j["textures"].size(), 2u);
  EXPECT_EQ(j["textures"][0], nlohmann::json({{"source", 0}, {"sampler", 0}}));
  EXPECT_EQ(j["textures"][1]["source"], 1);
  // Material 0 stays as it was for the line; the baked triangles get a copy carrying the map.
  ASSERT_EQ(j["materials"].size(), 3u);
  EXPECT_FALSE(j["materials"][0].contains("normalTexture"));
  EXPECT_FALSE(j["materials"][1].contains("normalTexture"));
  EXPECT_EQ(j["materials"][1]["name"], "unrelated");
  EXPECT_EQ(j["materials"][2]["name"], "rock");
  EXPECT_EQ(j["materials"][2]["pbrMetallicRoughness"]["baseColorTexture"]["index"], 0);
  EXPECT_EQ(j["materials"][2]["normalTexture"], nlohmann::json({{"index", 1}, {"texCoord", 1}}));
  EXPECT_EQ(j["meshes"][0]["primitives"][0]["material"], 2);
  EXPECT_EQ(j["meshes"][0]["primitives"][1]["material"], 0);
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out" / "my rock.gltf", &report), 0) << report;
  EXPECT_EQ(report.find("IMAGE"), std::string::npos) << report;  // the validator read both images
}

TEST(MeshOutNormalTexture, GlbWithAnExistingMaterialAndTexCoord1) {
  TempDir dir;
  GltfBuilder b = textured_quad(dir.path());
  b.json["materials"][0]["normalTexture"] = {{"index", 0}, {"scale", 0.5}};  // replaced by kiln's
  b.write_glb(dir / "in.glb");
  write_with_normal_map(dir / "in.glb", dir / "out.glb", flat_normal_map(1));
  const nlohmann::json j = document(dir / "out.glb");
  ASSERT_EQ(j["materials"].size(), 2u);  // no other primitive uses "rock": changed in place
  EXPECT_EQ(j["materials"][0]["normalTexture"], nlohmann::json({{"index", 1}, {"texCoord", 1}}));
  EXPECT_EQ(j["materials"][1], nlohmann::json({{"name", "unrelated"}, {"pbrMetallicRoughness", {{"roughnessFactor", 0.25}}}}));
  EXPECT_EQ(j["images"][0]["uri"], "base%20color.png");
  std::string report;
  EXPECT_EQ(validator_errors(dir / "out.glb", &report), 0) << report;
}

TEST(MeshOutNormalTexture, ASiblingNameThatIsTakenWritesNothing) {
  TempDir dir;
  GltfBuilder b = textured_quad(dir.path());
  b.write_gltf(dir / "in.gltf", "in.bin");
  NormalTexture texture = flat_normal_map(0);
  texture.file_name = "base color.png";  // the asset's own image
  const std::vector<std::string> before = dir.entries();
  try {
    write_with_normal_map(dir / "in.gltf", dir / "out.gltf", texture);
    ADD_FAILURE() << "an image of the asset was overwritten";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().code, ErrorCode::usage);
  }
  texture.file_name = "in.bin";
  EXPECT_THROW(write_with_normal_map(dir / "in.gltf", dir / "out.gltf", texture), Failure);
  texture.file_name = "sub/normal.png";
  EXPECT_THROW(write_with_normal_map(dir / "in.gltf", dir / "out.gltf", texture), Failure);
  texture.file_name.clear();
  EXPECT_THROW(write_with_normal_map(dir / "in.gltf", dir / "missing" / "out.gltf", texture), Failure);
  EXPECT_EQ(dir.entries(), before);
}

// Seeded mutations of a textured asset (its JSON's values replaced by edge values or removed, or the
// .glb's bytes overwritten or cut short): each is read and written back with a normal map, or refused
// with an input error naming it, and what was written reads again. Mutation fuzzing found two crashes
// here (a material index past the list; see also Cli.MeshOutNormalTextureOfAHalfMapIsItsValues); the
// asan preset runs this test too, where a bad read or write fails it.
TEST(MeshOutNormalTexture, SeededMutationsAreWrittenOrRefusedCleanly) {
  TempDir dir;
  GltfBuilder original = textured_quad(dir.path());
  original.write_glb(dir / "original.glb");
  const std::string original_bytes = test::read_file(dir / "original.glb");
  const NormalTexture texture = flat_normal_map(0);
  std::mt19937 random(20261225);  // the same mutations on every run
  auto pick = [&](std::size_t n) { return n == 0 ? std::size_t(0) : std::size_t(random() % n); };
  const std::vector<nlohmann::json> edges = {-1, 0, 1, 2, 3, 5, 255, 5121, 5123, 5125, 5126, 65535, 2147483647,
                                             -2147483648LL, 4294967295LL, 9007199254740992LL, 1e300, -0.0, "",
                                             "VEC4", "MAT4", "../x.bin", nullptr, nlohmann::json::array()};
  int written = 0, refused = 0;
  for (int it = 0; it < 400; ++it) {
    const std::filesystem::path in = dir / ("in" + std::to_string(it) + ".glb"), out = dir / "out.glb";
    if (it % 2 == 0) {
      GltfBuilder b = original;
      nlohmann::json flat = b.json.flatten();
      for (std::size_t m = 0, count = 1 + pick(3); m < count; ++m) {
        auto at = std::next(flat.begin(), std::ptrdiff_t(pick(flat.size())));
        if (pick(4) == 0) {
          flat.erase(at);
        } else {
          at.value() = edges[pick(edges.size())];
        }
      }
      try {
        b.json = flat.unflatten();
      } catch (const nlohmann::json::exception&) {
        continue;  // a mutation nlohmann cannot turn back into a document (not kiln's input)
      }
      b.write_glb(in);
    } else {
      std::string bytes = original_bytes;
      for (std::size_t m = 0, count = 1 + pick(6); m < count; ++m) {
        if (pick(8) == 0) {
          bytes.resize(pick(bytes.size()));
        } else if (!bytes.empty()) {
          bytes[pick(std::min<std::size_t>(bytes.size(), pick(3) ? 600 : bytes.size()))] = char(pick(256));
        }
      }
      std::ofstream(in, std::ios::binary) << bytes;
    }
    std::filesystem::remove(out);
    try {
      write_with_normal_map(in, out, texture);
      ++written;
      EXPECT_NO_THROW(load_scene(out, {})) << in;
    } catch (const Failure& f) {
      ++refused;
      EXPECT_EQ(f.error().code, ErrorCode::input) << in << ": " << f.error().describe();
      EXPECT_EQ(f.error().file, in.string());
      EXPECT_FALSE(f.error().message.empty());
      EXPECT_FALSE(std::filesystem::exists(out)) << in;
    }
    std::filesystem::remove(in);
  }
  // Both outcomes occur (the mutations are neither all harmless nor all fatal).
  EXPECT_GT(written, 20);
  EXPECT_GT(refused, 100);
  std::printf("mutations: %d written, %d refused\n", written, refused);
}

}  // namespace
}  // namespace kiln
