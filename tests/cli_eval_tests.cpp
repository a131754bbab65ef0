// cli: `kiln analytic` and `kiln eval` (docs/cli.md): the files they write, the figures they print, and
// one-line errors naming the file, with their exit codes, leaving nothing behind.
#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "analytic.h"
#include "gltf_builder.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

constexpr int kOk = 0, kUsage = 2, kInput = 3, kOutput = 5;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

void expect_error(const CommandResult& r, int code, const std::string& named, std::initializer_list<std::string> phrases) {
  EXPECT_EQ(r.exit_code, code) << "stdout: " << r.out << "\nstderr: " << r.err;
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
  EXPECT_TRUE(contains(r.err, named)) << "expected " << named << " in: " << r.err;
  bool any = phrases.size() == 0;
  for (const std::string& p : phrases) any = any || contains(r.err, p);
  EXPECT_TRUE(any) << r.err;
}

// The unit quad's exact tangent-space map, n' = normalize(-h_u, +h_v, 1) (docs/conventions.md).
Image exact_quad_map(kiln::AnalyticField field, double scale, int width, int height) {
  Image image{width, height, 3, {}};
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i) {
      const kiln::HeightSample h = kiln::evaluate_analytic(field, (i + 0.5) / width, (j + 0.5) / height);
      const glm::dvec3 n = glm::normalize(glm::dvec3(-scale * h.h_u, scale * h.h_v, 1));
      for (int c = 0; c < 3; ++c) image.texels.push_back(float(0.5 * n[c] + 0.5));
    }
  return image;
}

TEST(CliAnalytic, ExrHoldsTheFieldAtTexelCentres) {
  TempDir tmp;
  const CommandResult r = run_kiln({"analytic", "bumps", "--size", "40x30", "-o", (tmp / "h.exr").string()});
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const Image image = read_image(tmp / "h.exr");
  ASSERT_EQ(image.width, 40);
  ASSERT_EQ(image.height, 30);
  ASSERT_EQ(image.channels, 1);
  for (int j = 0; j < 30; j += 7)
    for (int i = 0; i < 40; i += 3)
      EXPECT_EQ(image.at(i, j, 0), float(kiln::evaluate_analytic(kiln::AnalyticField::bumps, (i + 0.5) / 40,
                                                                 (j + 0.5) / 30).h));
  EXPECT_EQ(tmp.entries(), std::vector<std::string>{"h.exr"});
}

TEST(CliAnalytic, PngHolds16BitRoundedHeights) {
  TempDir tmp;
  const CommandResult r = run_kiln({"analytic", "sines-hf", "--size", "64", "-o", (tmp / "h.png").string()});
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const Image image = read_image(tmp / "h.png");
  ASSERT_EQ(image.width, 64);
  ASSERT_EQ(image.height, 64);
  for (int j = 0; j < 64; j += 5)
    for (int i = 0; i < 64; i += 3) {
      const double h = kiln::evaluate_analytic(kiln::AnalyticField::sines_hf, (i + 0.5) / 64, (j + 0.5) / 64).h;
      EXPECT_NEAR(image.at(i, j, 0), std::round(std::clamp(h, 0.0, 1.0) * 65535) / 65535, 1e-7);
    }
  EXPECT_EQ(tmp.entries(), std::vector<std::string>{"h.png"});  // no temporary left
}

TEST(CliAnalytic, Errors) {
  TempDir tmp;
  expect_error(run_kiln({"analytic", "waves", "-o", (tmp / "h.exr").string()}), kUsage, "waves", {"not in"});
  expect_error(run_kiln({"analytic", "sines", "-o", (tmp / "h.tif").string()}), kUsage, (tmp / "h.tif").string(),
               {".exr"});
  expect_error(run_kiln({"analytic", "sines", "--size", "0", "-o", (tmp / "h.exr").string()}), kUsage, "--size", {});
  expect_error(run_kiln({"analytic", "sines", "--size", "12by4", "-o", (tmp / "h.exr").string()}), kUsage,
               "12by4", {});
  expect_error(run_kiln({"analytic", "sines", "-o", (tmp / "missing" / "h.exr").string()}), kOutput,
               (tmp / "missing" / "h.exr").string(), {});
  EXPECT_TRUE(tmp.entries().empty());
}

TEST(CliEval, ExactMapMeasuresZeroAndDefaultsComeFromTheFlags) {
  TempDir tmp;
  GltfBuilder::quad().write_glb(tmp / "quad.glb");
  write_exr(tmp / "n.exr", exact_quad_map(kiln::AnalyticField::sines, 0.05, 64, 48));
  const CommandResult r = run_kiln({"eval", "--mesh", (tmp / "quad.glb").string(), "--normal-ts",
                                    (tmp / "n.exr").string(), "--height", "analytic:sines", "--json"});
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["count"], 64 * 48);
  EXPECT_EQ(j["uncovered"], 0);
  EXPECT_LT(j["max_deg"].get<double>(), 1e-3);
  EXPECT_EQ(j["height_scale_from"], "default");
  EXPECT_EQ(j["normal_y"], "up");
  EXPECT_EQ(j["from"]["normal_y"], "default");
  // Flipped green on the command line: a large error, and the text output names the figures.
  const CommandResult down = run_kiln({"eval", "--mesh", (tmp / "quad.glb").string(), "--normal-ts",
                                       (tmp / "n.exr").string(), "--height", "analytic:sines", "--normal-y", "down"});
  ASSERT_EQ(down.exit_code, kOk) << down.err;
  EXPECT_TRUE(contains(down.out, "normal-y down (option)")) << down.out;
  EXPECT_TRUE(contains(down.out, "mean ")) << down.out;
  EXPECT_TRUE(contains(down.out, "p99 ")) << down.out;
}

TEST(CliEval, SixteenBitPngMapsAreScaledToUnitRange) {
  TempDir tmp;
  GltfBuilder::quad().write_glb(tmp / "quad.glb");
  write_png(tmp / "n.png", exact_quad_map(kiln::AnalyticField::bumps, 0.05, 64, 48), 16);
  const CommandResult r = run_kiln({"eval", "--mesh", (tmp / "quad.glb").string(), "--normal-ts",
                                    (tmp / "n.png").string(), "--height", "analytic:bumps", "--json"});
  ASSERT_EQ(r.exit_code, kOk) << r.err;
  EXPECT_LT(nlohmann::json::parse(r.out)["max_deg"].get<double>(), 0.01);  // 16-bit quantization only
}

// kiln's PNG maps keep their numbers as text (PNG has no other kind): eval reads them as an EXR's, the
// height scale to its last digit.
TEST(CliEval, APngMapsNumbersComeFromTheFile) {
  TempDir tmp;
  GltfBuilder::quad().write_glb(tmp / "quad.glb");
  const std::string mesh = (tmp / "quad.glb").string();
  for (const char* scale : {"0.2", "1.25e-07"}) {
    const std::string map = (tmp / "n.png").string();
    const CommandResult bake = run_kiln({"bake", "--mesh", mesh, "--height", "analytic:sines", "--size", "256",
                                         "--height-scale", scale, "--invert-height", "--normal-ts", map, "--quiet"});
    ASSERT_EQ(bake.exit_code, kOk) << bake.err;
    const CommandResult r = run_kiln({"eval", "--mesh", mesh, "--normal-ts", map, "--json"});
    ASSERT_EQ(r.exit_code, kOk) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["height_scale_from"], "file") << scale;
    EXPECT_EQ(j["height_scale"].get<double>(), double(std::stof(scale))) << scale;
    EXPECT_EQ(j["invert_height"], true) << scale;
    EXPECT_LT(j["max_deg"].get<double>(), 0.5) << scale;  // the right scale: the bake's own small error
  }
}

TEST(CliEval, Errors) {
  TempDir tmp;
  GltfBuilder::quad().write_glb(tmp / "quad.glb");
  write_exr(tmp / "n.exr", exact_quad_map(kiln::AnalyticField::sines, 0.05, 32, 32));
  const std::string mesh = (tmp / "quad.glb").string(), map = (tmp / "n.exr").string();
  expect_error(run_kiln({"eval", "--mesh", mesh, "--normal-ts", (tmp / "none.exr").string(), "--height",
                         "analytic:sines"}),
               kInput, (tmp / "none.exr").string(), {"does not exist"});
  expect_error(run_kiln({"eval", "--mesh", (tmp / "none.glb").string(), "--normal-ts", map, "--height",
                         "analytic:sines"}),
               kInput, (tmp / "none.glb").string(), {});
  expect_error(run_kiln({"eval", "--mesh", mesh, "--normal-ts", map, "--height", (tmp / "h.exr").string()}), kUsage,
               (tmp / "h.exr").string(), {"analytic heights only"});
  expect_error(run_kiln({"eval", "--mesh", mesh, "--normal-ts", map, "--height", "analytic:waves"}), kUsage,
               "analytic:waves", {"sines"});
  expect_error(run_kiln({"eval", "--mesh", mesh, "--normal-ts", map}), kUsage, map, {"--height analytic:NAME"});
  expect_error(run_kiln({"eval", "--mesh", mesh, "--normal-ts", map, "--height", "analytic:sines", "--size", "64"}),
               kInput, map, {"32x32", "64x64"});
  write_exr(tmp / "grey.exr", Image{4, 4, 1, std::vector<float>(16, 0.5f)});
  expect_error(run_kiln({"eval", "--mesh", mesh, "--normal-ts", (tmp / "grey.exr").string(), "--height",
                         "analytic:sines"}),
               kInput, (tmp / "grey.exr").string(), {"three"});
  expect_error(run_kiln({"eval", "--mesh", mesh, "--height", "analytic:sines"}), kUsage, "--normal-ts", {});
}

}  // namespace
