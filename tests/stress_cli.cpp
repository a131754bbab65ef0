// Stress tests through the kiln executable (ctest label `stress`; issue 7, docs/numerics.md): NaN and
// Inf in every input refused with the file and the problem named and nothing written; 1x1 outputs of
// every kind; meshes and volumes far from the origin (1e3 ... 1e7) against exact or double references;
// and a 16384 x 16384 bake in the full mode (KILN_STRESS_FULL=1). Every bake runs twice and its files
// must be byte-identical.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gltf_builder.h"
#include "solid_reference.h"
#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

constexpr int kUsage = 2, kInput = 3;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN(), kInf = std::numeric_limits<float>::infinity();

bool full_mode() {
  const char* v = std::getenv("KILN_STRESS_FULL");
  return v && std::string(v) == "1";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

bool all_finite(const Image& image) {
  return std::all_of(image.texels.begin(), image.texels.end(), [](float v) { return std::isfinite(v); });
}

// A cylinder patch (radius 1, 1.2 rad wide) of n x n quads with UVs over the texture, as float attributes
// the test may poison before writing.
struct Patch {
  std::vector<float> positions, normals, uvs;
  std::vector<std::uint16_t> indices;
  explicit Patch(int n) {
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const double u = double(i) / n, v = double(j) / n, theta = 1.2 * (u - 0.5);
        positions.insert(positions.end(), {float(std::sin(theta)), float(1 - v), float(std::cos(theta))});
        normals.insert(normals.end(), {float(std::sin(theta)), 0.0f, float(std::cos(theta))});
        uvs.insert(uvs.end(), {float(u), float(v)});
      }
    auto at = [&](int i, int j) { return std::uint16_t(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) indices.insert(indices.end(), {at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i + 1, j)});
  }
  // Written as .gltf (data: URI), the node translated by `offset` on every axis.
  void write(const fs::path& path, double offset = 0.0) const {
    GltfBuilder b;
    const std::size_t count = positions.size() / 3;
    nlohmann::json attributes = {{"POSITION", b.add_accessor(b.add_view(positions), 5126, count, "VEC3")},
                                 {"NORMAL", b.add_accessor(b.add_view(normals), 5126, count, "VEC3")},
                                 {"TEXCOORD_0", b.add_accessor(b.add_view(uvs), 5126, count, "VEC2")}};
    const int idx = b.add_accessor(b.add_view(indices), 5123, indices.size(), "SCALAR");
    b.json["meshes"] = {{{"primitives", {{{"attributes", attributes}, {"indices", idx}}}}}};
    b.json["nodes"] = {{{"mesh", 0}, {"name", "patch"}}};
    if (offset != 0.0) b.json["nodes"][0]["translation"] = {offset, offset, offset};
    b.json["scenes"] = {{{"nodes", {0}}}};
    b.json["scene"] = 0;
    b.write_gltf(path);
  }
};

// Runs `args` in `dir` twice (outputs removed in between) and asserts every file it wrote is byte-identical.
CommandResult run_twice(const TempDir& dir, const std::vector<std::string>& args, const std::vector<std::string>& outputs) {
  const CommandResult first = run_kiln(args);
  EXPECT_EQ(first.exit_code, 0) << first.err;
  std::vector<std::string> bytes;
  for (const std::string& o : outputs) {
    bytes.push_back(read_file(dir / o));
    fs::rename(dir / o, dir / (o + ".first"));
  }
  const CommandResult second = run_kiln(args);
  EXPECT_EQ(second.exit_code, 0) << second.err;
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    EXPECT_EQ(read_file(dir / outputs[k]), bytes[k]) << outputs[k] << " differs on a rerun";
    fs::remove(dir / (outputs[k] + ".first"));
  }
  return first;
}

// Checks a refused bake: exit code, one `error:` line naming `file` (when not empty) and one of `phrases`,
// and the folder as it was.
// Usage errors from option parsing add a second line, the hint to run --help.
void expect_refused(const TempDir& dir, const std::vector<std::string>& args, int code, const std::string& file,
                    std::initializer_list<std::string> phrases) {
  const std::vector<std::string> before = dir.entries();
  const CommandResult r = run_kiln(args);
  EXPECT_EQ(r.exit_code, code) << r.err;
  EXPECT_EQ(r.err.rfind("error: ", 0), 0u) << r.err;
  EXPECT_LE(std::count(r.err.begin(), r.err.end(), '\n'), code == kUsage ? 2 : 1) << r.err;
  EXPECT_EQ(r.err.find("error: ", 1), std::string::npos) << "one error expected: " << r.err;
  if (!file.empty()) {
    EXPECT_TRUE(contains(r.err, file)) << "expected " << file << " in: " << r.err;
  }
  bool any = false;
  for (const std::string& p : phrases) any = any || contains(r.err, p);
  EXPECT_TRUE(any) << r.err;
  EXPECT_EQ(dir.entries(), before) << "a refused bake left a file: " << r.err;
}

// --- NaN and Inf in the inputs -----------------------------------------------------------------------

TEST(StressCli, NonFiniteMeshAttributesAreRefused) {
  TempDir dir;
  struct Poison {
    const char* attribute;
    std::function<void(Patch&, float)> apply;
  };
  const Poison poisons[] = {
      {"POSITION", [](Patch& p, float v) { p.positions[3 * 7 + 1] = v; }},
      {"NORMAL", [](Patch& p, float v) { p.normals[3 * 5 + 2] = v; }},
      {"TEXCOORD_0", [](Patch& p, float v) { p.uvs[2 * 9] = v; }},
  };
  for (const Poison& poison : poisons)
    for (float bad : {kNaN, kInf, -kInf}) {
      Patch patch(4);
      poison.apply(patch, bad);
      const fs::path mesh = dir / "bad.gltf";
      patch.write(mesh);
      for (const char* output : {"--normal-ts", "--frames", "--solid"}) {
        SCOPED_TRACE(std::string(poison.attribute) + " " + std::to_string(bad) + " " + output);
        std::vector<std::string> args = {"bake", "--mesh", mesh.string(), output, (dir / "out.exr").string(), "--size", "16"};
        if (std::string(output) == "--normal-ts") args.insert(args.end(), {"--height", "analytic:sines"});
        expect_refused(dir, args, kInput, mesh.string(), {"NaN", "infinite", "non-finite"});
      }
      fs::remove(mesh);
    }
}

TEST(StressCli, NonFiniteHeightTexelsOnAMeshAreRefused) {
  TempDir dir;
  Patch(4).write(dir / "patch.gltf");
  for (float bad : {kNaN, kInf, -kInf}) {
    Image image = to_image(random_heights(16, 16, 7));
    image.texels[9 * 16 + 4] = bad;
    write_exr(dir / "h.exr", image);
    expect_refused(dir, {"bake", "--mesh", (dir / "patch.gltf").string(), "--height", (dir / "h.exr").string(), "--normal-ts",
                         (dir / "n.exr").string(), "--normal-os", (dir / "nos.exr").string()},
                   kInput, (dir / "h.exr").string(), {"is NaN", "infinite"});
  }
}

TEST(StressCli, NonFiniteOptionsAreRefused) {
  TempDir dir;
  const std::string out = (dir / "n.exr").string(), vol = (dir / "v.exr").string();
  // The message names the option (checked as the `file`) and says the value must be finite or in range.
  const std::initializer_list<std::string> problem = {"must be finite", "finite numbers", "not in range"};
  for (const char* bad : {"nan", "inf", "-inf", "1e400"}) {
    SCOPED_TRACE(bad);
    expect_refused(dir, {"bake", "--height", "analytic:sines", "--size", "8", "--normal-ts", out, "--height-scale", bad},
                   kUsage, "--height-scale", problem);
    const std::string b = std::string("0,0,0,1,") + bad + ",1";
    expect_refused(dir, {"bake", "--volume", vol, "--volume-res", "4", "--bounds", b}, kUsage, "--bounds", problem);
    expect_refused(dir, {"bake", "--volume", vol, "--volume-res", "4", "--frequency", bad}, kUsage, "--frequency", problem);
    expect_refused(dir, {"bake", "--volume", vol, "--volume-res", "4", "--phase", std::string("0,") + bad + ",0"}, kUsage,
                   "--phase", problem);
    expect_refused(dir, {"bake", "--volume", vol, "--volume-res", "4", "--transform", std::string("translate:0,") + bad + ",0"},
                   kUsage, "--transform", problem);
  }
}

// --- 1 x 1 outputs -------------------------------------------------------------------------------------

TEST(StressCli, OneTexelOutputsOfEveryKind) {
  TempDir dir;
  Patch(2).write(dir / "patch.gltf");
  Image one{1, 1, 1, {0.25f}};
  write_exr(dir / "h1.exr", one);
  const std::string mesh = (dir / "patch.gltf").string();
  // The unit quad from a 1x1 height map: every neighbour is the texel itself, the slope 0.
  run_twice(dir, {"bake", "--height", (dir / "h1.exr").string(), "--normal-ts", (dir / "q.exr").string(), "--format", "float"},
            {"q.exr"});
  Image q = read_image(dir / "q.exr");
  ASSERT_EQ(q.width * q.height, 1);
  EXPECT_EQ(q.at(0, 0, 0), 0.5f);
  EXPECT_EQ(q.at(0, 0, 1), 0.5f);
  EXPECT_EQ(q.at(0, 0, 2), 1.0f);
  // On a mesh: tangent- and object-space maps, frames, solid, PNG too.
  run_twice(dir, {"bake", "--mesh", mesh, "--height", (dir / "h1.exr").string(), "--size", "1", "--normal-ts",
                  (dir / "ts.exr").string(), "--normal-os", (dir / "os.png").string(), "--frames", (dir / "f.exr").string()},
            {"ts.exr", "os.png", "f.exr"});
  run_twice(dir, {"bake", "--mesh", mesh, "--height", "analytic:sines", "--size", "1", "--samples", "16", "--normal-ts",
                  (dir / "ts16.png").string()},
            {"ts16.png"});
  run_twice(dir, {"bake", "--mesh", mesh, "--size", "1", "--solid", (dir / "s.exr").string(), "--pattern", "marble"}, {"s.exr"});
  run_twice(dir, {"bake", "--volume", (dir / "v.exr").string(), "--volume-res", "1", "--pattern", "turbulence"}, {"v.exr"});
  for (const char* name : {"ts.exr", "os.png", "f.exr", "ts16.png", "s.exr", "v.exr"}) {
    const Image image = read_image(dir / name);
    EXPECT_EQ(image.width, 1) << name;
    EXPECT_EQ(image.height, 1) << name;
    EXPECT_TRUE(all_finite(image)) << name;
  }
  // The one texel's centre (0.5, 0.5) lies on the patch: covered, a unit normal.
  const Image ts = read_image(dir / "ts.exr");
  const double x = 2.0 * ts.at(0, 0, 0) - 1, y = 2.0 * ts.at(0, 0, 1) - 1, z = 2.0 * ts.at(0, 0, 2) - 1;
  EXPECT_NEAR(std::sqrt(x * x + y * y + z * z), 1.0, 2e-3);
  const Image f = read_image(dir / "f.exr");
  ASSERT_EQ(f.channels, 11);
  EXPECT_EQ(f.at(0, 0, 0), 1.0f) << "mask";
}

// --- Far from the origin --------------------------------------------------------------------------------

// Float ulp of |x|.
double ulp(double x) {
  const float f = float(std::fabs(x));
  return double(std::nextafter(f, kInf)) - double(f);
}

// A mesh whose node is 1e3 ... 1e7 from the origin: normal maps are bit-identical to the mesh at the
// origin (P_u, P_v come from the primitive's own positions); the --frames file stores world positions as
// float, so P loses what float loses there (half an ulp of the offset), while N and T are identical.
TEST(StressCli, MeshesFarFromTheOrigin) {
  TempDir dir;
  const Patch patch(8);
  auto bake = [&](double offset, const std::string& tag) {
    const fs::path mesh = dir / ("m" + tag + ".gltf");
    patch.write(mesh, offset);
    run_twice(dir, {"bake", "--mesh", mesh.string(), "--height", "analytic:bumps", "--size", "32", "--samples", "4",
                    "--format", "float", "--normal-ts", (dir / ("ts" + tag + ".exr")).string(), "--normal-os",
                    (dir / ("os" + tag + ".exr")).string(), "--frames", (dir / ("f" + tag + ".exr")).string()},
              {"ts" + tag + ".exr", "os" + tag + ".exr", "f" + tag + ".exr"});
  };
  bake(0.0, "0");
  const Image ts0 = read_image(dir / "ts0.exr"), os0 = read_image(dir / "os0.exr"), f0 = read_image(dir / "f0.exr");
  ASSERT_TRUE(all_finite(ts0) && all_finite(os0) && all_finite(f0));
  for (double offset : {1e3, 1e5, 1e6, 1e7}) {
    const std::string tag = std::to_string(int(std::log10(offset)));
    bake(offset, tag);
    const Image ts = read_image(dir / ("ts" + tag + ".exr")), os = read_image(dir / ("os" + tag + ".exr"));
    const Image f = read_image(dir / ("f" + tag + ".exr"));
    EXPECT_EQ(ts.texels, ts0.texels) << "offset " << offset;
    EXPECT_EQ(os.texels, os0.texels) << "offset " << offset;
    ASSERT_TRUE(all_finite(f));
    ASSERT_EQ(f.texels.size(), f0.texels.size());
    double worst_p = 0;
    bool frame_same = true;
    for (int j = 0; j < f.height; ++j)
      for (int i = 0; i < f.width; ++i) {
        if (f0.at(i, j, 0) == 0) continue;  // background (mask 0)
        // OpenEXR sorts channels by name: mask, N.xyz, P.xyz, T.xyzw.
        for (int c = 4; c < 7; ++c) worst_p = std::max(worst_p, std::fabs(f.at(i, j, c) - (double(f0.at(i, j, c)) + offset)));
        for (int c : {0, 1, 2, 3, 7, 8, 9, 10}) frame_same = frame_same && f.at(i, j, c) == f0.at(i, j, c);
      }
    // The file's float holds P to half an ulp at best; the device's float interpolation of world-space
    // corners loses about 2 ulps (docs/numerics.md: measured 2.05 ulp at 1e3, 0.58 ulp at 1e7).
    EXPECT_LE(worst_p, 2.5 * ulp(offset + 2) + 1e-7) << offset;
    EXPECT_TRUE(frame_same) << "N, T or mask changed at " << offset;
    std::printf("[ figures ] --frames P at offset %g: max |error| %.3g (float ulp there %.3g)\n", offset, worst_p,
                ulp(offset));
  }
}

// Volumes whose --bounds lie 1e3 ... 1e7 from the origin, against the tests' double reference at every
// voxel, and the report's own figure.
TEST(StressCli, VolumesFarFromTheOrigin) {
  TempDir dir;
  struct Case {
    const char* pattern;
    double tolerance;
  };
  for (const Case& c : {Case{"noise", 1e-4}, Case{"marble", 2e-3}, Case{"turbulence", 1e-4}}) {
    for (double offset : {1e3, 1e5, 1e6, 1e7}) {
      // The short mode: every offset for noise, the farthest for the others (tests/gpu_solid.cpp has more).
      if (!full_mode() && std::string(c.pattern) != "noise" && offset != 1e7) continue;
      const double side = 3.7;
      char bounds[160];
      std::snprintf(bounds, sizeof bounds, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", offset, offset, offset, offset + side,
                    offset + side, offset + side);
      const CommandResult r = run_twice(dir, {"bake", "--volume", (dir / "v.exr").string(), "--volume-res", "8", "--bounds",
                                              bounds, "--pattern", c.pattern, "--format", "float", "--report",
                                              (dir / "r.json").string()},
                                        {"v.exr"});
      const Image v = read_image(dir / "v.exr");
      ASSERT_EQ(v.width, 8);
      ASSERT_EQ(v.height, 64);
      ASSERT_TRUE(all_finite(v));
      PatternParams k;
      double worst = 0;
      // Voxel centres computed as the docs say: x0 + (i + 0.5)(x1 - x0)/N, in double.
      auto centre = [&](int i) { return offset + (i + 0.5) * ((offset + side - offset) / 8); };
      for (int z = 0; z < 8; ++z)
        for (int y = 0; y < 8; ++y)
          for (int x = 0; x < 8; ++x)
            worst = std::max(worst, std::fabs(v.at(x, z * 8 + y, 0) - ref_pattern(c.pattern, k, centre(x), centre(y), centre(z))));
      EXPECT_LT(worst, c.tolerance) << c.pattern << " at " << offset;
      const nlohmann::json report = nlohmann::json::parse(read_file(dir / "r.json"));
      const double reported = report["outputs"][0]["error"]["max_abs"].get<double>();
      EXPECT_LT(reported, c.tolerance) << c.pattern << " at " << offset;
      std::printf("[ figures ] volume %s at %g: max |error| %.3g against the test reference, report %.3g\n", c.pattern,
                  offset, worst, reported);
    }
  }
}

// --- Zero-area triangles, flagged in the report ----------------------------------------------------------

TEST(StressCli, ZeroAreaTrianglesAreCountedInTheReport) {
  TempDir dir;
  Patch patch(4);
  // Collapse the 3D corners of one quad's triangle onto a point: zero area, full UV area.
  const std::uint16_t a = patch.indices[0], b = patch.indices[1], c = patch.indices[2];
  for (int k = 0; k < 3; ++k) {
    patch.positions[3 * b + std::size_t(k)] = patch.positions[3 * a + std::size_t(k)];
    patch.positions[3 * c + std::size_t(k)] = patch.positions[3 * a + std::size_t(k)];
  }
  patch.write(dir / "z.gltf");
  run_twice(dir, {"bake", "--mesh", (dir / "z.gltf").string(), "--height", "analytic:sines", "--size", "32", "--normal-ts",
                  (dir / "n.exr").string(), "--report", (dir / "r.json").string()},
            {"n.exr"});
  EXPECT_TRUE(all_finite(read_image(dir / "n.exr")));
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "r.json"));
  EXPECT_GE(report["mesh"]["degenerate_triangles"].get<int>(), 1) << report["mesh"].dump();
  EXPECT_GT(report["outputs"][0]["singular_texels"].get<int>(), 0) << report["outputs"][0].dump();
}

// --- 16384 x 16384 (full mode only) -------------------------------------------------------------------------

TEST(StressCli, Huge16384FullModeOnly) {
  if (!full_mode()) GTEST_SKIP() << "KILN_STRESS_FULL=1 runs it";
  TempDir dir;
  const CommandResult r = run_kiln({"bake", "--height", "analytic:sines", "--size", "16384", "--normal-ts",
                                    (dir / "n.exr").string(), "--report", (dir / "r.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = nlohmann::json::parse(read_file(dir / "r.json"));
  const nlohmann::json& error = report["outputs"][0]["error"];
  EXPECT_LT(error["analytic"]["max_deg"].get<double>(), 0.1) << error.dump();
  EXPECT_LT(error["file_loss"]["max_deg"].get<double>(), 0.1) << error.dump();
  const Image n = read_image(dir / "n.exr");
  EXPECT_EQ(n.width, 16384);
  EXPECT_TRUE(all_finite(n));
  std::printf("[ figures ] 16384^2: %s\n", report["seconds"].dump().c_str());
}

}  // namespace
