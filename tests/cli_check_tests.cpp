// cli: `kiln check` passes kiln's own bake of a height map on a mesh and fails each common mistake (green
// flipped, X/Y swapped, unorm read as signed, the wrong bitangent, the wrong height scale, the height
// inverted) with exit code 7; its report and heatmap; and `kiln preview` writes its pictures.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gltf_builder.h"
#include "mesh_shapes.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

constexpr int kOk = 0, kUsage = 2, kInput = 3, kCheckFailed = 7;

// A scene's first primitive as a .glb (positions, normals, UVs, indices).
void write_glb(const kiln::Scene& scene, const fs::path& path) {
  const kiln::ScenePrimitive& p = scene.primitives[0];
  std::vector<float> pos, nrm, uv;
  for (std::size_t i = 0; i < p.positions.size(); ++i) {
    for (int c = 0; c < 3; ++c) pos.push_back(float(p.positions[i][c])), nrm.push_back(float(p.normals[i][c]));
    uv.push_back(float(p.uvs[i].x)), uv.push_back(float(p.uvs[i].y));
  }
  GltfBuilder b;
  const std::size_t n = p.positions.size();
  nlohmann::json attributes = {{"POSITION", b.add_accessor(b.add_view(pos), 5126, n, "VEC3")},
                               {"NORMAL", b.add_accessor(b.add_view(nrm), 5126, n, "VEC3")},
                               {"TEXCOORD_0", b.add_accessor(b.add_view(uv), 5126, n, "VEC2")}};
  // glTF positions need min/max.
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], pos[i * 3 + c]), hi[c] = std::max(hi[c], pos[i * 3 + c]);
  b.json["accessors"][0]["min"] = {lo[0], lo[1], lo[2]};
  b.json["accessors"][0]["max"] = {hi[0], hi[1], hi[2]};
  const int indices = b.add_accessor(b.add_view(p.indices), 5125, p.indices.size(), "SCALAR");
  b.json["meshes"] = {{{"primitives", {{{"attributes", attributes}, {"indices", indices}}}}}};
  b.json["nodes"] = {{{"mesh", 0}, {"name", "shape"}}};
  b.json["scenes"] = {{{"nodes", {0}}}};
  b.json["scene"] = 0;
  b.write_glb(path);
}

// The bakes shared by the tests: the analytic `sines` height sampled at 128^2 (float EXR) on a
// 528-triangle UV sphere, height scale 0.1 (slopes up to ~12 degrees; the displacement 10 % of the radius,
// small enough for the rendered views to agree), and on a 24-triangle sphere (uv_sphere(6, 3)) at scale
// 0.3 with the pixel bitangent, where the two bitangents differ by degrees (on the fine one by 0.002).
class Check : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    write_glb(uv_sphere(24, 12), mesh());
    write_glb(uv_sphere(6, 3), coarse());
    ASSERT_EQ(run_kiln({"analytic", "sines", "--size", "128", "-o", height().string()}).exit_code, kOk);
    CommandResult r = run_kiln({"bake", "--mesh", mesh().string(), "--height", height().string(), "--height-scale", "0.1",
                                "--normal-ts", map().string()});
    ASSERT_EQ(r.exit_code, kOk) << r.err;
    r = run_kiln({"bake", "--mesh", coarse().string(), "--height", height().string(), "--height-scale", "0.3",
                  "--bitangent", "pixel", "--normal-ts", coarse_map().string()});
    ASSERT_EQ(r.exit_code, kOk) << r.err;
  }
  static void TearDownTestSuite() { delete dir_; }

  static fs::path mesh() { return *dir_ / "sphere.glb"; }
  static fs::path height() { return *dir_ / "h.exr"; }
  static fs::path map() { return *dir_ / "n.exr"; }
  static fs::path coarse() { return *dir_ / "coarse.glb"; }
  static fs::path coarse_map() { return *dir_ / "coarse_pixel.exr"; }

  // kiln check on `normal` with extra options; views off unless asked (the per-texel measure decides).
  static CommandResult check(const fs::path& normal, std::vector<std::string> extra = {}, bool views = false,
                             const fs::path& on = mesh()) {
    std::vector<std::string> args = {"check", "--mesh", on.string(), "--normal-ts", normal.string(), "--height",
                                     height().string()};
    if (!views) args.insert(args.end(), {"--views", "0"});
    args.insert(args.end(), extra.begin(), extra.end());
    return run_kiln(args);
  }

  // The bake's map with `edit` applied to each texel's (r, g, b), written without kiln's attributes.
  template <class F>
  static fs::path corrupted(const std::string& name, F edit) {
    Image image = read_image(map());
    for (std::size_t t = 0; t < image.texels.size(); t += std::size_t(image.channels)) edit(&image.texels[t]);
    const fs::path out = *dir_ / name;
    write_exr(out, image);
    return out;
  }

  static TempDir* dir_;
};
TempDir* Check::dir_ = nullptr;

void expect_fails(const CommandResult& r) {
  EXPECT_EQ(r.exit_code, kCheckFailed) << r.out << r.err;
  EXPECT_NE(r.out.find("FAIL"), std::string::npos) << r.out;
}

TEST_F(Check, PassesKilnsOwnBakesWithTheirRecordedSettings) {
  const fs::path report = *dir_ / "check.json";
  const CommandResult r = check(map(), {"--report", report.string()}, true);
  ASSERT_EQ(r.exit_code, kOk) << r.out << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_file(report));
  EXPECT_EQ(j["pass"], true);
  EXPECT_NEAR(j["height_scale"].get<double>(), 0.1, 1e-7);  // from kiln:heightScale (a float)
  EXPECT_GT(j["texels"]["count"].get<int>(), 128 * 128 * 9 / 10);
  EXPECT_LT(j["texels"]["mean_deg"].get<double>(), 0.5);
  ASSERT_EQ(j["views"].size(), 4u);
  EXPECT_GT(j["views"][0]["pixels"].get<int>(), 1000);
  EXPECT_LT(j["views_mean_abs"].get<double>(), j["thresholds"]["max_view_diff"].get<double>());
  EXPECT_TRUE(j["validation_messages"].empty());
  const CommandResult pixel = check(coarse_map(), {}, false, coarse());  // kiln:bitangent pixel
  EXPECT_EQ(pixel.exit_code, kOk) << pixel.out << pixel.err;
}

TEST_F(Check, ASupersampledMapMeetsASupersampledTruth) {
  // The bundled rock's height is rough: there a 4-sample bake's texel (the mean over its footprint) differs
  // from the normal at its centre by degrees. The truth follows the map's kiln:samples, so kiln's bake
  // passes; forced to one sample, the antialiasing alone fails it.
  const fs::path source = KILN_SOURCE_DIR;
  const fs::path rock = source / "samples/rock.glb", rock_h = source / "samples/rock_h.png";
  const fs::path rock_n = *dir_ / "rock_n.png", report = *dir_ / "rock_check.json";
  CommandResult r = run_kiln({"bake", "--mesh", rock.string(), "--height", rock_h.string(), "--height-scale", "0.02",
                              "--samples", "4", "--filter", "central6", "--normal-ts", rock_n.string()});
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  auto rock_check = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"check", "--mesh", rock.string(), "--normal-ts", rock_n.string(), "--height",
                                     rock_h.string(), "--views", "0", "--report", report.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    CommandResult c = run_kiln(args);
    return std::make_pair(c, nlohmann::json::parse(read_file(report)));
  };
  const auto [pass, figures] = rock_check({});
  EXPECT_EQ(pass.exit_code, kOk) << pass.out << pass.err;
  EXPECT_EQ(figures["samples"], 4);  // the PNG's kiln:samples text
  EXPECT_NEAR(figures["height_scale"].get<double>(), 0.02, 1e-7);
  const double p99 = figures["texels"]["p99_deg"].get<double>();
  EXPECT_LT(p99, 2.0);
  const auto [point, point_figures] = rock_check({"--samples", "1"});
  EXPECT_EQ(point.exit_code, kCheckFailed) << point.out;
  EXPECT_EQ(point_figures["samples"], 1);
  EXPECT_GT(point_figures["texels"]["p99_deg"].get<double>(), 3 * p99);
  // Its texels in a file without kiln's attributes: one sample assumed, and the failure says what to pass.
  const fs::path bare = *dir_ / "rock_bare.exr";
  write_exr(bare, read_image(rock_n));
  CommandResult bare_check = run_kiln({"check", "--mesh", rock.string(), "--normal-ts", bare.string(), "--height",
                                       rock_h.string(), "--height-scale", "0.02", "--views", "0"});
  EXPECT_EQ(bare_check.exit_code, kCheckFailed) << bare_check.out;
  EXPECT_NE(bare_check.out.find("if it was baked with --samples N, pass --samples N"), std::string::npos) << bare_check.out;
  bare_check = run_kiln({"check", "--mesh", rock.string(), "--normal-ts", bare.string(), "--height", rock_h.string(),
                         "--height-scale", "0.02", "--views", "0", "--samples", "4"});
  EXPECT_EQ(bare_check.exit_code, kOk) << bare_check.out;
  // The default filter on this height: the failure names the filter.
  r = run_kiln({"bake", "--force", "--mesh", rock.string(), "--height", rock_h.string(), "--height-scale", "0.02",
                "--samples", "4", "--normal-ts", rock_n.string()});
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const auto [central, central_figures] = rock_check({});
  EXPECT_EQ(central.exit_code, kCheckFailed) << central.out;
  EXPECT_NE(central.out.find("--filter central,"), std::string::npos) << central.out;
}

TEST_F(Check, FailsAFlippedGreenChannel) {
  expect_fails(check(corrupted("green.exr", [](float* t) { t[1] = 1.0f - t[1]; }), {"--height-scale", "0.1"}));
}

TEST_F(Check, FailsSwappedXAndY) {
  expect_fails(check(corrupted("swap.exr", [](float* t) { std::swap(t[0], t[1]); }), {"--height-scale", "0.1"}));
}

TEST_F(Check, FailsAUnormMapReadAsSigned) {
  expect_fails(check(map(), {"--encoding", "signed"}));
}

TEST_F(Check, FailsTheWrongBitangent) {
  expect_fails(check(coarse_map(), {"--bitangent", "vertex"}, false, coarse()));
}

TEST_F(Check, FailsTheWrongHeightScale) {
  expect_fails(check(map(), {"--height-scale", "0.05"}));
  expect_fails(check(map(), {"--height-scale", "0.2"}));
}

// Object- and world-space maps: checked against the truth in their space, previewed through the normal
// matrix (the sphere's node has none: both equal the tangent-space map's picture), refused under another
// space's option with the right one named.
TEST_F(Check, ObjectAndWorldSpaceMapsAreCheckedAndPreviewed) {
  const fs::path os = *dir_ / "n_os.exr", ws = *dir_ / "n_ws.exr";
  ASSERT_EQ(run_kiln({"bake", "--mesh", mesh().string(), "--height", height().string(), "--height-scale", "0.1",
                      "--normal-os", os.string(), "--normal-ws", ws.string(), "--quiet"})
                .exit_code,
            kOk);
  for (const auto& [option, file] : {std::pair{"--normal-os", os}, std::pair{"--normal-ws", ws}}) {
    const CommandResult r = run_kiln({"check", "--mesh", mesh().string(), option, file.string(), "--height",
                                      height().string(), "--views", "2", "--view-size", "96"});
    EXPECT_EQ(r.exit_code, kOk) << option << "\n" << r.out << r.err;
  }
  CommandResult wrong = check(os);  // as --normal-ts
  EXPECT_EQ(wrong.exit_code, kInput) << wrong.out << wrong.err;
  EXPECT_NE(wrong.err.find("is an object-space map (kiln:space), not a tangent-space one; pass it as --normal-os"),
            std::string::npos)
      << wrong.err;
  const fs::path ts_png = *dir_ / "pv_ts.exr", os_png = *dir_ / "pv_os.exr";
  ASSERT_EQ(run_kiln({"preview", "--mesh", mesh().string(), "--normal-ts", map().string(), "--mode", "normals", "--size",
                      "64x64", "-o", ts_png.string()})
                .exit_code,
            kOk);
  ASSERT_EQ(run_kiln({"preview", "--mesh", mesh().string(), "--normal-os", os.string(), "--mode", "normals", "--size",
                      "64x64", "-o", os_png.string()})
                .exit_code,
            kOk);
  const Image a = read_image(ts_png), b = read_image(os_png);
  double worst = 0;
  for (std::size_t k = 0; k < a.texels.size(); ++k) worst = std::max(worst, double(std::fabs(a.texels[k] - b.texels[k])));
  EXPECT_LT(worst, 0.02);  // the frame interpolated per pixel against the vector as baked per texel
  EXPECT_GT(worst, 0.0);   // not the same map read twice
  const CommandResult parallax = run_kiln({"preview", "--mesh", mesh().string(), "--normal-os", os.string(), "--height",
                                           height().string(), "--mode", "parallax", "-o", os_png.string()});
  EXPECT_EQ(parallax.exit_code, kUsage) << parallax.err;
}

// A map baked on the unit quad (or for another mesh) fails, and the failure says why.
TEST_F(Check, NamesAMapBakedWithoutTheMesh) {
  const fs::path quad = *dir_ / "quad_n.exr";
  ASSERT_EQ(run_kiln({"bake", "--height", height().string(), "--height-scale", "0.1", "--normal-ts", quad.string(), "--quiet"})
                .exit_code,
            kOk);
  CommandResult r = check(quad);
  expect_fails(r);
  EXPECT_NE(r.out.find("the map was baked on the unit quad (its kiln:inputs names no mesh), not on sphere.glb"),
            std::string::npos)
      << r.out;
  r = check(coarse_map(), {"--height-scale", "0.3"});
  expect_fails(r);
  EXPECT_NE(r.out.find("the map was baked for another mesh (kiln:inputs \"mesh=coarse.glb"), std::string::npos) << r.out;
  EXPECT_EQ(check(map()).out.find("baked"), std::string::npos);  // the right mesh: no such line
}

TEST_F(Check, FailsAnInvertedHeight) {
  expect_fails(check(map(), {"--invert-height"}));
}

TEST_F(Check, ViewsAloneCatchAFlippedGreenChannel) {
  // With the per-texel thresholds out of the way, the rendered views decide.
  const fs::path green = corrupted("green_views.exr", [](float* t) { t[1] = 1.0f - t[1]; });
  const CommandResult r = check(green, {"--height-scale", "0.1", "--max-mean-deg", "180", "--max-p99-deg", "180"}, true);
  EXPECT_EQ(r.exit_code, kCheckFailed) << r.out << r.err;
  EXPECT_NE(r.out.find("--max-view-diff"), std::string::npos) << r.out;
}

TEST_F(Check, HeatmapShowsTheAngle) {
  const fs::path heat = *dir_ / "heat.png";
  const fs::path green = corrupted("green_heat.exr", [](float* t) { t[1] = 1.0f - t[1]; });
  ASSERT_EQ(check(green, {"--height-scale", "0.1", "--heatmap", heat.string()}).exit_code, kCheckFailed);
  const Image bad = read_image(heat);
  const fs::path heat_ok = *dir_ / "heat_ok.png";
  ASSERT_EQ(check(map(), {"--heatmap", heat_ok.string()}).exit_code, kOk);
  const Image good = read_image(heat_ok);
  ASSERT_EQ(bad.width, 128);
  ASSERT_EQ(good.width, 128);
  double sum_bad = 0, sum_good = 0;
  for (int j = 0; j < 128; ++j)
    for (int i = 0; i < 128; ++i) sum_bad += bad.at(i, j, 0), sum_good += good.at(i, j, 0);
  EXPECT_GT(sum_bad, 4 * sum_good);
}

TEST_F(Check, RefusesAMissingHeight) {
  const CommandResult r = run_kiln({"check", "--mesh", mesh().string(), "--normal-ts", map().string()});
  EXPECT_EQ(r.exit_code, kUsage) << r.err;
}

TEST_F(Check, PreviewWritesEachMode) {
  for (const char* mode : {"lit", "normals", "displaced", "parallax"}) {
    const fs::path out = *dir_ / (std::string(mode) + ".png");
    const CommandResult r = run_kiln({"preview", "--mesh", mesh().string(), "--normal-ts", map().string(), "--height",
                                      height().string(), "--mode", mode, "--size", "96x64", "-o", out.string()});
    ASSERT_EQ(r.exit_code, kOk) << r.err;
    const Image image = read_image(out);
    EXPECT_EQ(image.width, 96);
    EXPECT_EQ(image.height, 64);
    EXPECT_EQ(image.channels, 4);
    EXPECT_EQ(image.at(0, 0, 3), 0.0f) << "background";
    EXPECT_EQ(image.at(48, 32, 3), 1.0f) << "the sphere fills the centre";
  }
  const fs::path exr = *dir_ / "lit.exr";
  ASSERT_EQ(run_kiln({"preview", "--mesh", mesh().string(), "--normal-ts", map().string(), "--size", "32x32", "-o",
                      exr.string()})
                .exit_code,
            kOk);
  EXPECT_EQ(read_image(exr).channels, 4);
  const CommandResult bad = run_kiln({"preview", "--mesh", mesh().string(), "--mode", "displaced", "-o", exr.string()});
  EXPECT_EQ(bad.exit_code, kUsage) << bad.err;
  // The orbit's pitch is within [-89, 89]: beyond it the picture would be the clamped one.
  const CommandResult steep = run_kiln({"preview", "--mesh", mesh().string(), "--normal-ts", map().string(), "--camera",
                                        "0,95,0", "-o", exr.string()});
  EXPECT_EQ(steep.exit_code, kUsage) << steep.err;
  EXPECT_NE(steep.err.find("pitch within [-89, 89]"), std::string::npos) << steep.err;
  // A solid texture is named as what it is, not as a normal map of another space.
  const fs::path solid = *dir_ / "solid.exr";
  ASSERT_EQ(run_kiln({"bake", "--mesh", mesh().string(), "--solid", solid.string(), "--size", "16", "--quiet"}).exit_code, kOk);
  const CommandResult wrong = run_kiln({"preview", "--mesh", mesh().string(), "--normal-ts", solid.string(), "-o", exr.string()});
  EXPECT_EQ(wrong.exit_code, kInput) << wrong.err;
  EXPECT_NE(wrong.err.find("is a kiln solid file (kiln:map), not a normal map"), std::string::npos) << wrong.err;
}

// --base-color: an 8-bit PNG is decoded from sRGB, a float EXR read as linear, so the same colour either
// way gives the same picture; a --solid bake (one Y channel) previews as grey; a missing file is refused.
TEST_F(Check, PreviewWithABaseColour) {
  const fs::path png = *dir_ / "colour.png", exr = *dir_ / "colour.exr", solid = *dir_ / "marble.exr";
  Image c8;
  c8.width = c8.height = 4, c8.channels = 3;
  for (int t = 0; t < 16; ++t) c8.texels.insert(c8.texels.end(), {128.0f / 255, 64.0f / 255, 1.0f});
  write_png(png, c8, 8);
  Image linear = c8;
  for (float& v : linear.texels) {
    const double e = v;
    v = float(e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4));
  }
  write_exr(exr, linear);
  ASSERT_EQ(run_kiln({"bake", "--mesh", mesh().string(), "--solid", solid.string(), "--pattern", "marble", "--size", "64"})
                .exit_code,
            kOk);
  auto preview = [&](const std::vector<std::string>& extra, const fs::path& out) {
    std::vector<std::string> args = {"preview", "--mesh", mesh().string(), "--normal-ts", map().string(), "--size",
                                     "48x48", "-o", out.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return run_kiln(args);
  };
  const fs::path a = *dir_ / "base_png.exr", b = *dir_ / "base_exr.exr", plain = *dir_ / "base_none.exr",
                 grey = *dir_ / "base_solid.exr";
  ASSERT_EQ(preview({"--base-color", png.string()}, a).exit_code, kOk);
  ASSERT_EQ(preview({"--base-color", exr.string()}, b).exit_code, kOk);
  ASSERT_EQ(preview({}, plain).exit_code, kOk);
  CommandResult r = preview({"--base-color", solid.string()}, grey);
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const Image ia = read_image(a), ib = read_image(b), in = read_image(plain), ig = read_image(grey);
  double worst = 0;
  for (std::size_t k = 0; k < ia.texels.size(); ++k) worst = std::max(worst, double(std::fabs(ia.texels[k] - ib.texels[k])));
  EXPECT_LT(worst, 1e-4) << "sRGB PNG and linear EXR of the same colour";
  // The centre pixel: blue channel (colour 1) as without a colour, red and green darker.
  EXPECT_NEAR(ia.at(24, 24, 2), in.at(24, 24, 2), 1e-4);
  EXPECT_LT(ia.at(24, 24, 0), in.at(24, 24, 0) - 0.05f);
  EXPECT_LT(ia.at(24, 24, 1), ia.at(24, 24, 0));
  EXPECT_EQ(ig.at(24, 24, 0), ig.at(24, 24, 1)) << "one grey channel";
  EXPECT_EQ(ig.at(24, 24, 1), ig.at(24, 24, 2));
  r = preview({"--base-color", (*dir_ / "missing.png").string()}, *dir_ / "m.exr");
  EXPECT_EQ(r.exit_code, kInput) << r.err;
  EXPECT_NE(r.err.find("missing.png"), std::string::npos) << r.err;
}

// --camera gltf[:N]: the file's perspective cameras. Camera 0 sits where the orbit camera 0,0,3 does
// (on the quad's axis, 3 units out, 40 degrees vertical field of view), so the two pictures agree;
// camera 1 is the same node turned to look away (nothing drawn); a third does not exist.
TEST_F(Check, PreviewFromACameraOfTheFile) {
  kiln::test::GltfBuilder b = kiln::test::GltfBuilder::quad();
  const double fov = 40.0 * 3.14159265358979323846 / 180.0;
  b.json["cameras"] = {{{"type", "perspective"}, {"name", "front"}, {"perspective", {{"yfov", fov}, {"znear", 0.1}}}},
                       {{"type", "perspective"}, {"perspective", {{"yfov", fov}, {"znear", 0.1}, {"zfar", 100.0}}}}};
  b.json["nodes"].push_back({{"camera", 0}, {"translation", {0.5, 0.5, 3.0}}});
  b.json["nodes"].push_back({{"camera", 1}, {"translation", {0.5, 0.5, 3.0}}, {"rotation", {0.0, 1.0, 0.0, 0.0}}});
  b.json["scenes"][0]["nodes"] = {0, 1, 2};
  const fs::path quad = *dir_ / "quad_camera.gltf", plain = *dir_ / "quad_plain.gltf", map = *dir_ / "quad_n.exr";
  b.write_gltf(quad);
  kiln::test::GltfBuilder::quad().write_gltf(plain);
  ASSERT_EQ(run_kiln({"bake", "--mesh", quad.string(), "--height", "analytic:sines", "--size", "32", "--normal-ts",
                      map.string()})
                .exit_code,
            kOk);
  auto preview = [&](const fs::path& mesh, const std::string& camera, const fs::path& out) {
    return run_kiln({"preview", "--mesh", mesh.string(), "--normal-ts", map.string(), "--camera", camera, "--light",
                     "0.3,0.5,1", "--size", "63x63", "-o", out.string()});
  };
  const fs::path from_file = *dir_ / "camera_gltf.exr", orbit = *dir_ / "camera_orbit.exr", away = *dir_ / "away.exr";
  CommandResult r = preview(quad, "gltf", from_file);
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  ASSERT_EQ(preview(quad, "0,0,3", orbit).exit_code, kOk);
  const Image a = read_image(from_file), o = read_image(orbit);
  ASSERT_EQ(a.texels.size(), o.texels.size());
  double worst = 0;
  int covered = 0;
  for (std::size_t k = 0; k < a.texels.size(); ++k) worst = std::max(worst, double(std::fabs(a.texels[k] - o.texels[k])));
  for (int j = 0; j < 63; ++j)
    for (int i = 0; i < 63; ++i) covered += a.at(i, j, 3) > 0.5f;
  EXPECT_LT(worst, 1e-3) << "the file's camera 0 is the orbit camera 0,0,3";
  // The quad (side 1, 3 units away, 40 degrees) spans 1 / (6 tan 20 deg) = 0.458 of the side: ~29^2 pixels.
  EXPECT_NEAR(covered, 835, 80) << "the quad fills the middle of the picture";
  EXPECT_EQ(a.at(31, 31, 3), 1.0f);
  // gltf:1 looks away from the quad: nothing is drawn.
  ASSERT_EQ(preview(quad, "gltf:1", away).exit_code, kOk);
  const Image none = read_image(away);
  float alpha = 0;
  for (int j = 0; j < 63; ++j)
    for (int i = 0; i < 63; ++i) alpha = std::max(alpha, none.at(i, j, 3));
  EXPECT_EQ(alpha, 0.0f);
  r = preview(quad, "gltf:2", *dir_ / "x.exr");
  EXPECT_EQ(r.exit_code, kUsage) << r.err;
  EXPECT_NE(r.err.find("2 perspective camera(s)"), std::string::npos) << r.err;
  r = preview(plain, "gltf", *dir_ / "y.exr");
  EXPECT_EQ(r.exit_code, kInput) << r.err;
  EXPECT_NE(r.err.find("has no perspective camera"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(*dir_ / "x.exr") || fs::exists(*dir_ / "y.exr"));
  r = preview(quad, "gltf:x", *dir_ / "z.exr");
  EXPECT_EQ(r.exit_code, kUsage) << r.err;
}

}  // namespace
