// Stress tests of mesh normal maps (ctest label `stress`; issue 4): steep slopes, tiny and huge meshes,
// meshes far from the origin, slivers, zero-area triangles, mirrored islands and absurd heights. Each
// asserts that no NaN or Inf reaches the result, and either the error bound the docs state for the
// regime or that the texels are flagged in the report's counts.
#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <numbers>

#include "mesh_frames.h"
#include "mesh_normal.h"
#include "mesh_normal_layout.h"
#include "mesh_shapes.h"
#include "device_test.h"
#include "normal_reference.h"
#include "test_support.h"

namespace kiln {
namespace {

using test::angle_deg;

glm::dvec3 stored_ts(const FrameMap& m, std::size_t i) {
  const float* t = m.texels.data() + i * std::size_t(m.floats_per_texel);
  return {2.0 * t[0] - 1, 2.0 * t[1] - 1, 2.0 * t[2] - 1};
}

bool all_finite(const FrameMap& m) {
  for (float v : m.texels)
    if (!std::isfinite(v)) return false;
  return true;
}

class Stress : public test::DeviceTest {
 protected:
  MeshNormalMap bake(const Scene& scene, const HeightField* field, std::optional<AnalyticField> analytic, int size,
                     double scale, int samples = 1) {
    frames_ = corner_frames(scene, true);
    MeshNormalJob job;
    job.scene = &scene;
    job.frames = &frames_;
    job.height.field = field;
    job.height.analytic = analytic;
    job.height.width = field ? field->width : size;
    job.height.height = field ? field->height : size;
    job.height.scale = scale;
    job.width = job.height_texels = size;
    job.samples = samples;
    job.padding = 0;
    job.ts_format = job.os_format = StoredFormat::float32;
    return bake_mesh_normals(*context_, job);
  }
  std::vector<PrimitiveFrames> frames_;
};

// The bump formula is invariant when the mesh and the height scale grow together: a sphere of radius
// 1e-6 ... 1e6 with a height scale scaled alike gives the same tangent-space map as radius 1.
TEST_F(Stress, TinyAndHugeMeshesGiveTheSameMap) {
  const MeshNormalMap unit = bake(test::uv_sphere(32, 16), nullptr, AnalyticField::sines, 256, 0.3);
  for (double s : {1e-6, 1e-4, 1e4, 1e6}) {
    const MeshNormalMap scaled = bake(test::uv_sphere(32, 16, glm::dmat4(1.0), s), nullptr, AnalyticField::sines, 256, 0.3 * s);
    ASSERT_TRUE(all_finite(scaled.map)) << s;
    double worst = 0;
    for (std::size_t i = 0; i < 256 * 256; ++i) worst = std::max(worst, angle_deg(stored_ts(unit.map, i), stored_ts(scaled.map, i)));
    EXPECT_LT(worst, 1e-3) << "radius " << s;
    std::printf("[ figures ] radius %g: max %.3g deg from the radius-1 map\n", s, worst);
    EXPECT_EQ(scaled.stats.singular_bump_texels, 0u) << s;
    EXPECT_NEAR(scaled.stats.ts_truth->p99_deg, unit.stats.ts_truth->p99_deg, 1e-3) << s;
  }
}

// P_u and P_v come from the primitive's own positions: a node 1e3 ... 1e7 from the origin changes nothing.
TEST_F(Stress, FarFromTheOriginLosesNothing) {
  const MeshNormalMap home = bake(test::uv_sphere(32, 16), nullptr, AnalyticField::bumps, 256, 0.2);
  for (double d : {1e3, 1e5, 1e6, 1e7}) {
    glm::dmat4 world(1.0);
    world[3] = glm::dvec4(d, -d, 0.5 * d, 1.0);
    const MeshNormalMap far = bake(test::uv_sphere(32, 16, world), nullptr, AnalyticField::bumps, 256, 0.2);
    ASSERT_TRUE(all_finite(far.map));
    // Bit-identical normal maps: a translation reaches no attribute of the normal bake.
    for (std::size_t i = 0; i < 256 * 256; ++i)
      for (int c = 0; c < 7; ++c)
        ASSERT_EQ(home.map.texels[i * 7 + std::size_t(c)], far.map.texels[i * 7 + std::size_t(c)])
            << "offset " << d << " texel " << i;
  }
}

// Slopes up to 89.9 degrees on the unit quad (a ramp, on which every filter is exact): the normal is
// right to float precision and nothing overflows.
TEST_F(Stress, SteepSlopes) {
  const Scene quad = unit_quad_scene();
  for (double degrees : {45.0, 80.0, 89.0, 89.9}) {
    const double scale = std::tan(degrees * std::numbers::pi / 180.0);
    const MeshNormalMap m = bake(quad, nullptr, AnalyticField::ramp, 64, scale, 4);
    ASSERT_TRUE(all_finite(m.map));
    const glm::dvec3 expected = glm::normalize(glm::dvec3(-scale, 0, 1));
    double worst = 0;
    for (std::size_t i = 0; i < 64 * 64; ++i) worst = std::max(worst, angle_deg(stored_ts(m.map, i), expected));
    EXPECT_LT(worst, 1e-3) << degrees;
    EXPECT_LT(m.stats.ts_truth->max_deg, 1e-3) << degrees;
  }
}

// Needle and sliver triangles (a fan of 200 slivers over the quad) against the CPU reference; and
// triangles of zero area but non-zero UV area keep the smooth normal, flagged in the counts.
TEST_F(Stress, SliversAndZeroAreaTriangles) {
  Scene scene = unit_quad_scene();
  ScenePrimitive& p = scene.primitives[0];
  p.positions.clear();
  p.normals.clear();
  p.uvs.clear();
  p.tangents.clear();
  p.indices.clear();
  auto vertex = [&](double u, double v, double z) {
    p.positions.push_back({u, 1 - v, z});
    p.normals.push_back(glm::normalize(glm::dvec3(0.1 * u, -0.2 * v, 1)));
    p.uvs.push_back({u, v});
    return std::uint32_t(p.positions.size() - 1);
  };
  const std::uint32_t apex = vertex(0.0, 0.5, 0.0);
  const int slivers = 200;
  for (int k = 0; k < slivers; ++k) {
    const std::uint32_t a = vertex(1.0, double(k) / slivers, 0.0), b = vertex(1.0, double(k + 1) / slivers, 0.0);
    p.indices.insert(p.indices.end(), {apex, b, a});
  }
  // Zero area in 3D, full UV area: the right half of the texture again, all at one point.
  const std::uint32_t z0 = vertex(0.5, 0.0, 0.0), z1 = vertex(0.5, 1.0, 0.0), z2 = vertex(1.0, 1.0, 0.0);
  p.positions[z1] = p.positions[z0];
  p.positions[z2] = p.positions[z0];
  p.indices.insert(p.indices.begin(), {z0, z1, z2});
  scene.triangles = p.indices.size() / 3;
  const MeshNormalMap m = bake(scene, nullptr, AnalyticField::sines, 96, 0.05);
  ASSERT_TRUE(all_finite(m.map));
  EXPECT_EQ(m.stats.degenerate_triangles, 1u);
  EXPECT_GT(m.stats.singular_bump_texels, 0u);

  normal_reference::Options o;
  o.width = o.height = 96;
  o.height_scale = 0.05;
  const std::vector<normal_reference::Texel> expected = normal_reference::bake(scene, frames_, nullptr, AnalyticField::sines, o);
  double worst = 0;
  std::size_t compared = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const float* t = m.map.texels.data() + i * std::size_t(m.map.floats_per_texel);
    const int flags = int(t[KILN_MN_MASK_CHANNEL] / 2.0f);
    if (expected[i].mask == 0) continue;
    if (flags != 0) {
      // Flagged: the smooth normal, +z in tangent space.
      EXPECT_LT(angle_deg(stored_ts(m.map, i), glm::dvec3(0, 0, 1)), 1e-4);
      continue;
    }
    ++compared;
    worst = std::max(worst, angle_deg(stored_ts(m.map, i), glm::dvec3(expected[i].ts[0], expected[i].ts[1], expected[i].ts[2])));
  }
  EXPECT_GT(compared, 96u * 96u / 4);
  EXPECT_LT(worst, 0.01);
}

// Heights of 0 everywhere give the smooth normal; heights alternating between 0 and 1e30 overflow
// every derivative: no NaN, the texels keep the smooth normal and are counted.
TEST_F(Stress, ZeroAndHugeHeights) {
  const Scene sphere = test::uv_sphere(24, 12);
  HeightField zero{64, 64, std::vector<float>(64 * 64, 0.0f), "zero"};
  const MeshNormalMap flat = bake(sphere, &zero, std::nullopt, 64, 1.0);
  ASSERT_TRUE(all_finite(flat.map));
  for (std::size_t i = 0; i < 64 * 64; ++i) {
    if (flat.map.texels[i * std::size_t(flat.map.floats_per_texel) + KILN_MN_MASK_CHANNEL] > 0) {
      ASSERT_LT(angle_deg(stored_ts(flat.map, i), glm::dvec3(0, 0, 1)), 1e-4);
    }
  }
  HeightField huge{64, 64, std::vector<float>(64 * 64, 0.0f), "huge"};
  for (std::size_t i = 0; i < huge.texels.size(); i += 3) huge.texels[i] = 1e30f;
  const MeshNormalMap wild = bake(sphere, &huge, std::nullopt, 64, 1.0);
  ASSERT_TRUE(all_finite(wild.map));
  EXPECT_GT(wild.stats.singular_bump_texels, 0u);
}


// --- Regimes of issue 7 (docs/numerics.md) -------------------------------------------------------------

// Whether the suite runs its long cases (docs/numerics.md: KILN_STRESS_FULL=1 ctest -L stress).
bool full_mode() {
  const char* v = std::getenv("KILN_STRESS_FULL");
  return v && std::string(v) == "1";
}

class Regimes : public test::DeviceTest {
 protected:
  struct Setup {
    int size = 64, samples = 1, padding = 0;
    double scale = 0.05;
    Wrap wrap = Wrap::repeat;
    Filter filter = Filter::central;
  };
  // Bakes twice and asserts the two maps are bit-identical (a rerun gives the same bytes).
  MeshNormalMap bake(const Scene& scene, const HeightField* field, std::optional<AnalyticField> analytic, const Setup& s) {
    frames_ = corner_frames(scene, true);
    MeshNormalJob job;
    job.scene = &scene;
    job.frames = &frames_;
    job.height.field = field;
    job.height.analytic = analytic;
    job.height.width = field ? field->width : s.size;
    job.height.height = field ? field->height : s.size;
    job.height.scale = s.scale;
    job.height.wrap = s.wrap;
    job.height.filter = s.filter;
    job.width = job.height_texels = s.size;
    job.samples = s.samples;
    job.padding = s.padding;
    job.ts_format = job.os_format = StoredFormat::float32;
    MeshNormalMap first = bake_mesh_normals(*context_, job);
    const MeshNormalMap again = bake_mesh_normals(*context_, job);
    EXPECT_EQ(first.map.texels.size(), again.map.texels.size());
    EXPECT_EQ(std::memcmp(first.map.texels.data(), again.map.texels.data(), first.map.texels.size() * sizeof(float)), 0)
        << "a rerun gave other bits";
    return first;
  }
  std::vector<normal_reference::Texel> reference(const Scene& scene, const HeightField* field,
                                                 std::optional<AnalyticField> analytic, const Setup& s) {
    normal_reference::Options o;
    o.width = o.height = s.size;
    o.samples = s.samples;
    o.height_scale = s.scale;
    o.wrap = s.wrap;
    o.filter = s.filter;
    return normal_reference::bake(scene, frames_, field, analytic, o);
  }
  // The largest angle (degrees) between the map and the reference over texels both cover and the map
  // does not flag; `compared` counts them.
  static double worst_against(const MeshNormalMap& m, const std::vector<normal_reference::Texel>& expected,
                              std::size_t& compared) {
    double worst = 0;
    compared = 0;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      const float* t = m.map.texels.data() + i * std::size_t(m.map.floats_per_texel);
      if (expected[i].mask == 0 || t[KILN_MN_MASK_CHANNEL] == 0 || int(t[KILN_MN_MASK_CHANNEL] / 2.0f) != 0) continue;
      ++compared;
      worst = std::max(worst, angle_deg(stored_ts(m.map, i), glm::dvec3(expected[i].ts[0], expected[i].ts[1], expected[i].ts[2])));
    }
    return worst;
  }
  static void expect_finite_stats(const MeshNormalStats& s) {
    for (const AngleStats* a : {&s.ts_loss, &s.os_loss, &s.discretization}) {
      EXPECT_TRUE(std::isfinite(a->mean_deg) && std::isfinite(a->p99_deg) && std::isfinite(a->max_deg))
          << a->mean_deg << " " << a->p99_deg << " " << a->max_deg;
    }
  }
  std::vector<PrimitiveFrames> frames_;
};

// A curved mesh: a cylinder patch (radius 1, 1.2 rad wide) in n x n quads, UVs over the whole texture.
Scene cylinder_patch(int n, const glm::dmat4& world = glm::dmat4(1.0)) {
  Scene scene;
  scene.file = "cylinder patch";
  ScenePrimitive p;
  p.world = world;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double u = double(i) / n, v = double(j) / n, theta = 1.2 * (u - 0.5);
      p.positions.push_back({std::sin(theta), 1 - v, std::cos(theta)});
      p.normals.push_back({std::sin(theta), 0, std::cos(theta)});
      p.uvs.push_back({u, v});
    }
  auto at = [&](int i, int j) { return std::uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      p.indices.insert(p.indices.end(), {at(i, j), at(i, j + 1), at(i + 1, j + 1)});
      p.indices.insert(p.indices.end(), {at(i, j), at(i + 1, j + 1), at(i + 1, j)});
    }
  p.mode = "triangles";
  scene.triangles = p.indices.size() / 3;
  scene.primitives.push_back(std::move(p));
  return scene;
}

// Slopes up to 89.9 degrees on a curved mesh (not only the unit quad): the ramp h = u with
// height-scale tan(angle), against the double CPU reference of the same filter.
TEST_F(Regimes, SteepSlopesOnACurvedMesh) {
  const Scene patch = cylinder_patch(8);
  for (double degrees : {45.0, 80.0, 89.0, 89.9}) {
    Setup s;
    s.scale = std::tan(degrees * std::numbers::pi / 180.0);
    s.wrap = Wrap::clamp;
    s.samples = 4;
    const MeshNormalMap m = bake(patch, nullptr, AnalyticField::ramp, s);
    ASSERT_TRUE(all_finite(m.map)) << degrees;
    expect_finite_stats(m.stats);
    std::size_t compared = 0;
    const double worst = worst_against(m, reference(patch, nullptr, AnalyticField::ramp, s), compared);
    EXPECT_EQ(compared, 64u * 64u) << degrees;
    EXPECT_LT(worst, 1e-3) << degrees;  // docs/numerics.md: "steep slopes"
    std::printf("[ figures ] steep %.1f deg on a mesh: max %.3g deg against the reference\n", degrees, worst);
  }
}

// Needle triangles of aspect 1e4 (1e5 in the full mode; a fan of 10 000 from (0, 0.5) to the right edge, each 1 long and 1e-4 wide in
// UV and in 3D), then the same fan stretched 1e4 : 1 in 3D by the node: against the CPU reference.
TEST_F(Regimes, NeedleTriangles) {
  for (double stretch : {1.0, 1e4}) {
    Scene scene = unit_quad_scene();
    ScenePrimitive& p = scene.primitives[0];
    p.positions.clear();
    p.normals.clear();
    p.uvs.clear();
    p.tangents.clear();
    p.indices.clear();
    p.world = glm::scale(glm::dmat4(1.0), glm::dvec3(stretch, 1, 1));
    auto vertex = [&](double u, double v) {
      p.positions.push_back({u, 1 - v, 0.0});
      p.normals.push_back(glm::normalize(glm::dvec3(0.1 * u, -0.2 * v, 1)));
      p.uvs.push_back({u, v});
      return std::uint32_t(p.positions.size() - 1);
    };
    const std::uint32_t apex = vertex(0.0, 0.5);
    const int needles = full_mode() ? 100000 : 10000;  // aspect 1e5 in the full mode
    std::uint32_t previous = vertex(1.0, 0.0);
    for (int k = 0; k < needles; ++k) {
      const std::uint32_t next = vertex(1.0, double(k + 1) / needles);
      p.indices.insert(p.indices.end(), {apex, next, previous});
      previous = next;
    }
    scene.triangles = p.indices.size() / 3;
    Setup s;
    s.scale = 0.05 * stretch;
    const MeshNormalMap m = bake(scene, nullptr, AnalyticField::sines, s);
    ASSERT_TRUE(all_finite(m.map)) << stretch;
    expect_finite_stats(m.stats);
    EXPECT_EQ(m.stats.degenerate_triangles, 0u);
    std::size_t compared = 0;
    const double worst = worst_against(m, reference(scene, nullptr, AnalyticField::sines, s), compared);
    EXPECT_GT(compared, 64u * 64u * 45 / 100) << stretch;  // the fan covers half the square
    // docs/numerics.md, "needles": 3e-4 deg at aspect 1e4; at 1e5 a needle is 0.5 snap units (1/768 texel)
    // wide at 64^2, the device's float barycentrics of such triangles differ from the double ones by 0.022 deg.
    EXPECT_LT(worst, needles > 10000 ? 0.05 : 0.01) << stretch;
    std::printf("[ figures ] needles (3D stretch %g): max %.3g deg against the reference over %zu texels\n", stretch,
                worst, compared);
  }
}

// A triangle of zero UV area (its UVs on a line) but a real 3D area covers nothing: it is counted and the
// map is bit-identical to the map without it.
TEST_F(Regimes, ZeroUvAreaTriangleCoversNothing) {
  const Scene plain = cylinder_patch(4);
  Scene with = plain;
  ScenePrimitive& p = with.primitives[0];
  const auto base = std::uint32_t(p.positions.size());
  for (double t : {0.1, 0.5, 0.9}) {
    p.positions.push_back({t, t * t, 1.0});
    p.normals.push_back({0, 0, 1});
    p.uvs.push_back({t, t});
  }
  p.indices.insert(p.indices.begin(), {base, base + 1, base + 2});
  with.triangles = p.indices.size() / 3;
  Setup s;
  const MeshNormalMap a = bake(plain, nullptr, AnalyticField::bumps, s);
  const MeshNormalMap b = bake(with, nullptr, AnalyticField::bumps, s);
  ASSERT_TRUE(all_finite(b.map));
  EXPECT_EQ(b.stats.degenerate_triangles, 1u);
  EXPECT_EQ(a.stats.degenerate_triangles, 0u);
  ASSERT_EQ(a.map.texels.size(), b.map.texels.size());
  EXPECT_EQ(std::memcmp(a.map.texels.data(), b.map.texels.data(), a.map.texels.size() * sizeof(float)), 0);
}

// A UV island that crosses the texture's border (u in [-0.25, 0.75], v in [0.5, 1.5]): the part inside is
// baked as the reference bakes it, the part outside is dropped, padding fills around it with finite values.
TEST_F(Regimes, IslandAcrossTheTextureBorderWithPadding) {
  Scene scene = unit_quad_scene();
  for (glm::dvec2& uv : scene.primitives[0].uvs) uv += glm::dvec2(-0.25, 0.5);
  // A height map (not an analytic field, which extends itself): the stencils at the border read through --wrap.
  const HeightField heights = test::random_heights(64, 64, 11);
  std::vector<std::vector<float>> border_columns;
  for (Wrap wrap : {Wrap::repeat, Wrap::clamp, Wrap::mirror}) {
    Setup s;
    s.padding = 4;
    s.wrap = wrap;
    s.samples = 4;
    const MeshNormalMap m = bake(scene, &heights, std::nullopt, s);
    ASSERT_TRUE(all_finite(m.map));
    expect_finite_stats(m.stats);
    EXPECT_EQ(m.stats.covered_texels, 48u * 32u);
    std::size_t compared = 0;
    const double worst = worst_against(m, reference(scene, &heights, std::nullopt, s), compared);
    EXPECT_EQ(compared, 48u * 32u);
    EXPECT_LT(worst, 1e-3);
    std::printf("[ figures ] island across the border, wrap %d: max %.3g deg against the reference\n", int(wrap), worst);
    // Padded texels (mask 0, not the background) hold a unit normal and lie within 4 texels of the
    // island (columns 0..47, rows 32..63): 4 x 32 to its right, 48 x 4 above, 8 at the corner.
    std::size_t padded = 0;
    for (int j = 0; j < 64; ++j)
      for (int i = 0; i < 64; ++i) {
        const std::size_t k = std::size_t(j) * 64 + std::size_t(i);
        if (m.map.texels[k * std::size_t(m.map.floats_per_texel) + KILN_MN_MASK_CHANNEL] != 0) continue;
        const float* stored = m.map.texels.data() + k * std::size_t(m.map.floats_per_texel);
        // Background: (0.5, 0.5, 1) in dispatched tiles, zeros in tiles never dispatched (the writer fills those).
        if ((stored[0] == 0 && stored[1] == 0 && stored[2] == 0) || (stored[0] == 0.5f && stored[1] == 0.5f && stored[2] == 1))
          continue;
        const glm::dvec3 t = stored_ts(m.map, k);
        ++padded;
        EXPECT_NEAR(glm::length(t), 1.0, 1e-5) << i << " " << j;
        const int dx = std::max(0, i - 47), dy = std::max(0, 32 - j);
        EXPECT_LE(dx * dx + dy * dy, 16) << i << " " << j;
      }
    EXPECT_EQ(padded, 4u * 32 + 48 * 4 + 8);
    border_columns.emplace_back();
    for (std::size_t j = 32; j < 64; ++j)
      for (int c = 0; c < 3; ++c) border_columns.back().push_back(m.map.texels[j * 64 * std::size_t(m.map.floats_per_texel) + std::size_t(c)]);
  }
  // The texels at u = 0 read across the border: each wrap mode gives them other normals.
  EXPECT_NE(border_columns[0], border_columns[1]);
  EXPECT_NE(border_columns[1], border_columns[2]);
}

// Heights of 1e30 times the largest height scale (1e6) overflow float: 1e36 per unit, times the
// stencil's W / 2 and the reference stencil's 672 W / 840 beyond 3.4e38. A constant 1e30 has slope 0
// exactly. No NaN, in the map or in the report's figures; overflowing texels keep the smooth normal.
TEST_F(Regimes, HugeHeightsTimesHugeScaleOverflow) {
  const Scene sphere = test::uv_sphere(24, 12);
  Setup s;
  s.scale = 1e6;
  HeightField flat{64, 64, std::vector<float>(64 * 64, 1e30f), "flat 1e30"};
  const MeshNormalMap level = bake(sphere, &flat, std::nullopt, s);
  ASSERT_TRUE(all_finite(level.map));
  expect_finite_stats(level.stats);
  for (std::size_t i = 0; i < 64 * 64; ++i) {
    if (level.map.texels[i * std::size_t(level.map.floats_per_texel) + KILN_MN_MASK_CHANNEL] > 0) {
      ASSERT_LT(angle_deg(stored_ts(level.map, i), glm::dvec3(0, 0, 1)), 1e-4) << i;
    }
  }
  HeightField wild{64, 64, std::vector<float>(64 * 64, 0.0f), "wild 1e30"};
  for (std::size_t i = 0; i < wild.texels.size(); i += 3) wild.texels[i] = 1e30f;
  for (Filter f : {Filter::central, Filter::sobel, Filter::central6}) {
    s.filter = f;
    const MeshNormalMap m = bake(sphere, &wild, std::nullopt, s);
    ASSERT_TRUE(all_finite(m.map));
    expect_finite_stats(m.stats);
    EXPECT_GT(m.stats.singular_bump_texels, 0u);
    std::printf("[ figures ] 1e30 x 1e6 heights, filter %d: %llu of %llu covered texels flagged\n", int(f),
                static_cast<unsigned long long>(m.stats.singular_bump_texels),
                static_cast<unsigned long long>(m.stats.covered_texels));
  }
}

}  // namespace
}  // namespace kiln
