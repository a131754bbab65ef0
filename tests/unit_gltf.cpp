// glTF reading: what kiln takes from valid assets (every layout the spec allows), and the corpus of
// broken or hostile files, each refused with a message naming the file, mesh, primitive and accessor.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "failure.h"
#include "gltf_builder.h"
#include "gltf_scene.h"
#include "test_support.h"

namespace kiln {
namespace {

using test::GltfBuilder;
using test::TempDir;

Scene load(const std::filesystem::path& p, SceneOptions o = {}) { return load_scene(p, o); }

// Loads `file` expecting an input error whose message contains every one of `parts`.
void expect_refused(const std::filesystem::path& file, std::initializer_list<std::string> parts, SceneOptions o = {}) {
  try {
    load_scene(file, o);
    ADD_FAILURE() << file << ": expected an error";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().code, ErrorCode::input) << f.error().describe();
    EXPECT_EQ(f.error().file, file.string());
    for (const std::string& p : parts)
      EXPECT_NE(f.error().message.find(p), std::string::npos) << "expected \"" << p << "\" in: " << f.error().message;
  }
}

TEST(Gltf, QuadFromExternalBufferDataUriAndGlbAgree) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.write_gltf(dir / "a.gltf", "a.bin");
  b.write_gltf(dir / "b.gltf");
  b.write_glb(dir / "c.glb");
  for (const char* name : {"a.gltf", "b.gltf", "c.glb"}) {
    const Scene s = load(dir / name);
    ASSERT_EQ(s.primitives.size(), 1u) << name;
    const ScenePrimitive& p = s.primitives[0];
    EXPECT_EQ(s.triangles, 2u);
    EXPECT_EQ(p.indices, (std::vector<std::uint32_t>{0, 3, 2, 0, 2, 1}));
    ASSERT_EQ(p.positions.size(), 4u);
    EXPECT_EQ(p.positions[1], glm::dvec3(1, 1, 0));
    EXPECT_EQ(p.uvs[2], glm::dvec2(1, 1));
    EXPECT_EQ(p.normals[0], glm::dvec3(0, 0, 1));
    EXPECT_TRUE(p.tangents.empty());
    EXPECT_EQ(p.node_name, "quad");
  }
}

TEST(Gltf, NodeTransformsComposeInDoublePrecision) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  // parent: translate 1e5 on x; child: rotate 90 degrees about z, scale 2 -> world = T * R * S.
  b.json["nodes"] = {{{"children", {1}}, {"translation", {1e5, 0, 0}}},
                     {{"mesh", 0}, {"rotation", {0, 0, std::sqrt(0.5), std::sqrt(0.5)}}, {"scale", {2, 2, 2}}}};
  b.write_glb(dir / "t.glb");
  const Scene s = load(dir / "t.glb");
  const glm::dvec4 p = s.primitives[0].world * glm::dvec4(1, 0, 0, 1);  // x -> rotated to +y, doubled
  EXPECT_NEAR(p.x, 1e5, 1e-9);
  EXPECT_NEAR(p.y, 2.0, 1e-12);
  EXPECT_NEAR(p.z, 0.0, 1e-12);
  b.json["nodes"] = {{{"mesh", 0}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 5, 6, 7, 1}}}};
  b.write_glb(dir / "m.glb");
  EXPECT_EQ(load(dir / "m.glb").primitives[0].world[3], glm::dvec4(5, 6, 7, 1));
}

TEST(Gltf, StripsAndFansFollowTheSpec) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.primitive().erase("indices");
  b.primitive()["mode"] = 5;  // strip over vertices 0 1 2 3
  b.write_glb(dir / "s.glb");
  EXPECT_EQ(load(dir / "s.glb").primitives[0].indices, (std::vector<std::uint32_t>{0, 1, 2, 1, 3, 2}));
  b.primitive()["mode"] = 6;  // fan
  b.write_glb(dir / "f.glb");
  EXPECT_EQ(load(dir / "f.glb").primitives[0].indices, (std::vector<std::uint32_t>{1, 2, 0, 2, 3, 0}));
  b.primitive()["mode"] = 1;  // lines: skipped with a note, and then there is nothing left
  b.write_glb(dir / "l.glb");
  expect_refused(dir / "l.glb", {"has no triangle mesh"});
}

TEST(Gltf, InterleavedStrideNormalizedUvsAndSparse) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  // UVs as normalized unsigned shorts, interleaved with padding (stride 8).
  const std::vector<std::uint16_t> uv = {0, 0, 7, 7, 65535, 0, 7, 7, 65535, 65535, 7, 7, 0, 65535, 7, 7};
  b.primitive()["attributes"]["TEXCOORD_0"] = b.add_accessor(b.add_view(uv, 8), 5123, 4, "VEC2", true);
  // POSITION with a sparse substitution of vertex 2.
  const std::vector<std::uint8_t> sparse_index = {2, 0, 0, 0};
  const std::vector<float> sparse_value = {3, 4, 5};
  const int si = b.add_view(sparse_index), sv = b.add_view(sparse_value);
  b.json["accessors"][0]["sparse"] = {{"count", 1},
                                      {"indices", {{"bufferView", si}, {"componentType", 5121}}},
                                      {"values", {{"bufferView", sv}}}};
  b.write_glb(dir / "x.glb");
  const Scene s = load(dir / "x.glb");
  const ScenePrimitive& p = s.primitives[0];
  EXPECT_EQ(p.uvs[1], glm::dvec2(1, 0));
  EXPECT_EQ(p.uvs[2], glm::dvec2(1, 1));
  EXPECT_EQ(p.positions[2], glm::dvec3(3, 4, 5));
  EXPECT_EQ(p.positions[1], glm::dvec3(1, 1, 0));
}

TEST(Gltf, IntegerPositionsNeedMeshQuantization) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  const std::vector<std::int16_t> p = {0, 100, 0, 0, 100, 100, 0, 0, 100, 0, 0, 0, 0, 0, 0, 0};
  b.primitive()["attributes"]["POSITION"] = b.add_accessor(b.add_view(p, 8), 5122, 4, "VEC3");
  b.write_glb(dir / "q.glb");
  expect_refused(dir / "q.glb", {"mesh 0 primitive 0", "POSITION", "KHR_mesh_quantization"});
  b.json["extensionsUsed"] = {"KHR_mesh_quantization"};
  b.json["extensionsRequired"] = {"KHR_mesh_quantization"};
  b.write_glb(dir / "q2.glb");
  EXPECT_EQ(load(dir / "q2.glb").primitives[0].positions[1], glm::dvec3(100, 100, 0));
}

TEST(Gltf, TangentsIgnoredWithoutNormals) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad(false);
  const std::vector<float> t = {1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1};
  b.primitive()["attributes"]["TANGENT"] = b.add_accessor(b.add_view(t), 5126, 4, "VEC4");
  b.write_glb(dir / "t.glb");
  const Scene s = load(dir / "t.glb");
  EXPECT_TRUE(s.primitives[0].normals.empty());
  EXPECT_TRUE(s.primitives[0].tangents.empty());
}

TEST(Gltf, NodeSubtreeAndUvSet) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.json["nodes"] = {{{"name", "root"}, {"children", {1, 2}}}, {{"name", "a"}, {"mesh", 0}}, {{"name", "b"}, {"mesh", 0}}};
  b.write_glb(dir / "n.glb");
  EXPECT_EQ(load(dir / "n.glb").primitives.size(), 2u);
  SceneOptions only_b;
  only_b.node = "b";
  const Scene s = load(dir / "n.glb", only_b);
  ASSERT_EQ(s.primitives.size(), 1u);
  EXPECT_EQ(s.primitives[0].node_name, "b");
  SceneOptions uv1;
  uv1.uv_set = 1;
  expect_refused(dir / "n.glb", {"mesh 0 primitive 0", "has no TEXCOORD_1", "--uv"}, uv1);
}

// --- The corpus of broken and hostile files ---------------------------------------------------------

TEST(GltfCorpus, TruncatedGlb) {
  TempDir dir;
  GltfBuilder::quad().write_glb(dir / "q.glb");
  const auto size = std::filesystem::file_size(dir / "q.glb");
  std::filesystem::resize_file(dir / "q.glb", size - 20);
  expect_refused(dir / "q.glb", {"truncated"});
  std::filesystem::resize_file(dir / "q.glb", 10);
  expect_refused(dir / "q.glb", {"truncated"});
}

TEST(GltfCorpus, BadJson) {
  TempDir dir;
  std::ofstream(dir / "bad.gltf") << "{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [";
  expect_refused(dir / "bad.gltf", {"not valid glTF JSON"});
  std::ofstream(dir / "empty.gltf") << "";
  expect_refused(dir / "empty.gltf", {"not valid glTF JSON"});
}

// 20000 nested arrays in extras (40 KB) once overflowed the stack in tinygltf's copy of them.
TEST(GltfCorpus, DeeplyNestedJsonIsRefusedBeforeParsing) {
  TempDir dir;
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  std::string text = test::read_file(dir / "quad.gltf");
  const std::size_t end = text.rfind('}');
  const std::string deep = ",\"extras\":" + std::string(20000, '[') + std::string(20000, ']');
  std::ofstream(dir / "deep.gltf") << text.substr(0, end) + deep + text.substr(end);
  expect_refused(dir / "deep.gltf", {"nests its JSON 20001 levels deep; at most 256"});
  // Brackets in strings are text; 200 levels is an odd asset, not a refused one.
  const std::string fine = ",\"extras\":{\"a\":\"" + std::string(1000, '[') + "\\\"\",\"b\":" +
                           std::string(200, '[') + std::string(200, ']') + "}";
  std::ofstream(dir / "fine.gltf") << text.substr(0, end) + fine + text.substr(end);
  EXPECT_EQ(load(dir / "fine.gltf").primitives.size(), 1u);
}

// Messages stay one printable, short line: a NUL in a URI is written \x00 (it cut the line short), a
// data: URI's payload is not copied into the message, an empty .glb says so.
TEST(GltfCorpus, MessagesArePrintableAndShort) {
  TempDir dir;
  GltfBuilder quad = GltfBuilder::quad();
  quad.write_gltf(dir / "quad.gltf");
  nlohmann::json j = nlohmann::json::parse(test::read_file(dir / "quad.gltf"));
  j["buffers"][0]["uri"] = std::string("ok\0.bin", 7);
  std::ofstream(dir / "nul.gltf") << j.dump();
  try {
    load_scene(dir / "nul.gltf", {});
    ADD_FAILURE() << "loaded";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().describe(), (dir / "nul.gltf").string() + ": buffer 0: URI \"ok\\x00.bin\" holds a NUL character");
  }
  j = nlohmann::json::parse(test::read_file(dir / "quad.gltf"));
  j["buffers"][0]["byteLength"] = 100000;  // more than its data: URI holds
  std::ofstream(dir / "long.gltf") << j.dump();
  expect_refused(dir / "long.gltf", {"base64,... ("});
  try {
    load_scene(dir / "long.gltf", {});
  } catch (const Failure& f) {
    EXPECT_LT(f.error().message.size(), 200u) << f.error().message;
  }
  std::ofstream(dir / "empty.glb") << "";
  expect_refused(dir / "empty.glb", {"is empty, not a .glb"});
}

// What tinygltf passes over (keeping a default where a value is malformed) is refused by name.
TEST(GltfCorpus, MalformedValuesTinygltfWouldDefaultAreRefused) {
  TempDir dir;
  GltfBuilder::quad().write_gltf(dir / "quad.gltf");
  const nlohmann::json good = nlohmann::json::parse(test::read_file(dir / "quad.gltf"));
  auto refused = [&](const std::string& file, auto&& change, std::initializer_list<std::string> parts) {
    nlohmann::json j = good;
    change(j);
    std::ofstream(dir / file) << j.dump();
    expect_refused(dir / file, parts);
  };
  refused("v1.gltf", [](nlohmann::json& j) { j["asset"]["version"] = "1.0"; }, {"is glTF 1.0; kiln reads glTF 2.0"});
  refused("draco.gltf", [](nlohmann::json& j) { j["extensionsRequired"] = {"KHR_draco_mesh_compression"}; },
          {"requires KHR_draco_mesh_compression, which kiln does not decode"});
  refused("offset.gltf", [](nlohmann::json& j) { j["accessors"][0]["byteOffset"] = -12; },
          {"accessor 0: byteOffset -12 is negative"});
  refused("length.gltf", [](nlohmann::json& j) { j["bufferViews"][1]["byteLength"] = -1; },
          {"bufferView 1: byteLength -1 is negative"});
  refused("matrix.gltf", [](nlohmann::json& j) { j["nodes"][0]["matrix"] = {1, 0, 0}; },
          {"node 0: matrix has 3 numbers, not 16"});
  refused("scale.gltf", [](nlohmann::json& j) { j["nodes"][0]["scale"] = 2; }, {"node 0: scale has no array, not 3"});
  EXPECT_EQ(load(dir / "quad.gltf").primitives.size(), 1u);
}

// A data: URI tinygltf cannot take is named by its start and length in the message (a scan: std::regex
// recursed once a character, and a 200,000-character payload overflowed the stack).
TEST(GltfCorpus, LongDataUriIsShortenedInTheMessage) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  nlohmann::json j = b.json;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "data:application/x-foo;base64," + std::string(200000, 'A')}}};
  std::ofstream(dir / "d.gltf") << j.dump();
  expect_refused(dir / "d.gltf", {"data:application/x-foo;base64,... (200000 characters)"});
}

TEST(GltfCorpus, OutOfRangeIndex) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  const std::vector<std::uint16_t> idx = {0, 3, 2, 0, 2, 7};
  b.primitive()["indices"] = b.add_accessor(b.add_view(idx), 5123, 6, "SCALAR");
  b.write_glb(dir / "i.glb");
  expect_refused(dir / "i.glb", {"mesh 0 primitive 0", "accessor 4 (indices) holds index 7", "4 vertices"});
}

TEST(GltfCorpus, NanAndInfinitePositions) {
  TempDir dir;
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    GltfBuilder b = GltfBuilder::quad();
    const std::vector<float> p = {0, 1, 0, 1, 1, 0, bad, 0, 0, 0, 0, 0};
    b.primitive()["attributes"]["POSITION"] = b.add_accessor(b.add_view(p), 5126, 4, "VEC3");
    b.write_glb(dir / "n.glb");
    expect_refused(dir / "n.glb", {"mesh 0 primitive 0", "(POSITION)", std::isnan(bad) ? "NaN" : "infinite",
                                   "element 2"});
  }
}

TEST(GltfCorpus, MissingUvsAndPositions) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.primitive()["attributes"].erase("TEXCOORD_0");
  b.write_glb(dir / "u.glb");
  expect_refused(dir / "u.glb", {"mesh 0 primitive 0", "has no TEXCOORD_0"});
  b = GltfBuilder::quad();
  b.primitive()["attributes"].erase("POSITION");
  b.write_glb(dir / "p.glb");
  expect_refused(dir / "p.glb", {"mesh 0 primitive 0", "has no POSITION"});
}

TEST(GltfCorpus, AccessorPastTheEndOfItsBuffer) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.json["accessors"][0]["count"] = 400;  // POSITION
  b.write_glb(dir / "a.glb");
  expect_refused(dir / "a.glb", {"mesh 0 primitive 0", "accessor 0 (POSITION) reads past the end", "buffer 0"});
  b = GltfBuilder::quad();
  b.json["bufferViews"][0]["byteLength"] = 1 << 20;
  b.write_glb(dir / "v.glb");
  expect_refused(dir / "v.glb", {"reads past the end of buffer 0"});
  b = GltfBuilder::quad();
  b.json["accessors"][1]["byteOffset"] = 1000000;  // TEXCOORD_0
  b.write_glb(dir / "o.glb");
  expect_refused(dir / "o.glb", {"accessor 1 (TEXCOORD_0) reads past the end"});
}

TEST(GltfCorpus, WrongTypesAndMissingObjects) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.json["accessors"][0]["type"] = "VEC2";
  b.write_glb(dir / "t.glb");
  expect_refused(dir / "t.glb", {"accessor 0 (POSITION) has the wrong type"});
  b = GltfBuilder::quad();
  b.primitive()["attributes"]["NORMAL"] = 99;
  b.write_glb(dir / "m.glb");
  expect_refused(dir / "m.glb", {"NORMAL names accessor 99"});
  b = GltfBuilder::quad();
  b.json["accessors"][0]["bufferView"] = 42;
  b.write_glb(dir / "bv.glb");
  expect_refused(dir / "bv.glb", {"buffer view 42"});
  b = GltfBuilder::quad();
  b.json["bufferViews"][0]["byteStride"] = 6;
  b.write_glb(dir / "s.glb");
  expect_refused(dir / "s.glb", {"byteStride", "6"});
  // A material past the list (found by mutation fuzzing: --mesh-out wrote the normal map into it).
  b = GltfBuilder::quad();
  b.primitive()["material"] = 0;
  b.write_glb(dir / "mat.glb");
  expect_refused(dir / "mat.glb", {"mesh 0 primitive 0", "names material 0, which does not exist (0 materials)"});
  b.json["materials"] = {{{"name", "one"}}};
  b.write_glb(dir / "mat1.glb");
  EXPECT_EQ(load(dir / "mat1.glb").primitives.size(), 1u);
  // An attribute kiln does not bake from (COLOR_0) or a morph target, shorter than POSITION: a bake that
  // only reads the mesh ignores it; --mesh-out copies it, so it is checked then.
  SceneOptions all;
  all.check_all_attributes = true;
  for (bool target : {false, true}) {
    b = GltfBuilder::quad();
    const std::vector<float> colour = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const int a = b.add_accessor(b.add_view(colour), 5126, 3, "VEC3");
    if (target) {
      b.primitive()["targets"] = {{{"POSITION", a}}};
    } else {
      b.primitive()["attributes"]["COLOR_0"] = a;
    }
    b.write_glb(dir / "c.glb");
    EXPECT_EQ(load(dir / "c.glb").primitives.size(), 1u);
    expect_refused(dir / "c.glb",
                   {"mesh 0 primitive 0", "accessor 4 (" + std::string(target ? "target 0 POSITION" : "COLOR_0") +
                                              ") has 3 elements, POSITION 4"},
                   all);
  }
  b.primitive()["targets"] = {{{"POSITION", 77}}};
  b.write_glb(dir / "c.glb");
  expect_refused(dir / "c.glb", {"target 0 POSITION names accessor 77, which does not exist"}, all);
}

TEST(GltfCorpus, NodeCycle) {
  TempDir dir;
  GltfBuilder b = GltfBuilder::quad();
  b.json["nodes"] = {{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}};
  b.write_glb(dir / "c.glb");
  expect_refused(dir / "c.glb", {"cycle"});
}

TEST(GltfCorpus, UrisThatEscapeOrHaveSchemesAreRefusedBeforeAnyRead) {
  TempDir dir;
  std::filesystem::create_directories(dir / "asset");
  GltfBuilder b = GltfBuilder::quad();
  b.write_gltf(dir / "secret.gltf", "secret.bin");  // a file outside the asset's folder
  struct Case {
    std::string uri, phrase;
  };
  for (const Case& c : {Case{"../secret.bin", "escapes the asset's folder"},
                        Case{"%2e%2e/secret.bin", "escapes the asset's folder"},
                        Case{"sub/../../secret.bin", "escapes the asset's folder"},
                        Case{"/etc/passwd", "absolute path"},
                        Case{"file:///etc/passwd", "scheme file:"},
                        Case{"https://example.com/a.bin", "scheme https:"}}) {
    nlohmann::json j = b.json;
    j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", c.uri}}};
    std::ofstream(dir / "asset" / "e.gltf") << j.dump();
    expect_refused(dir / "asset" / "e.gltf", {"buffer 0", c.phrase});
  }
  // Images too, even though kiln never decodes them.
  nlohmann::json j = b.json;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "data:application/octet-stream;base64," + test::base64(b.bin)}}};
  j["images"] = {{{"uri", "../../x.png"}}};
  std::ofstream(dir / "asset" / "i.gltf") << j.dump();
  expect_refused(dir / "asset" / "i.gltf", {"image 0", "escapes"});
}

TEST(GltfCorpus, SymlinkOutOfTheFolderIsRefused) {
  TempDir dir;
  std::filesystem::create_directories(dir / "asset");
  GltfBuilder b = GltfBuilder::quad();
  b.write_gltf(dir / "outside.gltf", "outside.bin");
  std::filesystem::create_symlink(dir / "outside.bin", dir / "asset" / "inside.bin");
  nlohmann::json j = b.json;
  j["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "inside.bin"}}};
  std::ofstream(dir / "asset" / "l.gltf") << j.dump();
  expect_refused(dir / "asset" / "l.gltf", {"outside the asset's folder"});
}

TEST(GltfCorpus, MissingFileAndFolder) {
  TempDir dir;
  expect_refused(dir / "none.glb", {"does not exist"});
  expect_refused(dir.path(), {"not a regular file"});
}

TEST(GltfCorpus, CheckUriRules) {
  EXPECT_EQ(check_uri("data:application/octet-stream;base64,AAAA"), "");
  EXPECT_EQ(check_uri("buffers/mesh.bin"), "");
  EXPECT_EQ(check_uri("a%20b.bin"), "");
  EXPECT_EQ(check_uri("sub/../mesh.bin"), "");
  EXPECT_NE(check_uri(""), "");
  EXPECT_NE(check_uri(".."), "");
  EXPECT_NE(check_uri("C:/x.bin"), "");
  EXPECT_NE(check_uri("\\\\server\\x.bin"), "");
}

}  // namespace
}  // namespace kiln
