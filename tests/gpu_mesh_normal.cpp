// Device tests of mesh normal maps (src/mesh_normal.cpp, compute/mesh_normal.comp): the device against
// the independent CPU reference (tests/normal_reference.cpp) for every option at small sizes, and the
// device against the exact bump normal of analytic heights on a UV sphere and a mirrored torus at 1024²
// (docs/conventions.md, "Normal maps on a mesh"; the thresholds are issue 4's). Every bake runs with
// validation on and a test fails on any validation message.
#include <gtest/gtest.h>

#include <Imath/half.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat3x3.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <vector>

#include "mesh_frames.h"
#include "mesh_normal.h"
#include "mesh_normal_layout.h"
#include "mesh_shapes.h"
#include "device_test.h"
#include "normal_reference.h"
#include "test_support.h"

namespace kiln {
namespace {

namespace nref = normal_reference;
using test::angle_deg;

// The engine's decode of stored values (docs/conventions.md) to a tangent-space vector.
glm::dvec3 decode(const float* stored, StoredFormat format, Encoding encoding, NormalY y) {
  glm::dvec3 v;
  for (int c = 0; c < 3; ++c) {
    const double x = format == StoredFormat::unorm16 ? stored[c] / 65535.0 : stored[c];
    v[c] = encoding == Encoding::unorm ? 2 * x - 1 : x;
  }
  if (y == NormalY::down) v.y = -v.y;
  return v;
}

struct Figures {
  double mean = 0, p99 = 0, max = 0;
  std::size_t count = 0;
};
Figures figures(std::vector<double> a) {
  Figures f;
  f.count = a.size();
  if (a.empty()) return f;
  for (double x : a) f.mean += x, f.max = std::max(f.max, x);
  f.mean /= double(a.size());
  std::sort(a.begin(), a.end());
  f.p99 = a[std::min(a.size() - 1, std::size_t(std::ceil(0.99 * double(a.size()))) - 1)];
  return f;
}

class MeshNormalTest : public test::DeviceTest {
 protected:

  MeshNormalMap run(const Scene& scene, const std::vector<PrimitiveFrames>& frames, const HeightField* field,
                    std::optional<AnalyticField> analytic, const nref::Options& o, StoredFormat format,
                    std::int64_t band_texels = 0, bool aligned_window = true, bool compact_map = false,
                    int padding = 0) {
    MeshNormalJob job;
    job.scene = &scene;
    job.frames = &frames;
    job.height.field = field;
    job.height.analytic = analytic;
    job.height.width = field ? field->width : o.width;
    job.height.height = field ? field->height : o.height;
    job.height.filter = o.filter;
    job.height.wrap = o.wrap;
    job.height.scale = o.invert ? -o.height_scale : o.height_scale;
    job.width = o.width;
    job.height_texels = o.height;
    job.samples = o.samples;
    job.padding = padding;
    job.compact_map = compact_map;
    job.ts_format = format;
    job.os_format = format;
    job.normal_y = o.normal_y;
    job.encoding = o.encoding;
    job.bitangent = o.bitangent;
    job.max_band_texels = band_texels;
    job.aligned_window = aligned_window;
    job.fuse_coverage = fuse_coverage_;
    return bake_mesh_normals(*context_, job);
  }

  bool fuse_coverage_ = true;  // MeshNormalJob::fuse_coverage of run()

};

struct Case {
  const char* name;
  Filter filter;
  int samples;
  Bitangent bitangent;
  NormalY y;
  Encoding encoding;
  bool analytic;
  bool resample;  // a height map of another size than the output
};

class AgainstReference : public MeshNormalTest, public testing::WithParamInterface<Case> {};

TEST_P(AgainstReference, EveryTexelWithinAHundredthOfADegree) {
  const Case& c = GetParam();
  // A sphere turned and moved by its node (the frames, P_u, P_v and object space all see the transform).
  glm::dmat4 world(1.0);
  world = glm::rotate(world, 0.7, glm::dvec3(0.3, 1.0, 0.2));
  world[3] = glm::dvec4(3.0, -2.0, 5.0, 1.0);
  const Scene scene = test::uv_sphere(12, 7, world);
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  nref::Options o;
  o.width = 61;
  o.height = 37;
  o.samples = c.samples;
  o.filter = c.filter;
  o.bitangent = c.bitangent;
  o.normal_y = c.y;
  o.encoding = c.encoding;
  o.height_scale = 0.02;
  const HeightField heights = test::random_heights(c.resample ? 45 : o.width, c.resample ? 29 : o.height, 7);
  const HeightField* field = c.analytic ? nullptr : &heights;
  const std::optional<AnalyticField> analytic =
      c.analytic ? std::optional<AnalyticField>(AnalyticField::bumps) : std::nullopt;
  // Small bands: the derivative windows and band seams are exercised.
  const MeshNormalMap device = run(scene, frames, field, analytic, o, StoredFormat::float32, 61 * 8);
  const std::vector<nref::Texel> expected = nref::bake(scene, frames, field, analytic, o);

  double worst_ts = 0, worst_os = 0;
  std::size_t covered = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const float* t = device.map.texels.data() + i * std::size_t(device.map.floats_per_texel);
    const float mask = t[KILN_MN_MASK_CHANNEL] - 2.0f * std::floor(t[KILN_MN_MASK_CHANNEL] / 2.0f);
    ASSERT_NEAR(mask, expected[i].mask, 1e-6) << "texel " << i;
    if (expected[i].mask == 0) continue;
    ++covered;
    const glm::dvec3 ts = decode(t, StoredFormat::float32, c.encoding, c.y);
    worst_ts = std::max(worst_ts, angle_deg(ts, glm::dvec3(expected[i].ts[0], expected[i].ts[1], expected[i].ts[2])));
    const glm::dvec3 os = decode(t + KILN_MN_OS_CHANNEL, StoredFormat::float32, Encoding::unorm, NormalY::up);
    worst_os = std::max(worst_os, angle_deg(os, glm::dvec3(expected[i].os[0], expected[i].os[1], expected[i].os[2])));
  }
  EXPECT_GT(covered, expected.size() / 2);
  EXPECT_EQ(device.stats.covered_texels, covered);
  // float32 on the device against double: the height differences of a random field lose the most.
  EXPECT_LT(worst_ts, 0.01) << c.name;
  EXPECT_LT(worst_os, 0.01) << c.name;
  EXPECT_EQ(device.stats.singular_bump_texels, 0u);
  EXPECT_LT(device.stats.ts_loss.max_deg, 1e-4);  // float files lose (almost) nothing
}

INSTANTIATE_TEST_SUITE_P(
    Options, AgainstReference,
    testing::Values(Case{"central", Filter::central, 1, Bitangent::vertex, NormalY::up, Encoding::unorm, false, false},
                    Case{"sobel_pixel", Filter::sobel, 1, Bitangent::pixel, NormalY::up, Encoding::unorm, false, false},
                    Case{"scharr_down_signed", Filter::scharr, 1, Bitangent::vertex, NormalY::down,
                         Encoding::signed_values, false, false},
                    Case{"prewitt_4", Filter::prewitt, 4, Bitangent::vertex, NormalY::up, Encoding::unorm, false, false},
                    Case{"central4_9", Filter::central4, 9, Bitangent::pixel, NormalY::down, Encoding::unorm, false, false},
                    Case{"central6_analytic", Filter::central6, 1, Bitangent::vertex, NormalY::up, Encoding::unorm, true,
                         false},
                    Case{"central_resampled_16", Filter::central, 16, Bitangent::vertex, NormalY::up, Encoding::unorm,
                         false, true},
                    Case{"sobel_resampled_analytic", Filter::sobel, 4, Bitangent::pixel, NormalY::up, Encoding::signed_values,
                         true, false}),
    [](const testing::TestParamInfo<Case>& p) { return std::string(p.param.name); });

// At the height map's own size, 4 and 16 samples read the 3 x 3 window around each texel once; the
// general per-sample path must give the same bits (and the figures the same values).
TEST_F(MeshNormalTest, AlignedWindowGivesTheSameBits) {
  const Scene scene = test::uv_sphere(12, 7, glm::dmat4(1.0));
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  const HeightField heights = test::random_heights(53, 41, 11);
  for (auto [samples, filter] : {std::pair{4, Filter::central}, std::pair{16, Filter::central6}}) {
    nref::Options o;
    o.width = 53;
    o.height = 41;
    o.samples = samples;
    o.filter = filter;
    o.height_scale = 0.02;
    const MeshNormalMap aligned = run(scene, frames, &heights, std::nullopt, o, StoredFormat::float32, 53 * 8, true);
    const MeshNormalMap general = run(scene, frames, &heights, std::nullopt, o, StoredFormat::float32, 53 * 8, false);
    EXPECT_TRUE(aligned.map.texels == general.map.texels) << "samples " << samples << " filter " << int(filter);
    EXPECT_EQ(aligned.stats.ts_loss.mean_deg, general.stats.ts_loss.mean_deg);
    EXPECT_EQ(aligned.stats.discretization.mean_deg, general.stats.discretization.mean_deg);
    EXPECT_GT(aligned.stats.covered_texels, 1000u);
  }
}

// The fused pass takes its barycentrics from the coverage walk's edge functions and the rasterizer's
// |1 / 2A| (every triangle small); with the coverage pass it loads the setups: the same bits, on a
// sphere and on a torus whose mirrored half has clockwise UV triangles.
TEST_F(MeshNormalTest, WalkEdgesGiveTheSetupsBarycentrics) {
  const Scene sphere = test::uv_sphere(12, 7, glm::dmat4(1.0)), torus = test::mirrored_torus(16, 8);
  const HeightField heights = test::random_heights(53, 41, 11);
  for (const Scene* scene : {&sphere, &torus})
    for (int samples : {1, 4}) {
      const std::vector<PrimitiveFrames> frames = corner_frames(*scene, true);
      nref::Options o;
      o.width = 53;
      o.height = 41;
      o.samples = samples;
      o.height_scale = 0.02;
      fuse_coverage_ = true;
      const MeshNormalMap fused = run(*scene, frames, &heights, std::nullopt, o, StoredFormat::float32, 53 * 8);
      fuse_coverage_ = false;
      const MeshNormalMap separate = run(*scene, frames, &heights, std::nullopt, o, StoredFormat::float32, 53 * 8);
      const std::string what = scene->file + ", samples " + std::to_string(samples);
      EXPECT_TRUE(fused.stats.raster.all_small) << what;
      EXPECT_TRUE(fused.map.texels == separate.map.texels) << what;
      EXPECT_EQ(fused.stats.ts_loss.mean_deg, separate.stats.ts_loss.mean_deg) << what;
      EXPECT_GT(fused.stats.covered_texels, 1000u) << what;
    }
  fuse_coverage_ = true;
}

// One right triangle whose UVs span [0, extent] in the texture's top-left corner: most of the atlas's
// tiles are touched by no triangle.
Scene corner_triangle(double extent) {
  Scene scene;
  scene.file = "corner triangle";
  ScenePrimitive p;
  p.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  p.normals.assign(3, glm::dvec3(0, 0, 1));
  p.uvs = {{0.0, 0.0}, {extent, 0.0}, {0.0, extent}};
  p.indices = {0, 1, 2};
  p.mode = "triangles";
  scene.primitives.push_back(std::move(p));
  scene.triangles = 1;
  return scene;
}

// Background (docs/conventions.md): an uncovered texel holds +z encoded ((0.5, 0.5, 1) unorm, (0, 0, 1)
// signed) and 0 in object space, whether its tile was dispatched (the shader writes it) or no triangle
// touches its tile (the stage fills it), in every stored format.
TEST_F(MeshNormalTest, BackgroundIsTheSameInEveryTile) {
  const Scene scene = corner_triangle(0.2);
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  struct Variant {
    StoredFormat format;
    Encoding encoding;
    NormalY y;
    float ts[3];
  };
  const Variant variants[] = {
      {StoredFormat::float32, Encoding::unorm, NormalY::up, {0.5f, 0.5f, 1.0f}},
      {StoredFormat::half, Encoding::signed_values, NormalY::down, {0.0f, -0.0f, 1.0f}},
      {StoredFormat::unorm16, Encoding::unorm, NormalY::down, {32768.0f, 32768.0f, 65535.0f}}};
  for (const Variant& v : variants) {
    nref::Options o;
    o.width = 64;
    o.height = 48;
    o.encoding = v.encoding;
    o.normal_y = v.y;
    o.height_scale = 0.02;
    const MeshNormalMap device = run(scene, frames, nullptr, AnalyticField::sines, o, v.format);
    const FrameMap& map = device.map;
    ASSERT_LT(device.stats.raster.tiles_dispatched, device.stats.raster.tiles_total);  // both kinds of tile
    std::size_t background = 0, far = 0;
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < o.width; ++x) {
        const float* t = map.texels.data() + (std::size_t(y) * o.width + x) * std::size_t(map.floats_per_texel);
        if (t[KILN_MN_MASK_CHANNEL] != 0.0f) continue;
        ++background;
        far += x >= 16 || y >= 16;  // beyond the triangle's tiles
        for (int c = 0; c < 3; ++c) {
          ASSERT_EQ(std::bit_cast<std::uint32_t>(t[c]), std::bit_cast<std::uint32_t>(v.ts[c]))
              << "texel " << x << "," << y << " channel " << c << " format " << int(v.format);
          ASSERT_EQ(t[KILN_MN_OS_CHANNEL + c], 0.0f) << "texel " << x << "," << y;
        }
      }
    EXPECT_GT(far, 2000u);
    EXPECT_GT(background - far, 50u);  // uncovered texels of dispatched tiles too
  }
}

// A map of 16-bit codes (MeshNormalJob::compact_map: half bits, or the unorm16 integers) holds exactly
// the values of the float map, padded the same, with the same figures.
TEST_F(MeshNormalTest, CompactMapHoldsTheSameValues) {
  // A sphere, and a triangle in one corner (most tiles not dispatched: their background is packed too).
  const Scene scenes[] = {test::uv_sphere(12, 7, glm::dmat4(1.0)), corner_triangle(0.3)};
  for (const auto& [scene, format] :
       {std::pair{&scenes[0], StoredFormat::half}, std::pair{&scenes[0], StoredFormat::unorm16},
        std::pair{&scenes[1], StoredFormat::half}, std::pair{&scenes[1], StoredFormat::unorm16}}) {
    const std::vector<PrimitiveFrames> frames = corner_frames(*scene, true);
    const HeightField heights = test::random_heights(53, 41, 5);
    nref::Options o;
    o.width = 53;
    o.height = 41;
    o.samples = 4;
    o.height_scale = 0.02;
    for (int padding : {0, 3}) {
      const MeshNormalMap floats = run(*scene, frames, &heights, std::nullopt, o, format, 53 * 8, true, false, padding);
      const MeshNormalMap codes = run(*scene, frames, &heights, std::nullopt, o, format, 53 * 8, true, true, padding);
      ASSERT_TRUE(codes.map.codes);
      ASSERT_FALSE(floats.map.codes);
      ASSERT_EQ(codes.map.floats_per_texel, (floats.map.floats_per_texel + 1) / 2);
      int differ = 0;
      for (std::size_t t = 0; t < std::size_t(o.width) * o.height; ++t) {
        const float* f = floats.map.texels.data() + t * std::size_t(floats.map.floats_per_texel);
        const auto* c = reinterpret_cast<const std::uint16_t*>(codes.map.texels.data() + t * std::size_t(codes.map.floats_per_texel));
        for (int k = 0; k < floats.map.floats_per_texel; ++k) {
          Imath::half h;
          h.setBits(c[k]);
          const bool integer = format == StoredFormat::unorm16 && k != KILN_MN_MASK_CHANNEL;
          const float value = integer ? float(c[k]) : float(h);
          if (std::bit_cast<std::uint32_t>(value) != std::bit_cast<std::uint32_t>(f[k]) && ++differ <= 5)
            ADD_FAILURE() << "texel " << t << " channel " << k << ": " << value << " against " << f[k];
        }
      }
      EXPECT_EQ(differ, 0) << scene->file << " format " << int(format) << " padding " << padding;
      EXPECT_EQ(codes.stats.covered_texels, floats.stats.covered_texels);
      EXPECT_EQ(codes.stats.ts_loss.mean_deg, floats.stats.ts_loss.mean_deg);
      EXPECT_EQ(codes.stats.os_loss.max_deg, floats.stats.os_loss.max_deg);
    }
  }
}

// Round trip against analytic truth (issue 4): decode kiln's map the engine way with the reference's
// MikkTSpace frames (kiln's MikkTSpace agrees with the reference C implementation within 5e-5 degrees,
// tests/unit_tangents.cpp) and compare with the exact bump normal of the analytic height on the same
// mesh, in double.
struct TruthCase {
  const char* name;
  bool torus;
  Bitangent bitangent;
  bool png_height;  // the height through a 16-bit PNG instead of exact float samples
};

class AgainstTruth : public MeshNormalTest, public testing::WithParamInterface<TruthCase> {};

TEST_P(AgainstTruth, SmoothMeshes1024) {
  const TruthCase& c = GetParam();
  const Scene scene = c.torus ? test::mirrored_torus(96, 48) : test::uv_sphere(96, 48);
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  nref::Options o;
  o.width = o.height = 1024;
  o.bitangent = c.bitangent;
  o.height_scale = 0.3;  // slopes up to about 30 degrees on the unit sphere
  o.filter = Filter::central;
  HeightField png;
  if (c.png_height) {
    // The analytic field through 16-bit quantization, as a 16-bit PNG height map holds it.
    png.width = png.height = 1024;
    png.texels.resize(1024 * 1024);
    for (int j = 0; j < 1024; ++j)
      for (int i = 0; i < 1024; ++i)
        png.texels[std::size_t(j) * 1024 + i] =
            float(std::round(evaluate_analytic(AnalyticField::sines, (i + 0.5) / 1024, (j + 0.5) / 1024).h * 65535) /
                  65535.0);
  }
  const MeshNormalMap device =
      run(scene, frames, c.png_height ? &png : nullptr,
          c.png_height ? std::nullopt : std::optional<AnalyticField>(AnalyticField::sines), o, StoredFormat::float32);
  nref::Options exact = o;
  exact.exact = true;
  const std::vector<nref::Texel> truth = nref::bake(scene, frames, nullptr, AnalyticField::sines, exact);

  std::vector<double> ts_errors, os_errors;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i].mask == 0) continue;
    const float* t = device.map.texels.data() + i * std::size_t(device.map.floats_per_texel);
    const glm::dvec3 ts = decode(t, StoredFormat::float32, Encoding::unorm, NormalY::up);
    const double* f = truth[i].frame;
    const glm::dmat3 m(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    ts_errors.push_back(angle_deg(m * ts, glm::dvec3(truth[i].world[0], truth[i].world[1], truth[i].world[2])));
    const glm::dvec3 os = decode(t + KILN_MN_OS_CHANNEL, StoredFormat::float32, Encoding::unorm, NormalY::up);
    os_errors.push_back(angle_deg(os, glm::dvec3(truth[i].os[0], truth[i].os[1], truth[i].os[2])));
  }
  const Figures ts = figures(ts_errors), os = figures(os_errors);
  std::printf("%s: tangent space mean %.5f p99 %.5f max %.5f deg; object space mean %.5f p99 %.5f max %.5f deg\n",
              c.name, ts.mean, ts.p99, ts.max, os.mean, os.p99, os.max);
  const double mean_limit = c.png_height ? 0.05 : 0.01, p99_limit = c.png_height ? 0.5 : 0.1;
  EXPECT_GT(ts.count, 500000u);
  EXPECT_LE(ts.mean, mean_limit);
  EXPECT_LE(ts.p99, p99_limit);
  EXPECT_LE(os.mean, mean_limit);
  EXPECT_LE(os.p99, p99_limit);
  if (!c.png_height) {
    // The report's own figure (computed on the device) tells the same story.
    ASSERT_TRUE(device.stats.ts_truth.has_value());
    EXPECT_NEAR(device.stats.ts_truth->mean_deg, ts.mean, 0.2 * ts.mean + 1e-4);
  }
}

INSTANTIATE_TEST_SUITE_P(Meshes, AgainstTruth,
                         testing::Values(TruthCase{"sphere_vertex", false, Bitangent::vertex, false},
                                         TruthCase{"sphere_pixel", false, Bitangent::pixel, false},
                                         TruthCase{"torus_vertex", true, Bitangent::vertex, false},
                                         TruthCase{"torus_pixel", true, Bitangent::pixel, false},
                                         TruthCase{"sphere_png16", false, Bitangent::vertex, true}),
                         [](const testing::TestParamInfo<TruthCase>& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace kiln
