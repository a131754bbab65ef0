// --mesh-out: the asset written back with TANGENT (and flat NORMAL) added, triangle and corner order
// kept, everything else passed through, and accepted by the Khronos glTF-Validator.
#include <gtest/gtest.h>

#include <cstdlib>

#include "gltf_builder.h"
#include "gltf_scene.h"
#include "mesh_frames.h"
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
  const std::string command = "node " + std::string(KILN_SOURCE_DIR) + "/tests/tools/validate_gltf.cjs " + modules +
                              " " + file.string() + " > " + log + " 2>&1";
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

}  // namespace
}  // namespace kiln
