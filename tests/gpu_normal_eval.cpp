// normal_eval's own texel-to-triangle rule against the device raster (uv_raster): the same texels covered,
// by the same triangle (told apart by unrelated per-corner normals), on random overlapping soups and on
// grids whose shared edges and vertices pass exactly through texel centres. So the evaluator measures
// each texel on the triangle kiln baked it from.
#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <random>

#include "device_test.h"
#include "normal_eval.h"
#include "uv_raster.h"

namespace kiln {
namespace {

using test::random_unit;

RasterTriangle random_attributes(std::mt19937& rng, const double (&uv)[3][2]) {
  RasterTriangle t{};
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int k = 0; k < 3; ++k) {
    t.uv[k][0] = float(uv[k][0]);
    t.uv[k][1] = float(uv[k][1]);
    for (int c = 0; c < 3; ++c) t.position[k][c] = float(unit(rng));
    random_unit(rng, t.normal[k]);
    random_unit(rng, t.tangent[k]);
    t.tangent[k][3] = 1.0f;
  }
  return t;
}

// The triangles as one primitive of unshared corners, identity transform, valid TANGENTs.
Scene scene_of(const std::vector<RasterTriangle>& triangles) {
  ScenePrimitive p;
  for (const RasterTriangle& t : triangles)
    for (int k = 0; k < 3; ++k) {
      p.indices.push_back(std::uint32_t(p.positions.size()));
      p.positions.emplace_back(t.position[k][0], t.position[k][1], t.position[k][2]);
      p.normals.emplace_back(t.normal[k][0], t.normal[k][1], t.normal[k][2]);
      p.uvs.emplace_back(t.uv[k][0], t.uv[k][1]);
      p.tangents.emplace_back(t.tangent[k][0], t.tangent[k][1], t.tangent[k][2], t.tangent[k][3]);
    }
  Scene s;
  s.file = "memory";
  s.triangles = triangles.size();
  s.primitives.push_back(std::move(p));
  return s;
}

void expect_same_owners(const std::vector<RasterTriangle>& triangles, int W, int H, const std::string& what) {
  auto context = VulkanContext::create({"", true});
  FrameOptions options;
  options.width = W;
  options.height = H;
  options.padding = 0;
  options.max_tile = 16;
  const FrameMap map = bake_frames(*context, triangles, options);
  for (const std::string& m : context->take_validation_messages()) ADD_FAILURE() << "validation: " << m;
  const std::vector<TexelOwner> owners = texel_owners(scene_of(triangles), W, H);
  int coverage = 0, normals = 0, covered = 0;
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const float* f = &map.texels[(std::size_t(j) * W + i) * kFrameFloats];
      const TexelOwner& o = owners[std::size_t(j) * W + i];
      if ((f[kFrameMask] > 0) != (o.triangle >= 0)) {
        if (++coverage <= 5) ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") coverage differs";
        continue;
      }
      if (o.triangle < 0) continue;
      ++covered;
      const RasterTriangle& t = triangles[std::size_t(o.triangle)];
      glm::dvec3 n(0);
      for (int k = 0; k < 3; ++k) n += o.b[k] * glm::dvec3(t.normal[k][0], t.normal[k][1], t.normal[k][2]);
      n = glm::normalize(n);
      const glm::dvec3 device(f[kFrameNormal], f[kFrameNormal + 1], f[kFrameNormal + 2]);
      if (glm::length(device - n) > 1e-4 && ++normals <= 5)
        ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") owned by triangle " << o.triangle
                      << " here, the device's normal is another";
    }
  EXPECT_EQ(coverage, 0) << what;
  EXPECT_EQ(normals, 0) << what;
  EXPECT_GT(covered, W * H / 4) << what;
}

TEST(NormalEvalOwners, RandomOverlappingSoupsMatchTheDevice) {
  for (auto [W, H, seed] : {std::tuple{64, 64, 1u}, std::tuple{37, 23, 2u}, std::tuple{128, 96, 3u}}) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> centre(-0.1, 1.1), offset(-0.3, 0.3);
    std::vector<RasterTriangle> soup;
    for (int n = 0; n < 80; ++n) {
      const double cu = centre(rng), cv = centre(rng);
      double uv[3][2];
      for (auto& c : uv) c[0] = cu + offset(rng), c[1] = cv + offset(rng);
      soup.push_back(random_attributes(rng, uv));
    }
    expect_same_owners(soup, W, H, "soup " + std::to_string(W) + "x" + std::to_string(H));
  }
}

TEST(NormalEvalOwners, SharedEdgesThroughTexelCentresMatchTheDevice) {
  // Quads of 5 x 5 texels with corners on texel centres, diagonals alternating, plus the same grid
  // mirrored (corner order reversed) and a fan around a centre: every tie goes through the top-left rule.
  for (auto [W, H] : {std::pair{64, 64}, std::pair{41, 29}}) {
    std::mt19937 rng{unsigned(W)};
    std::vector<RasterTriangle> grid;
    for (int mirrored = 0; mirrored < 2; ++mirrored)
      for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 7; ++i) {
          const double u0 = (3.5 + 5 * i) / W, u1 = (8.5 + 5 * i) / W;
          const double v0 = (2.5 + 5 * j + 12 * mirrored) / H, v1 = (7.5 + 5 * j + 12 * mirrored) / H;
          double a[3][2] = {{u0, v0}, {u1, v0}, {u1, v1}}, b[3][2] = {{u0, v0}, {u1, v1}, {u0, v1}};
          if ((i + j) % 2) a[2][0] = u0, a[2][1] = v1, b[0][0] = u1, b[0][1] = v0;  // the other diagonal
          if (mirrored) std::swap(a[1], a[2]), std::swap(b[1], b[2]);
          grid.push_back(random_attributes(rng, a));
          grid.push_back(random_attributes(rng, b));
        }
    const double cx = 20.5 / W, cy = 26.5 / H;
    for (int k = 0; k < 6; ++k) {
      const double a0 = k * std::numbers::pi / 3, a1 = (k + 1) * std::numbers::pi / 3;
      const double uv[3][2] = {{cx, cy},
                               {cx + 2 * std::round(std::cos(a0) * 2) / W, cy + 2 * std::round(std::sin(a0) * 2) / H},
                               {cx + 2 * std::round(std::cos(a1) * 2) / W, cy + 2 * std::round(std::sin(a1) * 2) / H}};
      grid.push_back(random_attributes(rng, uv));
    }
    // And a full-texture quad last, under everything: every texel covered, the grid's own texels by the grid.
    grid.push_back(random_attributes(rng, {{0, 0}, {1, 0}, {1, 1}}));
    grid.push_back(random_attributes(rng, {{0, 0}, {1, 1}, {0, 1}}));
    expect_same_owners(grid, W, H, "grid " + std::to_string(W) + "x" + std::to_string(H));
  }
}

}  // namespace
}  // namespace kiln
