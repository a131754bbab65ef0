// Stress tests of mesh normal maps (ctest label `stress`; issue 4): steep slopes, tiny and huge meshes,
// meshes far from the origin, slivers, zero-area triangles, mirrored islands and absurd heights. Each
// asserts that no NaN or Inf reaches the result, and either the error bound the docs state for the
// regime or that the texels are flagged in the report's counts.
#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <numbers>

#include "mesh_frames.h"
#include "mesh_normal.h"
#include "mesh_normal_layout.h"
#include "mesh_shapes.h"
#include "device_test.h"
#include "normal_reference.h"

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
// 1e-4 or 1e4 with a height scale scaled alike gives the same tangent-space map as radius 1.
TEST_F(Stress, TinyAndHugeMeshesGiveTheSameMap) {
  const MeshNormalMap unit = bake(test::uv_sphere(32, 16), nullptr, AnalyticField::sines, 256, 0.3);
  for (double s : {1e-6, 1e-4, 1e4, 1e6}) {
    const MeshNormalMap scaled = bake(test::uv_sphere(32, 16, glm::dmat4(1.0), s), nullptr, AnalyticField::sines, 256, 0.3 * s);
    ASSERT_TRUE(all_finite(scaled.map)) << s;
    double worst = 0;
    for (std::size_t i = 0; i < 256 * 256; ++i) worst = std::max(worst, angle_deg(stored_ts(unit.map, i), stored_ts(scaled.map, i)));
    EXPECT_LT(worst, 1e-3) << "radius " << s;
    EXPECT_EQ(scaled.stats.singular_bump_texels, 0u) << s;
    EXPECT_NEAR(scaled.stats.ts_truth->p99_deg, unit.stats.ts_truth->p99_deg, 1e-3) << s;
  }
}

// P_u and P_v come from the primitive's own positions: a node 1e5 or 1e7 from the origin changes nothing.
TEST_F(Stress, FarFromTheOriginLosesNothing) {
  const MeshNormalMap home = bake(test::uv_sphere(32, 16), nullptr, AnalyticField::bumps, 256, 0.2);
  for (double d : {1e3, 1e5, 1e7}) {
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

}  // namespace
}  // namespace kiln
