// Solid textures on the device against the tests' double-precision reference (solid_reference.h):
// noise and marble near and far from the origin (offsets 0 to 1e7), every built-in pattern and colour
// tables, the volume's file layout, chunking by slices, the atlas of a mesh moved far from the origin,
// supersampling, user patterns and determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "failure.h"
#include "gltf_builder.h"
#include "solid.h"
#include "solid_layout.h"
#include "solid_reference.h"
#include "test_support.h"

namespace kiln {
namespace {

using test::PatternParams;

class SolidTest : public testing::Test {
 protected:
  static void SetUpTestSuite() { context_ = VulkanContext::create({"", true}).release(); }
  static void TearDownTestSuite() {
    delete context_;
    context_ = nullptr;
  }
  void TearDown() override {
    for (const std::string& m : context_->take_validation_messages()) ADD_FAILURE() << "validation: " << m;
  }

  // The whole volume, channels floats a voxel in the file's order.
  static std::vector<float> volume(const ResolvedSolid& s, std::array<int, 3> n, std::array<double, 6> bounds,
                                   std::int64_t chunk_bytes = 0, SolidVolumeStats* stats = nullptr,
                                   bool columns = true) {
    SolidVolumeJob job;
    job.solid = &s;
    job.columns = columns;
    job.resolution = n;
    job.bounds = bounds;
    job.max_chunk_bytes = chunk_bytes;
    const std::size_t per_slice = std::size_t(n[0]) * std::size_t(n[1]) * std::size_t(s.channels);
    std::vector<float> out(per_slice * std::size_t(n[2]), NAN);
    int next = 0;
    SolidVolumeStats st = bake_solid_volume(*context_, job, [&](int z0, int slices, const float* v) {
      EXPECT_EQ(z0, next);
      next = z0 + slices;
      std::memcpy(out.data() + std::size_t(z0) * per_slice, v, per_slice * std::size_t(slices) * sizeof(float));
    });
    EXPECT_EQ(next, n[2]);
    if (stats) *stats = st;
    return out;
  }

  static VulkanContext* context_;
};
VulkanContext* SolidTest::context_ = nullptr;

struct Figure {
  double max = 0, sum = 0;
  std::size_t count = 0;
  void add(double e) {
    max = std::max(max, e);
    sum += e;
    ++count;
  }
};

// Device against the reference over a 16 x 16 x 8 box of side `side` at `offset` on every axis.
Figure compare(const std::vector<float>& device, const std::string& name, const PatternParams& k, double offset,
               double side, bool circular = false) {
  const int n[3] = {16, 16, 8};
  Figure f;
  for (int z = 0; z < n[2]; ++z)
    for (int y = 0; y < n[1]; ++y)
      for (int x = 0; x < n[0]; ++x) {
        auto centre = [&](int i, int N) { return offset + (i + 0.5) * (side / N); };
        const double want = test::ref_pattern(name, k, centre(x, n[0]), centre(y, n[1]), centre(z, n[2]));
        double e = std::fabs(device[(std::size_t(z) * n[1] + y) * n[0] + x] - want);
        if (circular) e = std::min(e, 1.0 - e);  // fract() near its jump: 0.9999 and 0.0001 are neighbours
        f.add(e);
      }
  return f;
}

ResolvedSolid resolve(const std::string& pattern, const PatternParams& k, const std::string& colors = "") {
  SolidOptions o;
  o.pattern = pattern;
  o.frequency = k.f;
  o.noise_frequency = k.g;
  o.amplitude = k.A;
  o.phase = k.phase;
  o.octaves = k.octaves;
  o.absolute = k.abs;
  o.colors = colors;
  const SolidTarget targets[] = {SolidTarget::volume, SolidTarget::atlas};
  return resolve_solid(o, targets);
}

// An atlas job of `s` on `scene`, W x H texels, one sample, no padding: the tests set the rest.
SolidAtlasJob atlas_job(const Scene& scene, const ResolvedSolid& s, int W, int H) {
  SolidAtlasJob job;
  job.scene = &scene;
  job.solid = &s;
  job.width = W;
  job.height = H;
  job.padding = 0;
  return job;
}

const double kOffsets[] = {0.0, 1e3, 1e5, 1e6, 1e7};

TEST_F(SolidTest, NoiseMatchesTheDoubleReferenceUpTo1e7FromTheOrigin) {
  for (double f : {1.0, 4.0}) {
    const PatternParams k{f, 1, 1, {0.5, 0.25, 0.125}, 6, false};
    const ResolvedSolid s = resolve("noise", k);
    for (double offset : kOffsets) {
      SolidVolumeStats stats;
      const Figure e = compare(volume(s, {16, 16, 8}, {offset, offset, offset, offset + 3.7, offset + 3.7, offset + 3.7}, 0, &stats),
                               "noise", k, offset, 3.7);
      const double tolerance = offset == 0.0 ? 1e-5 : 1e-4;
      EXPECT_LT(e.max, tolerance) << "f " << f << " offset " << offset;
      EXPECT_LT(stats.error.max_abs, tolerance) << "the report's own figure";
      EXPECT_EQ(stats.error.count, 2048u);
    }
  }
}

TEST_F(SolidTest, MarbleMatchesTheDoubleReferenceFarFromTheOrigin) {
  const PatternParams k{4, 1, 3, {0, 0, 0}, 6, false};
  const ResolvedSolid s = resolve("marble", k);
  for (double offset : kOffsets) {
    const Figure e = compare(volume(s, {16, 16, 8}, {offset, offset, offset, offset + 2, offset + 2, offset + 2}),
                             "marble", k, offset, 2);
    EXPECT_LT(e.max, offset == 0.0 ? 2e-4 : 2e-3) << "offset " << offset;
    EXPECT_LT(e.sum / double(e.count), 1e-5) << "offset " << offset;
  }
}

TEST_F(SolidTest, FloatCoordinatesLoseTheLatticeAt1e7) {
  // A user pattern gets a float point: at 1e7 its ulp is 1, and noise(p) is no longer the pattern. This
  // is what the built-in patterns' double split avoids (the test above).
  const std::string file = (std::filesystem::temp_directory_path() / "kiln_float_noise.glsl").string();
  std::ofstream(file) << "float pattern(vec3 p) { return noise(p); }\n";
  SolidOptions o;
  o.pattern = file;
  const SolidTarget targets[] = {SolidTarget::volume};
  const ResolvedSolid s = resolve_solid(o, targets);
  const PatternParams k{1, 1, 1, {0, 0, 0}, 6, false};
  const double near = compare(volume(s, {16, 16, 8}, {0, 0, 0, 3.7, 3.7, 3.7}), "noise", k, 0.0, 3.7).max;
  const double far = compare(volume(s, {16, 16, 8}, {1e7, 1e7, 1e7, 1e7 + 3.7, 1e7 + 3.7, 1e7 + 3.7}), "noise", k, 1e7, 3.7).max;
  EXPECT_LT(near, 1e-5);
  EXPECT_GT(far, 0.1);
  std::filesystem::remove(file);
}

TEST_F(SolidTest, UserIndicesPastALocalArrayAreClamped) {
  // Past a local array's end a read or a write is undefined in SPIR-V (the driver's stack); kiln clamps
  // every index into bounds (docs/conventions.md, "User patterns", guard 4). Voxel i of the row has
  // floor(x) = i: a[i] reads a[min(i, 3)], a[i - 20] a[0], and b[i - 8] = 1 writes b[clamp(i - 8, 0, 3)].
  test::TempDir dir;
  std::ofstream(dir / "past.glsl") << "float pattern(vec3 p) {\n"
                                       "  float a[4] = float[](0.125, 0.25, 0.5, 0.75);\n"
                                       "  float b[4] = float[](0.0, 0.0, 0.0, 0.0);\n"
                                       "  int i = int(floor(p.x));\n"
                                       "  b[i - 8] = 1.0;\n"
                                       "  return a[i] + 32.0 * a[i - 20] + 2.0 * b[0] + 4.0 * b[1] + 8.0 * b[2] + 16.0 * b[3];\n"
                                       "}\n";
  SolidOptions o;
  o.pattern = (dir / "past.glsl").string();
  const SolidTarget targets[] = {SolidTarget::volume};
  const ResolvedSolid s = resolve_solid(o, targets);
  const std::vector<float> v = volume(s, {16, 1, 1}, {0, 0, 0, 16, 1, 1});
  const float a[4] = {0.125f, 0.25f, 0.5f, 0.75f};
  for (int i = 0; i < 16; ++i) {
    float b[4] = {0, 0, 0, 0};
    b[std::clamp(i - 8, 0, 3)] = 1;
    const float want = a[std::min(i, 3)] + 32 * a[0] + 2 * b[0] + 4 * b[1] + 8 * b[2] + 16 * b[3];
    EXPECT_EQ(v[std::size_t(i)], want) << "voxel " << i;
  }
}

TEST_F(SolidTest, EveryBuiltInPatternNearTheOrigin) {
  struct Case {
    const char* name;
    PatternParams k;
    bool circular;
  };
  const Case cases[] = {
      {"turbulence", {1.7, 1, 1, {0.3, 0, 0}, 6, false}, false},
      {"turbulence", {1.7, 1, 1, {0, 0, 0}, 4, true}, false},
      {"marble", {3, 2, 2.5, {0, 1, 0}, 5, true}, false},
      {"wood", {2, 1.3, 0.8, {0.1, 0.2, 0.3}, 6, false}, true},
      {"stripes", {3.1, 1, 1, {0, 0, 0}, 1, false}, false},
      {"rings", {2.9, 1, 1, {0, 0, 0}, 1, false}, false},
      {"ramp", {1.3, 1, 1, {0, 0, 0}, 1, false}, true},
  };
  for (const Case& c : cases) {
    const ResolvedSolid s = resolve(c.name, c.k);
    for (double offset : {0.0, 1e3}) {
      const double side = 3.3;
      const Figure e = compare(volume(s, {16, 16, 8}, {offset, offset, offset, offset + side, offset + side, offset + side}),
                               c.name, c.k, offset, side, c.circular);
      EXPECT_LT(e.max, offset == 0.0 ? 1e-5 : 1e-4) << c.name << " offset " << offset;
    }
  }
}

TEST_F(SolidTest, ColourTablesBuiltInAndFromAFile) {
  const PatternParams k{4, 1, 3, {0, 0, 0}, 6, false};
  const std::vector<test::RefColor> grey = {{0, {0, 0, 0, 1}}, {1, {1, 1, 1, 1}}};
  const ResolvedSolid s = resolve("marble", k, "grey");
  ASSERT_EQ(s.channels, 3);
  const std::vector<float> v = volume(s, {16, 16, 8}, {0, 0, 0, 2, 2, 2});
  double worst = 0;
  for (int z = 0, at = 0; z < 8; ++z)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x, ++at) {
        const double m = test::ref_pattern("marble", k, (x + 0.5) / 8, (y + 0.5) / 8, (z + 0.5) / 4);
        const auto want = test::ref_lookup(grey, 0.5 * (m + 1));
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::fabs(v[3 * std::size_t(at) + c] - want[c]));
      }
  EXPECT_LT(worst, 1e-4);

  // A table file with alpha: RGBA, interpolated linearly between its positions.
  const auto file = std::filesystem::temp_directory_path() / "kiln_table.txt";
  std::ofstream(file) << "# position r g b a\n0.0 1 0 0 0\n0.25 0 1 0 0.5\n1.0 0 0 1 1\n";
  const std::vector<test::RefColor> table = {{0, {1, 0, 0, 0}}, {0.25, {0, 1, 0, 0.5}}, {1, {0, 0, 1, 1}}};
  const PatternParams r{0.9, 1, 1, {0, 0, 0}, 1, false};
  const ResolvedSolid t = resolve("ramp", r, file.string());
  ASSERT_EQ(t.channels, 4);
  const std::vector<float> w = volume(t, {16, 16, 8}, {0, 0, 0, 1, 1, 1});
  worst = 0;
  for (int x = 0; x < 16; ++x) {
    const auto want = test::ref_lookup(table, std::fmod(0.9 * (x + 0.5) / 16, 1.0));
    for (int c = 0; c < 4; ++c) worst = std::max(worst, std::fabs(w[4 * std::size_t(x) + c] - want[c]));
  }
  EXPECT_LT(worst, 1e-6);
  std::filesystem::remove(file);
}

TEST_F(SolidTest, VolumeFileLayoutSlicesStackedTopToBottom) {
  // A user pattern that stores its point: each texel of the file names its voxel centre.
  test::TempDir dir;
  std::ofstream(dir / "where.glsl") << "vec4 pattern(vec3 p) { return vec4(p, 1.0); }\n";
  BakeRequest r;
  r.volume_path = dir / "v.exr";
  r.volume_resolution = {5, 3, 4};
  r.volume_bounds = {1, 2, 3, 6, 5, 11};
  r.solid.pattern = (dir / "where.glsl").string();
  r.format = PixelFormat::float32;
  r.validate = true;
  auto result = bake(r);
  ASSERT_TRUE(result) << result.error().describe();
  EXPECT_TRUE(result->validation_messages.empty());
  const test::Image img = test::read_image(r.volume_path);
  ASSERT_EQ(img.width, 5);
  ASSERT_EQ(img.height, 3 * 4);
  ASSERT_EQ(img.channels, 4);
  for (int z = 0; z < 4; ++z)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 5; ++i) {
        const int row = z * 3 + j;  // slice z is rows [z Ny, (z + 1) Ny); row j is y index j
        EXPECT_FLOAT_EQ(img.at(i, row, 0), float(1 + (i + 0.5) * 5.0 / 5)) << i << " " << j << " " << z;
        EXPECT_FLOAT_EQ(img.at(i, row, 1), float(2 + (j + 0.5) * 3.0 / 3));
        EXPECT_FLOAT_EQ(img.at(i, row, 2), float(3 + (z + 0.5) * 8.0 / 4));
        EXPECT_FLOAT_EQ(img.at(i, row, 3), 1.0f);
      }
  // The plan: no mesh stage, the volume stage ran.
  for (const StageReport& s : result->stages) {
    if (s.name == "mesh" || s.name == "tangents" || s.name == "uv_raster" || s.name == "solid") {
      EXPECT_FALSE(s.ran) << s.name;
    }
    if (s.name == "volume") {
      EXPECT_TRUE(s.ran);
    }
  }
}

TEST_F(SolidTest, VolumeColumnsAgreeWithTheVoxelByVoxelPath) {
  // Turbulence and marble run down columns of up to 64 voxels along z (solid_layout.h): the same lattice
  // cells and gradients as voxel by voxel, the z-layers blended in another order (float rounding only);
  // the coarse octaves blended once per block of voxels, the next ones' gradients loaded once per block
  // (common/solid_pattern.glsl). 150 slices: two whole columns and a short one; far from the origin
  // too; z running backwards; z from 6.5 to 9.5, where marble's octave 5 (32 cells a unit, a window
  // octave) wraps from cell 255 to 0 at z = 8.
  struct Case {
    const char* name;
    PatternParams k;
  };
  const Case cases[] = {{"marble", {4, 1, 3, {0, 0, 0}, 6, false}},
                        {"turbulence", {1.7, 1, 1, {0.3, 0.6, 0.9}, 5, false}},
                        {"turbulence", {2.3, 1, 1, {0, 0, 0}, 7, true}}};
  for (const Case& c : cases) {
    const ResolvedSolid s = resolve(c.name, c.k);
    for (double offset : {0.0, 1e6, -1.0, 6.5}) {
      std::array<double, 6> bounds = {offset, offset, offset, offset + 2, offset + 1.5, offset + 3};
      if (offset < 0) std::swap(bounds[2], bounds[5]);  // z from -1 + 3 down to -1
      SolidVolumeStats by_columns, by_voxels;
      const std::vector<float> a = volume(s, {16, 12, 150}, bounds, 0, &by_columns);
      const std::vector<float> b = volume(s, {16, 12, 150}, bounds, 0, &by_voxels, false);
      EXPECT_TRUE(by_columns.columns);
      EXPECT_FALSE(by_voxels.columns);
      // 2^I g |step z| 3 < 1: marble (g 1, step 0.02) octaves 1-4, turbulence (g 1.7, 2.3) 1-3 and 1-2.
      EXPECT_EQ(by_columns.block_octaves, c.k.f == 4 ? 0xfu : c.k.f < 2 ? 0x7u : 0x3u) << c.name;
      // 2^I g |step z| <= 1 (and no block octave): marble 5, turbulence 4 (g 1.7) and 3-4 (g 2.3).
      EXPECT_EQ(by_columns.window_octaves, c.k.f == 4 ? 0x10u : c.k.f < 2 ? 0x8u : 0xcu) << c.name;
      ASSERT_EQ(a.size(), b.size());
      double worst = 0;
      for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(std::fabs(a[i] - b[i])));
      EXPECT_LT(worst, 2e-6) << c.name << " offset " << offset;
      const double tolerance = offset == 0.0 ? 2e-4 : 2e-3;
      EXPECT_LT(by_columns.error.max_abs, tolerance) << c.name << " offset " << offset;
      EXPECT_GT(by_columns.error.count, 1000u);
    }
  }
  // A transform that turns z into x: the voxels of a column no longer share x, so no columns.
  SolidOptions o;
  o.pattern = "marble";
  o.transform = {0, 0, 1, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 0, 1};
  const SolidTarget targets[] = {SolidTarget::volume};
  const ResolvedSolid turned = resolve_solid(o, targets);
  SolidVolumeStats stats;
  volume(turned, {16, 12, 20}, {0, 0, 0, 2, 1.5, 3}, 0, &stats);
  EXPECT_FALSE(stats.columns);
  EXPECT_LT(stats.error.max_abs, 2e-4);
}

TEST_F(SolidTest, ChunksOfSlicesGiveTheSameVoxels) {
  const PatternParams k{3, 1, 2, {0, 0, 0}, 6, false};
  const ResolvedSolid s = resolve("marble", k, "marble");
  SolidVolumeStats one, many;
  const std::vector<float> a = volume(s, {24, 20, 9}, {0, 0, 0, 2, 2, 1}, 0, &one);
  const std::vector<float> b = volume(s, {24, 20, 9}, {0, 0, 0, 2, 2, 1}, 2 * 24 * 20 * 3 * 4, &many);
  EXPECT_EQ(one.chunks, 1);
  EXPECT_EQ(many.chunks, 5);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
}

// A unit quad (P = (u, 1 - v, 0)) moved by a node translation of `offset` on every axis.
std::filesystem::path quad_at(const test::TempDir& dir, double offset) {
  test::GltfBuilder b = test::GltfBuilder::quad();
  b.json["nodes"][0]["translation"] = {offset, offset, offset};
  const auto path = dir / "quad.gltf";
  b.write_gltf(path);
  return path;
}

TEST_F(SolidTest, AtlasOfAMeshFarFromTheOrigin) {
  test::TempDir dir;
  const int W = 64;
  for (const char* name : {"noise", "marble"}) {
    const bool marble = std::string(name) == "marble";
    const PatternParams k{4, 1, 3, {0, 0, 0}, 6, false};
    const ResolvedSolid s = resolve(name, k);
    for (double offset : kOffsets) {
      const Scene scene = load_scene(quad_at(dir, offset), {});
      SolidAtlasJob job = atlas_job(scene, s, W, W);
      const SolidAtlasResult r = bake_solid_atlas(*context_, job);
      Figure e;
      for (int j = 0; j < W; ++j)
        for (int i = 0; i < W; ++i) {
          const float* t = r.map.texels.data() + (std::size_t(j) * W + i) * std::size_t(r.map.floats_per_texel);
          ASSERT_EQ(t[KILN_SOLID_MASK_CHANNEL], 1.0f) << "every texel of the quad is covered";
          const double u = (i + 0.5) / W, v = (j + 0.5) / W;
          e.add(std::fabs(t[KILN_SOLID_VALUE_CHANNEL] - test::ref_pattern(name, k, offset + u, offset + 1 - v, offset)));
        }
      const double tolerance = marble ? (offset == 0.0 ? 2e-4 : 2e-3) : (offset == 0.0 ? 1e-5 : 1e-4);
      EXPECT_LT(e.max, tolerance) << name << " offset " << offset;
      const std::optional<OutputReport::ValueError> error = solid_atlas_error(s, r);
      ASSERT_TRUE(error.has_value());
      EXPECT_LT(error->max_abs, tolerance);
      EXPECT_GT(error->count, 0u);
    }
  }
}

// The host's half made ahead (prepare_solid_atlas, as a bake does while the device starts) gives the
// same texels and checks as the one bake_solid_atlas makes itself; bins made for other options are
// refused, not used.
TEST_F(SolidTest, AtlasPreparedAheadGivesTheSameMap) {
  test::TempDir dir;
  const Scene scene = load_scene(quad_at(dir, 1e5), {});
  const PatternParams k{9, 1, 1, {0, 0, 0}, 6, false};
  const ResolvedSolid s = resolve("turbulence", k);
  SolidAtlasJob job = atlas_job(scene, s, 40, 24);
  job.samples = 4;
  job.max_band_texels = 40 * 8;  // several bands
  const SolidAtlasResult own = bake_solid_atlas(*context_, job);
  SolidAtlasInputs inputs = prepare_solid_atlas(job);
  ASSERT_EQ(inputs.triangles.size(), 2u);
  job.inputs = &inputs;
  const SolidAtlasResult prepared = bake_solid_atlas(*context_, job);
  ASSERT_EQ(prepared.map.texels.size(), own.map.texels.size());
  EXPECT_EQ(std::memcmp(prepared.map.texels.data(), own.map.texels.data(), own.map.texels.size() * sizeof(float)), 0);
  EXPECT_EQ(prepared.map.stats.covered_texels, 40u * 24u);
  ASSERT_EQ(prepared.checks.size(), own.checks.size());
  ASSERT_FALSE(own.checks.empty());
  for (std::size_t i = 0; i < own.checks.size(); ++i) {
    EXPECT_EQ(prepared.checks[i].point, own.checks[i].point);
    EXPECT_EQ(prepared.checks[i].value, own.checks[i].value);
    EXPECT_EQ(prepared.checks[i].written, own.checks[i].written);
    EXPECT_EQ(prepared.checks[i].cpu, own.checks[i].cpu);
  }

  SolidAtlasJob other = atlas_job(scene, s, 40, 24);  // one sample: not what the bins were made for
  SolidAtlasJob four = other;
  four.samples = 4;
  SolidAtlasInputs stale = prepare_solid_atlas(four);
  other.inputs = &stale;
  try {
    (void)bake_solid_atlas(*context_, other);
    ADD_FAILURE() << "bins of another sample count were used";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().code, ErrorCode::internal);
  }
}

// Without padding an atlas's rows go to the band sink as the bands finish, whole and in order (the
// bands no triangle touches as zeros): the texels, coverage and checks of the kept map, which the sink
// leaves empty.
TEST_F(SolidTest, AtlasRowsStreamedAsTheBandsFinish) {
  test::TempDir dir;
  test::GltfBuilder b = test::GltfBuilder::quad();
  const std::vector<float> island = {0.25f, 0.375f, 0.75f, 0.375f, 0.75f, 0.625f, 0.25f, 0.625f};  // rows 24..39 of 64
  b.primitive()["attributes"]["TEXCOORD_1"] = b.add_accessor(b.add_view(island), 5126, 4, "VEC2");
  b.write_gltf(dir / "island.gltf");
  SceneOptions options;
  options.uv_set = 1;
  const Scene scene = load_scene(dir / "island.gltf", options);
  const ResolvedSolid s = resolve("marble", {3, 1, 2, {0, 0, 0}, 4, false}, "marble");
  const int W = 48, H = 64;
  SolidAtlasJob job = atlas_job(scene, s, W, H);
  job.samples = 4;
  job.max_band_texels = W * 8;  // bands of 8 rows: six of the eight touch no triangle
  const SolidAtlasResult kept = bake_solid_atlas(*context_, job);
  const std::size_t floats = std::size_t(kept.map.floats_per_texel);
  ASSERT_EQ(floats, 4u);  // the mask and RGB
  std::vector<float> rows(kept.map.texels.size(), NAN);
  int next = 0;
  job.band_sink = [&](int y0, int n, const float* texels) {
    EXPECT_EQ(y0, next);
    ASSERT_LE(y0 + n, H);
    std::memcpy(rows.data() + std::size_t(y0) * W * floats, texels, std::size_t(n) * W * floats * sizeof(float));
    next = y0 + n;
  };
  const SolidAtlasResult sunk = bake_solid_atlas(*context_, job);
  EXPECT_EQ(next, H);
  EXPECT_TRUE(sunk.map.texels.empty());
  EXPECT_EQ(std::memcmp(rows.data(), kept.map.texels.data(), rows.size() * sizeof(float)), 0);
  EXPECT_EQ(sunk.map.stats.covered_texels, kept.map.stats.covered_texels);
  EXPECT_EQ(kept.map.stats.covered_texels, std::uint64_t(24 * 16));
  EXPECT_EQ(rows[(std::size_t(30) * W + 24) * floats + KILN_SOLID_MASK_CHANNEL], 1.0f);
  EXPECT_EQ(rows[(std::size_t(2) * W + 24) * floats + KILN_SOLID_MASK_CHANNEL], 0.0f);
  ASSERT_EQ(sunk.checks.size(), kept.checks.size());
  ASSERT_FALSE(kept.checks.empty());
  for (std::size_t i = 0; i < kept.checks.size(); ++i) {
    EXPECT_EQ(sunk.checks[i].written, kept.checks[i].written);
    const std::size_t at = (std::size_t(kept.checks[i].y) * W + std::size_t(kept.checks[i].x)) * floats;
    EXPECT_EQ(kept.checks[i].written[0], kept.map.texels[at + KILN_SOLID_VALUE_CHANNEL]) << "the texel's mean";
  }
  const auto a = solid_atlas_error(s, kept), c = solid_atlas_error(s, sunk);
  ASSERT_TRUE(a && c);
  EXPECT_EQ(a->max_abs, c->max_abs);
  EXPECT_LT(c->max_abs, 2e-4);
}

// A padded atlas streams too (padding up to kMaxStreamedPadding): its rows wait in a ring until the bands
// below them have finished and their window's padding ran. The rows the sink gets are the whole-map
// padding's, bit for bit, and the padding is the conventions' (a background texel takes a value exactly
// where a covered texel lies within `padding`), whether the ring wraps (a tall image in short bands) or
// holds the image (one band), for paddings of a texel up to the largest the sink takes, sides that are no
// multiple of the tile, bands shorter than a tile, 4 samples, images with nothing or everything covered,
// and a caller's prepared memory as the ring.
TEST_F(SolidTest, AtlasPaddedRowsStreamedMatchTheWholeMap) {
  test::TempDir dir;
  test::GltfBuilder b = test::GltfBuilder::quad();
  // UV set 1: a slanted quad (background along every side, edges at every angle); 2: a band across the
  // whole width whose middle rows no padding reaches (the windows' runs of rows to pad split around
  // them); 3: the whole texture; 4: outside it (nothing covered).
  const std::vector<float> slanted = {0.15f, 0.1f, 0.85f, 0.3f, 0.7f, 0.85f, 0.3f, 0.7f};
  const std::vector<float> band = {0.0f, 0.2f, 1.0f, 0.2f, 1.0f, 0.8f, 0.0f, 0.8f};
  const std::vector<float> whole = {0.0f, 0.0f, 1.0f, 0.0f, 1.0f, 1.0f, 0.0f, 1.0f};
  const std::vector<float> outside = {2.0f, 2.0f, 3.0f, 2.0f, 3.0f, 3.0f, 2.0f, 3.0f};
  b.primitive()["attributes"]["TEXCOORD_1"] = b.add_accessor(b.add_view(slanted), 5126, 4, "VEC2");
  b.primitive()["attributes"]["TEXCOORD_2"] = b.add_accessor(b.add_view(band), 5126, 4, "VEC2");
  b.primitive()["attributes"]["TEXCOORD_3"] = b.add_accessor(b.add_view(whole), 5126, 4, "VEC2");
  b.primitive()["attributes"]["TEXCOORD_4"] = b.add_accessor(b.add_view(outside), 5126, 4, "VEC2");
  b.write_gltf(dir / "island.gltf");
  const ResolvedSolid s = resolve("turbulence", {3, 1, 1, {0, 0, 0}, 4, false});
  struct Case {
    int uv_set, padding, width, height, band_rows, samples = 1;
    bool wraps = true, prepared = false;
  };
  const Case cases[] = {
      {1, 3, 40, 256, 8},
      {1, 16, 40, 256, 8, 1, true, true},
      {1, kMaxStreamedPadding, 40, 200, 16},
      {1, 16, 40, 64, 64, 1, false},  // one band: the ring is the image
      {1, 1, 40, 96, 3},              // bands shorter than a tile
      {1, 16, 37, 203, 3, 4},         // and a spread of 2 tiles, 4 samples, sides no multiple of 8
      {1, 16, 40, 20, 8, 1, false},   // shorter than twice the padding
      {2, 3, 40, 256, 8},
      {2, 5, 33, 509, 16, 1, true, true},
      {3, 8, 40, 256, 8},  // everything covered: nothing to pad
      {4, 8, 40, 256, 8},  // nothing covered
  };
  for (const Case& c : cases) {
    SCOPED_TRACE("UV set " + std::to_string(c.uv_set) + ", padding " + std::to_string(c.padding) + ", " +
                 std::to_string(c.width) + "x" + std::to_string(c.height) + " in bands of " + std::to_string(c.band_rows) +
                 " rows, " + std::to_string(c.samples) + " samples");
    SceneOptions options;
    options.uv_set = c.uv_set;
    const Scene scene = load_scene(dir / "island.gltf", options);
    const int W = c.width, H = c.height;
    SolidAtlasJob job = atlas_job(scene, s, W, H);
    job.padding = c.padding;
    job.samples = c.samples;
    job.max_band_texels = std::int64_t(W) * c.band_rows;
    const SolidAtlasResult kept = bake_solid_atlas(*context_, job);
    const std::size_t floats = std::size_t(kept.map.floats_per_texel);
    ASSERT_EQ(kept.map.texels.size(), std::size_t(W) * H * floats);

    FrameOptions frame;
    frame.width = W;
    frame.height = H;
    frame.padding = c.padding;
    frame.max_band_texels = job.max_band_texels;
    const std::size_t ring = streamed_ring_floats(frame, int(floats));
    EXPECT_EQ(ring < kept.map.texels.size(), c.wraps) << ring;
    TexelVector prepared;
    const float* prepared_data = nullptr;
    if (c.prepared) {
      prepared = touched_texels(ring);
      prepared_data = prepared.data();
      job.prepared_map = &prepared;
    }
    std::vector<float> rows(kept.map.texels.size(), NAN);
    int next = 0;
    job.band_sink = [&](int y0, int n, const float* texels) {
      EXPECT_EQ(y0, next);
      ASSERT_LE(y0 + n, H);
      if (prepared_data) {  // the rows come from the prepared memory
        EXPECT_GE(texels, prepared_data);
        EXPECT_LE(texels + std::size_t(n) * W * floats, prepared_data + ring);
      }
      std::memcpy(rows.data() + std::size_t(y0) * W * floats, texels, std::size_t(n) * W * floats * sizeof(float));
      next = y0 + n;
    };
    const SolidAtlasResult sunk = bake_solid_atlas(*context_, job);
    EXPECT_EQ(next, H);
    EXPECT_TRUE(sunk.map.texels.empty());
    if (c.prepared) {
      EXPECT_TRUE(prepared.empty()) << "the prepared memory became the ring";
    }
    EXPECT_EQ(std::memcmp(rows.data(), kept.map.texels.data(), rows.size() * sizeof(float)), 0);
    EXPECT_EQ(sunk.map.stats.covered_texels, kept.map.stats.covered_texels);

    // The padding as the conventions have it: a background texel takes a value (mask 0, value not 0)
    // exactly where a covered texel lies within `padding` of it (between texel centres).
    auto covered = [&](int x, int y) { return rows[(std::size_t(y) * W + x) * floats + KILN_SOLID_MASK_CHANNEL] > 0.0f; };
    std::size_t padded = 0, background = 0, inside = 0;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        if (covered(x, y)) {
          ++inside;
          continue;
        }
        bool near = false;
        for (int dy = -c.padding; dy <= c.padding && !near; ++dy)
          for (int dx = -c.padding; dx <= c.padding && !near; ++dx)
            near = dx * dx + dy * dy <= c.padding * c.padding && x + dx >= 0 && x + dx < W && y + dy >= 0 && y + dy < H &&
                   covered(x + dx, y + dy);
        const bool took = rows[(std::size_t(y) * W + x) * floats + KILN_SOLID_VALUE_CHANNEL] != 0.0f;
        EXPECT_EQ(took, near) << "texel (" << x << ", " << y << ")";
        padded += took;
        background += !took;
      }
    if (c.uv_set == 3) {
      EXPECT_EQ(inside, std::size_t(W) * H);
    } else if (c.uv_set == 4) {
      EXPECT_EQ(inside, 0u);
      EXPECT_EQ(padded, 0u);
    } else {
      EXPECT_GT(padded, 0u);
      EXPECT_GT(inside, 0u);
    }
  }
}

TEST_F(SolidTest, AtlasSamplesAverageThePattern) {
  test::TempDir dir;
  const Scene scene = load_scene(quad_at(dir, 1e5), {});
  const PatternParams k{9, 1, 1, {0, 0, 0}, 6, false};
  const ResolvedSolid s = resolve("turbulence", k);
  SolidAtlasJob job = atlas_job(scene, s, 32, 32);
  job.samples = 4;
  const SolidAtlasResult r = bake_solid_atlas(*context_, job);
  double worst = 0;
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 32; ++i) {
      double mean = 0;
      for (int b = 0; b < 2; ++b)
        for (int a = 0; a < 2; ++a) {
          const double u = (i + (a + 0.5) / 2) / 32, v = (j + (b + 0.5) / 2) / 32;
          mean += 0.25 * test::ref_pattern("turbulence", k, 1e5 + u, 1e5 + 1 - v, 1e5);
        }
      worst = std::max(worst, std::fabs(r.map.texels[(std::size_t(j) * 32 + i) * std::size_t(r.map.floats_per_texel) + KILN_SOLID_VALUE_CHANNEL] - mean));
    }
  EXPECT_LT(worst, 1e-4);
}

// The octave loop unrolled or not (solid_unrolls_octaves decides by octaves x samples): the same
// operations, so the same bits, for turbulence (--abs) and marble with a colour table, one and four
// samples a texel; and the decision at its limit.
TEST_F(SolidTest, UnrolledOctavesGiveTheSameTexels) {
  EXPECT_TRUE(solid_unrolls_octaves(16, 1));
  EXPECT_TRUE(solid_unrolls_octaves(6, 4));
  EXPECT_FALSE(solid_unrolls_octaves(7, 4));
  EXPECT_FALSE(solid_unrolls_octaves(3, 9));
  test::TempDir dir;
  const Scene scene = load_scene(quad_at(dir, 1e3), {});
  struct Case {
    const char* pattern;
    PatternParams k;
    const char* colors;
    int samples;
  };
  const Case cases[] = {{"turbulence", {5, 1, 1, {0.1, 0.2, 0.3}, 7, true}, "", 1},
                        {"marble", {4, 2, 3, {0, 0, 0}, 6, false}, "marble", 4}};
  for (const Case& c : cases) {
    const ResolvedSolid s = resolve(c.pattern, c.k, c.colors);
    std::vector<float> texels[2];
    for (int unroll = 0; unroll < 2; ++unroll) {
      SolidAtlasJob job = atlas_job(scene, s, 48, 48);
      job.samples = c.samples;
      job.unroll_octaves = unroll;
      const SolidAtlasResult r = bake_solid_atlas(*context_, job);
      texels[unroll].assign(r.map.texels.begin(), r.map.texels.end());
      const std::optional<OutputReport::ValueError> error = solid_atlas_error(s, r);
      ASSERT_TRUE(error.has_value()) << c.pattern;
      EXPECT_LT(error->max_abs, 2e-3) << c.pattern;  // and right: against the CPU reference
      EXPECT_GT(error->count, 0u);
    }
    ASSERT_EQ(texels[0].size(), texels[1].size());
    EXPECT_EQ(0, std::memcmp(texels[0].data(), texels[1].data(), texels[0].size() * sizeof(float))) << c.pattern;
  }
}

// The atlas's parameters (--frequency, --noise-frequency, --amplitude, --phase) are push constants: a
// bake with new values compiles no pipeline (after the first non-zero phase: a zero phase is its own
// pipeline, which folds it away), and each bake is right for its values, against the CPU reference.
TEST_F(SolidTest, AtlasParametersArePushedNotCompiled) {
  test::TempDir dir;
  const Scene scene = load_scene(quad_at(dir, 1e3), {});
  const auto bake = [&](const ResolvedSolid& s) {
    const SolidAtlasJob job = atlas_job(scene, s, 40, 40);
    const SolidAtlasResult r = bake_solid_atlas(*context_, job);
    const std::optional<OutputReport::ValueError> error = solid_atlas_error(s, r);
    EXPECT_TRUE(error.has_value());
    if (error) {
      EXPECT_LT(error->max_abs, 2e-3);
      EXPECT_GT(error->count, 0u);
    }
    return std::vector<float>(r.map.texels.begin(), r.map.texels.end());
  };
  for (const char* name : {"turbulence", "marble", "wood", "noise"}) {
    const PatternParams first{4, 1, 3, {0.5, 0.25, 0.125}, 5, false};
    const std::vector<float> a = bake(resolve(name, first));
    const std::size_t pipelines = context_->pipelines_created();
    const PatternParams others[] = {{5, 1, 3, {0.5, 0.25, 0.125}, 5, false},
                                    {4, 2.5, 3, {0.5, 0.25, 0.125}, 5, false},
                                    {4, 1, 0.75, {0.5, 0.25, 0.125}, 5, false},
                                    {4, 1, 3, {-7.5, 300.25, 1e4}, 5, false}};
    // noise and turbulence read f and phi only; marble and wood g and A too (docs/conventions.md).
    const bool reads_g_and_a = std::string(name) == "marble" || std::string(name) == "wood";
    for (const PatternParams& k : others) {
      const std::vector<float> b = bake(resolve(name, k));
      if (reads_g_and_a || (k.g == first.g && k.A == first.A)) {
        EXPECT_NE(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float))) << name << ": the new value reached the shader";
      }
    }
    EXPECT_EQ(context_->pipelines_created(), pipelines) << name << ": new parameter values compiled a pipeline";
  }
}

// The volume pushes the pattern's parameters too: a new f, g, A or phase compiles no pipeline when the
// column plan (specialized on g times the z step: which octaves blend or load once a block) stays the
// same, and each volume is right against the double reference (docs/benchmarks.md, "Parameters pushed").
TEST_F(SolidTest, VolumeParametersArePushedNotCompiled) {
  const std::array<int, 3> n = {16, 16, 8};
  const double side = 2.0, offset = 1e3;
  const std::array<double, 6> bounds = {offset, offset, offset, offset + side, offset + side, offset + side};
  for (const char* name : {"marble", "turbulence", "wood"}) {
    SCOPED_TRACE(name);
    const PatternParams first{4, 1, 3, {0.5, 0.25, 0.125}, 5, false};
    SolidVolumeStats first_stats;
    const std::vector<float> a = volume(resolve(name, first), n, bounds, 0, &first_stats);
    const std::size_t pipelines = context_->pipelines_created();
    // The same column plan for every one: g (marble, wood) or f (turbulence) moves by less than the
    // margins of the octaves' thresholds.
    const bool turbulence = std::string(name) == "turbulence";
    const PatternParams others[] = {{turbulence ? 4.01 : 5.5, 1, 3, {0.5, 0.25, 0.125}, 5, false},
                                    {4, turbulence ? 1 : 0.99, 3, {0.5, 0.25, 0.125}, 5, false},
                                    {4, 1, 0.75, {0.5, 0.25, 0.125}, 5, false},
                                    {4, 1, 3, {-7.5, 300.25, 1e4}, 5, false}};
    for (const PatternParams& k : others) {
      SolidVolumeStats stats;
      const std::vector<float> b = volume(resolve(name, k), n, bounds, 0, &stats);
      EXPECT_EQ(stats.block_octaves, first_stats.block_octaves);
      EXPECT_EQ(stats.window_octaves, first_stats.window_octaves);
      const Figure e = compare(b, name, k, offset, side);
      EXPECT_LT(e.max, 2e-3) << "f " << k.f << " g " << k.g << " A " << k.A << " phase " << k.phase[0];
      EXPECT_LT(stats.error.max_abs, 2e-3);
      // Turbulence reads neither g nor A (docs/conventions.md): the same voxels when only they change.
      if (!turbulence || k.f != first.f || k.phase != first.phase) {
        EXPECT_NE(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)))
            << "the new value reached the shader: f " << k.f << " g " << k.g << " A " << k.A;
      }
    }
    EXPECT_EQ(context_->pipelines_created(), pipelines) << "new parameter values compiled a pipeline";
  }
}

// The device's check records (a lattice of every KILN_SOLID_CHECK_EVERY-th texel, in a tail after each
// band's texels, at a 16-byte boundary) reach the CPU check whole: every lattice texel once, at its own
// point, whatever rows the bands start at, for texels of 2, 4 and 5 floats (1, 3 and 4 channels) and an
// odd width (so that a band's texels end off the boundary); and the bands change no texel.
TEST_F(SolidTest, AtlasCheckCoversTheLatticeInEveryBand) {
  test::TempDir dir;
  const Scene scene = load_scene(quad_at(dir, 1e3), {});
  const auto rgba_file = dir.path() / "rgba_table.txt";
  std::ofstream(rgba_file) << "0.0 1 0 0 0\n0.25 0 1 0 0.5\n1.0 0 0 1 1\n";
  struct Case {
    const char* pattern;
    std::string colors;
    int channels, width;
  };
  for (const Case& k : {Case{"marble", "marble", 3, 64}, Case{"turbulence", "", 1, 61}, Case{"ramp", rgba_file.string(), 4, 61}}) {
    SCOPED_TRACE(k.pattern);
    SolidOptions o;
    o.pattern = k.pattern;
    o.colors = k.colors;
    o.frequency = 4;
    const ResolvedSolid s = resolve_solid(o, {});
    ASSERT_EQ(s.channels, k.channels);
    const int W = k.width, H = 50;
    const std::size_t floats = 1 + std::size_t(k.channels);
    const std::size_t lattice = std::size_t((W + 6) / 7) * std::size_t((H + 6) / 7);
    TexelVector one_band;
    for (const std::int64_t band_texels : {std::int64_t(0), std::int64_t(W) * 10, std::int64_t(W) * 3}) {
      SolidAtlasJob job = atlas_job(scene, s, W, H);
      job.max_band_texels = band_texels;
      const SolidAtlasResult r = bake_solid_atlas(*context_, job);
      ASSERT_EQ(std::size_t(r.map.floats_per_texel), floats);
      ASSERT_EQ(r.checks.size(), lattice) << "bands of " << band_texels / W << " rows";
      std::vector<int> seen(std::size_t(W) * H, 0);
      for (const SolidCheckPoint& c : r.checks) {
        // The texel whose centre the point is: the anchor in double plus float offsets along the edges,
        // within 1e-6 of it (a texel is 1/W).
        const int i = int(std::lround((c.point.x - 1e3) * W - 0.5)), j = int(std::lround((1e3 + 1 - c.point.y) * H - 0.5));
        ASSERT_TRUE(i >= 0 && i < W && j >= 0 && j < H);
        EXPECT_NEAR(c.point.x, 1e3 + (i + 0.5) / W, 1e-6);
        EXPECT_NEAR(c.point.y, 1e3 + 1 - (j + 0.5) / H, 1e-6);
        EXPECT_TRUE(i % 7 == 0 && j % 7 == 0) << "texel " << i << "," << j << " is not on the lattice";
        EXPECT_EQ(++seen[std::size_t(j) * W + std::size_t(i)], 1) << "texel " << i << "," << j << " twice";
        const float* t = r.map.texels.data() + (std::size_t(j) * W + std::size_t(i)) * floats;
        for (int ch = 0; ch < k.channels; ++ch)
          EXPECT_EQ(c.value[std::size_t(ch)], t[1 + ch]) << "texel " << i << "," << j << " channel " << ch;
      }
      const std::optional<OutputReport::ValueError> error = solid_atlas_error(s, r);
      ASSERT_TRUE(error.has_value());
      EXPECT_EQ(error->count, std::size_t(k.channels) * lattice);
      EXPECT_LT(error->max_abs, 2e-3);
      if (band_texels == 0) {
        one_band = r.map.texels;
      } else {
        ASSERT_EQ(r.map.texels.size(), one_band.size());
        EXPECT_EQ(std::memcmp(r.map.texels.data(), one_band.data(), one_band.size() * sizeof(float)), 0);
      }
    }
  }
}

TEST_F(SolidTest, ObjectSpaceAndTransformPinThePattern) {
  test::TempDir dir;
  // In object space the node's translation does not move the pattern; --transform does.
  const PatternParams k{4, 1, 1, {0, 0, 0}, 6, false};
  SolidOptions o;
  o.pattern = "noise";
  o.frequency = 4;
  o.space = SolidSpace::object;
  o.transform = {2, 0, 0, 10, 0, 2, 0, 20, 0, 0, 2, 30, 0, 0, 0, 1};  // scale 2, then translate (10, 20, 30)
  const ResolvedSolid s = resolve_solid(o, {});
  const Scene scene = load_scene(quad_at(dir, 1e6), {});
  const SolidAtlasJob job = atlas_job(scene, s, 16, 16);
  const SolidAtlasResult r = bake_solid_atlas(*context_, job);
  double worst = 0;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 16; ++i) {
      const double u = (i + 0.5) / 16, v = (j + 0.5) / 16;
      const double want = test::ref_pattern("noise", k, 2 * u + 10, 2 * (1 - v) + 20, 30);
      worst = std::max(worst, std::fabs(r.map.texels[(std::size_t(j) * 16 + i) * std::size_t(r.map.floats_per_texel) + KILN_SOLID_VALUE_CHANNEL] - want));
    }
  EXPECT_LT(worst, 1e-5);
}

// A bake cancelled after its first output (the atlas) is finished replaces none of its outputs: the
// finished files stay unnamed until the bake's end, when all are put in place (ScopedCommit).
TEST_F(SolidTest, ACancelledBakeReplacesNoneOfItsOutputs) {
  test::TempDir dir;
  const auto mesh = quad_at(dir, 0.5);
  ASSERT_TRUE(write_file_atomically(dir / "s.exr", "old atlas"));
  ASSERT_TRUE(write_file_atomically(dir / "v.exr", "old volume"));
  const std::vector<std::string> before = dir.entries();
  BakeRequest r;
  r.mesh_path = mesh;
  r.solid_path = dir / "s.exr";
  r.volume_path = dir / "v.exr";
  r.volume_resolution = {8, 8, 4};
  r.output_width = r.output_height = 32;
  bool atlas_done = false;
  auto result = bake(r, [&](std::string_view stage, double) {
    if (stage == "volume") atlas_done = true;  // the atlas stage ran (and wrote) before the volume's
    return stage != "volume";
  });
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().code, ErrorCode::cancelled);
  EXPECT_TRUE(atlas_done);
  EXPECT_EQ(dir.entries(), before);  // nothing new, no temporary left
  EXPECT_EQ(test::read_file(dir / "s.exr"), "old atlas");
  EXPECT_EQ(test::read_file(dir / "v.exr"), "old volume");
  // Uncancelled, both are replaced.
  auto done = bake(r);
  ASSERT_TRUE(done) << done.error().describe();
  EXPECT_EQ(dir.entries(), before);
  EXPECT_NE(test::read_file(dir / "s.exr"), "old atlas");
  EXPECT_NE(test::read_file(dir / "v.exr"), "old volume");
}

TEST_F(SolidTest, BakesAreDeterministic) {
  test::TempDir dir;
  const auto mesh = quad_at(dir, 123.25);
  std::string first;
  for (int run = 0; run < 2; ++run) {
    BakeRequest r;
    r.mesh_path = mesh;
    r.solid_path = dir / ("s" + std::to_string(run) + ".exr");
    r.volume_path = dir / ("v" + std::to_string(run) + ".exr");
    r.volume_resolution = {16, 8, 4};
    r.solid.pattern = "wood";
    r.solid.colors = "wood";
    r.output_width = r.output_height = 64;
    r.samples = 4;
    r.max_band_texels = run == 0 ? 0 : 64 * 8;  // other bands, same bytes
    auto result = bake(r);
    ASSERT_TRUE(result) << result.error().describe();
    const std::string bytes = test::read_file(r.solid_path) + test::read_file(r.volume_path);
    if (run == 0) {
      first = bytes;
    } else {
      EXPECT_TRUE(bytes == first);
    }
  }
}

}  // namespace
}  // namespace kiln
