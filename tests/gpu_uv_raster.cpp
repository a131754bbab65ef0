// Device tests of UV rasterization (src/uv_raster.cpp): the unit quad's exact frames, triangle soups and
// shared-edge grids against the independent CPU reference (tests/raster_reference.cpp), sparse atlases
// dispatching few tiles, supersampled coverage, padding by jump flooding against brute force, sizes
// from 1x1 to odd non-square ones, and the stage's errors. Every bake runs with validation on and a test
// fails on any validation message.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <numbers>
#include <random>

#include "device_test.h"
#include "failure.h"
#include "layouts.h"
#include "raster_reference.h"
#include "uv_raster.h"

namespace kiln {
namespace {

namespace ref = raster_reference;
using test::random_unit;

// A smooth surface over UV space, so that corners shared by neighbouring triangles share attributes as
// a mesh's vertices do: P, N, T and w at (u, v).
struct Surface {
  std::function<void(double u, double v, float p[3], float n[3], float t[4])> at;
};

Surface wavy_surface(float w = 1.0f) {
  return {[w](double u, double v, float p[3], float n[3], float t[4]) {
    p[0] = float(u);
    p[1] = float(1 - v);
    p[2] = float(0.2 * std::sin(3 * u) * std::cos(2 * v));
    const double nx = -0.6 * std::cos(3 * u) * std::cos(2 * v), ny = -0.4 * std::sin(3 * u) * std::sin(2 * v);
    const double nl = std::sqrt(nx * nx + ny * ny + 1);
    n[0] = float(nx / nl), n[1] = float(ny / nl), n[2] = float(1 / nl);
    const double tl = std::sqrt(1 + 0.36 * std::cos(3 * u) * std::cos(3 * u));
    t[0] = float(1 / tl), t[1] = float(0.3 * std::sin(5 * v) / tl), t[2] = float(0.6 * std::cos(3 * u) / tl);
    const double l = std::sqrt(double(t[0]) * t[0] + double(t[1]) * t[1] + double(t[2]) * t[2]);
    for (int c = 0; c < 3; ++c) t[c] = float(t[c] / l);
    t[3] = w;
  }};
}

RasterTriangle triangle_on(const Surface& s, const double (&uv)[3][2]) {
  RasterTriangle t{};
  for (int k = 0; k < 3; ++k) {
    t.uv[k][0] = float(uv[k][0]);
    t.uv[k][1] = float(uv[k][1]);
    s.at(uv[k][0], uv[k][1], t.position[k], t.normal[k], t.tangent[k]);
  }
  return t;
}

// An n x m grid of quads over [u0, u1] x [v0, v1], two triangles each, diagonals alternating;
// `mirrored` reverses every triangle's corners, as a mirrored UV island does.
void add_grid(std::vector<RasterTriangle>& out, const Surface& s, double u0, double v0, double u1, double v1, int n,
              int m, bool mirrored = false) {
  auto add = [&](const double (&uv)[3][2]) {
    out.push_back(triangle_on(s, uv));
    if (mirrored) std::swap(out.back().uv[1], out.back().uv[2]);
  };
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      const double a[2] = {u0 + (u1 - u0) * i / n, v0 + (v1 - v0) * j / m};
      const double b[2] = {u0 + (u1 - u0) * (i + 1) / n, v0 + (v1 - v0) * (j + 1) / m};
      if ((i + j) % 2) {
        add({{a[0], a[1]}, {b[0], a[1]}, {b[0], b[1]}});
        add({{a[0], a[1]}, {b[0], b[1]}, {a[0], b[1]}});
      } else {
        add({{a[0], a[1]}, {b[0], a[1]}, {a[0], b[1]}});
        add({{b[0], a[1]}, {b[0], b[1]}, {a[0], b[1]}});
      }
    }
}

// Overlapping triangles of random sizes and orientations, partly outside [0, 1]^2, with unrelated
// positions, normals and tangents per corner (w per triangle), and a few degenerate ones.
std::vector<RasterTriangle> random_soup(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> centre(-0.1, 1.1), offset(-0.25, 0.25), unit(-1, 1);
  std::vector<RasterTriangle> soup;
  for (int n = 0; n < count; ++n) {
    RasterTriangle t{};
    const double cu = centre(rng), cv = centre(rng);
    for (int k = 0; k < 3; ++k) {
      t.uv[k][0] = float(cu + offset(rng));
      t.uv[k][1] = float(cv + offset(rng));
      for (int c = 0; c < 3; ++c) t.position[k][c] = float(unit(rng));
      random_unit(rng, t.normal[k]);
      random_unit(rng, t.tangent[k]);
    }
    const float w = unit(rng) < 0 ? -1.0f : 1.0f;
    for (int k = 0; k < 3; ++k) t.tangent[k][3] = w;
    if (n % 17 == 5) {  // zero UV area: corners on a line
      t.uv[2][0] = 2 * t.uv[1][0] - t.uv[0][0];
      t.uv[2][1] = 2 * t.uv[1][1] - t.uv[0][1];
    }
    soup.push_back(t);
  }
  return soup;
}

// The unit quad of docs/conventions.md: P = (u, 1 - v, 0), N = +z, T = +x, w = +1.
std::vector<RasterTriangle> unit_quad() {
  const Surface flat{[](double u, double v, float p[3], float n[3], float t[4]) {
    p[0] = float(u), p[1] = float(1 - v), p[2] = 0;
    n[0] = 0, n[1] = 0, n[2] = 1;
    t[0] = 1, t[1] = 0, t[2] = 0, t[3] = 1;
  }};
  return {triangle_on(flat, {{0, 0}, {1, 0}, {1, 1}}), triangle_on(flat, {{0, 0}, {1, 1}, {0, 1}})};
}

const float* texel_of(const FrameMap& map, int i, int j) {
  return &map.texels[(std::size_t(j) * map.width + i) * kFrameFloats];
}

class UvRaster : public test::DeviceTest {
 protected:
  // Bakes and checks what every frames map promises: its size, finite values, mask in [0, 1].
  FrameMap bake(std::span<const RasterTriangle> triangles, const FrameOptions& o) {
    FrameMap map = bake_frames(*context_, triangles, o);
    EXPECT_EQ(map.width, o.width);
    EXPECT_EQ(map.height, o.height);
    EXPECT_EQ(map.texels.size(), std::size_t(o.width) * o.height * kFrameFloats);
    std::size_t bad = 0;
    for (float v : map.texels) bad += !std::isfinite(v);
    EXPECT_EQ(bad, 0u) << "non-finite values";
    for (std::size_t t = 0; t < std::size_t(o.width) * o.height; ++t) {
      const float mask = map.texels[t * kFrameFloats + kFrameMask];
      EXPECT_TRUE(mask >= 0 && mask <= 1) << "texel " << t << " mask " << mask;
      EXPECT_EQ(map.texels[t * kFrameFloats + 11], 0.0f);
    }
    return map;
  }
};

// Device against reference: the same coverage, and P, N, T within `tolerance` where the reference
// covers (background, padded or not, is compared too when `with_background`).
void expect_matches(const FrameMap& map, const ref::Frames& want, double tolerance, const std::string& what,
                    bool with_background = true) {
  ASSERT_EQ(map.width, want.width);
  ASSERT_EQ(map.height, want.height);
  int mask_mismatches = 0, value_mismatches = 0;
  double worst = 0;
  for (int j = 0; j < want.height; ++j)
    for (int i = 0; i < want.width; ++i) {
      const float* got = texel_of(map, i, j);
      const double mask = want.at(i, j, kFrameMask);
      if (std::fabs(got[kFrameMask] - mask) > 1e-6) {
        if (++mask_mismatches <= 5)
          ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") mask " << got[kFrameMask] << ", reference "
                        << mask;
        continue;
      }
      if (mask == 0 && !with_background) continue;
      double texel_worst = 0;
      for (int c = 0; c < 10; ++c) texel_worst = std::max(texel_worst, std::fabs(got[c] - want.at(i, j, c)));
      worst = std::max(worst, texel_worst);
      if (texel_worst > tolerance && ++value_mismatches <= 5) {
        std::string values;
        for (int c = 0; c < 10; ++c)
          values += " " + std::to_string(got[c]) + "/" + std::to_string(want.at(i, j, c));
        ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") differs by " << texel_worst << ":" << values;
      }
    }
  EXPECT_EQ(mask_mismatches, 0) << what;
  EXPECT_EQ(value_mismatches, 0) << what << " (worst " << worst << ")";
}

TEST_F(UvRaster, UnitQuadCoversEveryTexelExactly) {
  const auto quad = unit_quad();
  for (auto [W, H] : {std::pair{64, 48}, std::pair{37, 23}}) {
    FrameOptions o;
    o.width = W;
    o.height = H;
    const FrameMap map = bake(quad, o);
    EXPECT_EQ(map.stats.covered_texels, std::uint64_t(W) * H);
    double worst = 0;
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) {
        const float* t = texel_of(map, i, j);
        const double u = (i + 0.5) / W, v = (j + 0.5) / H;
        ASSERT_EQ(t[kFrameMask], 1.0f) << i << ", " << j;
        worst = std::max({worst, std::fabs(t[0] - u), std::fabs(t[1] - (1 - v)), std::fabs(double(t[2]))});
        EXPECT_EQ(t[3], 0.0f);
        EXPECT_EQ(t[4], 0.0f);
        EXPECT_EQ(t[5], 1.0f);
        EXPECT_EQ(t[6], 1.0f);
        EXPECT_EQ(t[7], 0.0f);
        EXPECT_EQ(t[8], 0.0f);
        EXPECT_EQ(t[9], 1.0f);
      }
    EXPECT_LT(worst, 1e-5) << W << "x" << H;
  }
}

// Corners on texel centres: the grid's edges, the diagonals included, pass exactly through many texel
// centres, so the tie rule decides them; each must be covered exactly once.
TEST_F(UvRaster, SharedEdgesThroughTexelCentresAreCoveredOnce) {
  for (auto [W, H] : {std::pair{64, 64}, std::pair{37, 23}}) {
    const bool square = W == 64;
    std::vector<RasterTriangle> grid;
    const int n = 6, m = 4;  // quads of 5 x 5 texels from centre (3, 2); on 37 x 23 a mirrored island
    add_grid(grid, wavy_surface(), 3.5 / W, 2.5 / H, (3.5 + 5 * n) / W, (2.5 + 5 * m) / H, n, m, !square);
    if (square) {
      // A mirrored island below it, and a fan of 6 triangles whose shared vertex sits on a texel centre.
      add_grid(grid, wavy_surface(-1), 3.5 / W, 26.5 / H, (3.5 + 5 * n) / W, (26.5 + 5 * m) / H, n, m, true);
      const double cx = 48.5 / W, cy = 40.5 / H;
      for (int k = 0; k < 6; ++k) {
        const double a0 = k * 2 * std::numbers::pi / 6, a1 = (k + 1) * 2 * std::numbers::pi / 6;
        grid.push_back(triangle_on(wavy_surface(), {{cx, cy},
                                                    {cx + 4 * std::round(std::cos(a0) * 2) / W, cy + 4 * std::round(std::sin(a0) * 2) / H},
                                                    {cx + 4 * std::round(std::cos(a1) * 2) / W, cy + 4 * std::round(std::sin(a1) * 2) / H}}));
      }
    }
    const ref::Frames want = ref::rasterize(grid, W, H, 1);
    int twice = 0;
    for (int j = 0; j < H; ++j)
      for (int i = 0; i < W; ++i) twice += want.count_at(i, j) > 1;
    EXPECT_EQ(twice, 0) << "the reference covers some texel centre twice";
    // Every centre inside an island's rectangle (its border excluded) is covered once, the many on
    // shared edges and vertices included.
    for (int top : square ? std::vector<int>{2, 26} : std::vector<int>{2}) {
      int inner_on_edges = 0;
      for (int j = top + 1; j < top + 5 * m; ++j)
        for (int i = 4; i < 3 + 5 * n; ++i) {
          EXPECT_EQ(want.count_at(i, j), 1) << i << ", " << j;
          inner_on_edges += want.edges_at(i, j) > 0;
        }
      EXPECT_GT(inner_on_edges, 150) << "the grid should put many texel centres exactly on edges";
    }
    if (square) {
      EXPECT_EQ(want.count_at(48, 40), 1) << "the fan's centre";
      EXPECT_EQ(want.edges_at(48, 40), 6);
    }
    FrameOptions o;
    o.width = W;
    o.height = H;
    o.max_tile = 8;
    o.padding = 0;
    expect_matches(bake(grid, o), want, 1e-4, "grid " + std::to_string(W) + "x" + std::to_string(H));
  }
}

TEST_F(UvRaster, TriangleSoupsMatchTheReference) {
  struct Case {
    int width, height, samples, tile, triangles;
    std::int64_t band;
  };
  for (Case c : {Case{64, 64, 1, 64, 60, 0}, Case{37, 23, 1, 8, 40, 100}, Case{50, 70, 4, 13, 50, 900},
                 Case{33, 31, 9, 16, 30, 0}, Case{40, 24, 16, 5, 30, 200}}) {
    const auto soup = random_soup(c.triangles, unsigned(c.width * 7 + c.samples));
    FrameOptions o;
    o.width = c.width;
    o.height = c.height;
    o.samples = c.samples;
    o.max_tile = c.tile;
    o.max_band_texels = c.band;
    o.padding = 0;
    const FrameMap map = bake(soup, o);
    const ref::Frames want = ref::rasterize(soup, c.width, c.height, c.samples);
    const std::string what = std::to_string(c.width) + "x" + std::to_string(c.height) + " samples " +
                             std::to_string(c.samples) + " tile " + std::to_string(c.tile);
    expect_matches(map, want, 1e-4, what);
    // Independently of the reference's rule: centres well inside any triangle are covered.
    if (c.samples == 1)
      for (int j = 0; j < c.height; ++j)
        for (int i = 0; i < c.width; ++i)
          for (const RasterTriangle& t : soup)
            if (ref::centre_strictly_inside(t, c.width, c.height, i, j, 2e-3)) {
              EXPECT_EQ(texel_of(map, i, j)[kFrameMask], 1.0f) << what << " texel " << i << ", " << j;
            }
    std::uint64_t covered = 0;
    for (int j = 0; j < c.height; ++j)
      for (int i = 0; i < c.width; ++i) covered += want.at(i, j, kFrameMask) > 0;
    EXPECT_EQ(map.stats.covered_texels, covered) << what;
  }
}

// Where corners disagree on w, a sample takes the w of its corner with the largest barycentric.
TEST_F(UvRaster, MixedTangentSignsFollowTheMajorCorner) {
  std::vector<RasterTriangle> t = {triangle_on(wavy_surface(), {{0.05, 0.1}, {0.9, 0.2}, {0.3, 0.95}})};
  t[0].tangent[0][3] = -1;
  t[0].tangent[2][3] = -1;
  FrameOptions o;
  o.width = 40;
  o.height = 36;
  o.padding = 0;
  for (int samples : {1, 4}) {
    o.samples = samples;
    const FrameMap map = bake(t, o);
    const ref::Frames want = ref::rasterize(t, o.width, o.height, samples);
    expect_matches(map, want, 1e-4, "mixed w, samples " + std::to_string(samples));
    int negative = 0, positive = 0;
    for (int j = 0; j < o.height; ++j)
      for (int i = 0; i < o.width; ++i)
        if (texel_of(map, i, j)[kFrameMask] > 0) (texel_of(map, i, j)[9] < 0 ? negative : positive)++;
    EXPECT_GT(negative, 100);
    EXPECT_GT(positive, 100);
  }
}

TEST_F(UvRaster, SmallAtlasDispatchesFewTiles) {
  std::vector<RasterTriangle> atlas;
  // Three islands of about 3.3 % of the texture each.
  add_grid(atlas, wavy_surface(), 0.05, 0.07, 0.23, 0.25, 6, 6);
  add_grid(atlas, wavy_surface(-1), 0.61, 0.12, 0.79, 0.30, 5, 7);
  add_grid(atlas, wavy_surface(), 0.30, 0.70, 0.48, 0.88, 4, 4);
  FrameOptions o;
  o.width = 512;
  o.height = 512;
  o.max_tile = 32;
  o.padding = 0;
  const FrameMap map = bake(atlas, o);
  EXPECT_EQ(map.stats.tiles_total, 256);
  EXPECT_LE(map.stats.tiles_dispatched, 64);
  EXPECT_GE(map.stats.tiles_dispatched, 3);
  const double fraction = double(map.stats.covered_texels) / (512.0 * 512.0);
  EXPECT_NEAR(fraction, 0.0972, 0.002);
  expect_matches(map, ref::rasterize(atlas, 512, 512, 1), 1e-4, "atlas");
}

// The device's figures come from timestamps read after the last band (SubmissionClock): with bands of
// 8 rows over an atlas whose one island spans a few of them, most bands are never submitted, and only
// the submitted ones are read (reading an unwritten query would wait forever).
TEST_F(UvRaster, DeviceSecondsSumTheSubmittedBands) {
  std::vector<RasterTriangle> island;
  add_grid(island, wavy_surface(), 0.30, 0.40, 0.55, 0.52, 4, 3);
  FrameOptions o;
  o.width = 256;
  o.height = 256;
  o.max_tile = 8;
  o.padding = 0;
  o.max_band_texels = 8 * 256;
  const FrameMap map = bake(island, o);
  expect_matches(map, ref::rasterize(island, 256, 256, 1), 1e-4, "island in bands of 8 rows");
  if (!context_->has_timestamps()) GTEST_SKIP() << "no timestamps on this device";
  EXPECT_GT(map.stats.shading_seconds, 0.0);
  EXPECT_GE(map.stats.coverage_seconds, 0.0);
  EXPECT_NEAR(map.stats.device_seconds, map.stats.coverage_seconds + map.stats.shading_seconds, 1e-9);
  EXPECT_LE(map.stats.device_seconds, map.stats.host_seconds);
}

// KILN_SPEC_ALL_SMALL: the rasterizer drops the edge functions' 64-bit path when every triangle is small,
// and uv_triangles_small predicts that decision from the UVs alone (bake.cpp prepares the pipeline with
// it). Both ways the texels match the reference (small grids here; the random soups and the unit quad at
// 512² above take the 64-bit path).
TEST_F(UvRaster, AllSmallIsPredictedFromTheUvs) {
  struct Case {
    std::vector<RasterTriangle> triangles;
    int size;
    bool small;
  };
  std::vector<Case> cases;
  {
    std::vector<RasterTriangle> grid;
    add_grid(grid, wavy_surface(), 0.1, 0.1, 0.9, 0.9, 12, 12);  // cells of ~27 texels at 512²
    cases.push_back({grid, 512, true});
    cases.push_back({grid, 1024, false});  // cells of ~68 texels: 2 rx ry passes 2^31
  }
  cases.push_back({unit_quad(), 32, true});
  cases.push_back({unit_quad(), 64, false});
  {
    std::vector<RasterTriangle> outside = unit_quad();  // a big triangle entirely off the texture
    for (auto& c : outside[0].uv) c[0] += 3.0f;
    std::vector<RasterTriangle> grid;
    add_grid(grid, wavy_surface(), 0.2, 0.2, 0.4, 0.4, 4, 4);
    grid.push_back(outside[0]);
    cases.push_back({grid, 256, true});
  }
  for (const Case& c : cases) {
    std::vector<glm::dvec2> uvs;
    std::vector<std::uint32_t> indices;
    for (const RasterTriangle& t : c.triangles)
      for (int k = 0; k < 3; ++k) {
        indices.push_back(std::uint32_t(uvs.size()));
        uvs.push_back({t.uv[k][0], t.uv[k][1]});
      }
    const std::string what = std::to_string(c.triangles.size()) + " triangles at " + std::to_string(c.size);
    EXPECT_EQ(uv_triangles_small(uvs, indices, c.size, c.size, FrameOptions{}.max_tile), c.small) << what;
    FrameOptions o;
    o.width = o.height = c.size;
    o.padding = 0;
    o.samples = 4;
    const FrameMap map = bake(c.triangles, o);
    EXPECT_EQ(map.stats.all_small, c.small) << what;
    expect_matches(map, ref::rasterize(c.triangles, c.size, c.size, 4), 1e-4, what);
  }
}

// A long, thin triangle is "small" (2 rx ry < 2^31 over its texel box: layouts.h, KILN_RASTER_SMALL)
// while samples of the tiles its box overlaps lie up to a tile away from it, where the functions of
// its long edges pass 2^31. This wedge (1/768-texel corners; 1432 texels long, 0.26 texel tall at its
// base) covers the samples of row 24, so it is in the lists of tiles 24..31, and in int32 both of its
// long edges wrap at samples of row 29 and would call them covered.
TEST_F(UvRaster, LongSliversCoverOnlyTheirTexels) {
  const Surface flat{[](double u, double v, float p[3], float n[3], float t[4]) {
    p[0] = float(u), p[1] = float(1 - v), p[2] = 0;
    n[0] = 0, n[1] = 0, n[2] = 1;
    t[0] = 1, t[1] = 0, t[2] = 0, t[3] = 1;
  }};
  const int width = 4096, height = 64;
  const double x0 = 100 * 768 + 192, y0 = 18716, h = 100, length = 1100000;  // 1/768 texel
  const double su = 768.0 * width, sv = 768.0 * height;
  const std::vector<RasterTriangle> wedge = {
      triangle_on(flat, {{x0 / su, y0 / sv}, {(x0 + length) / su, (y0 + h) / sv}, {x0 / su, (y0 + 2 * h) / sv}})};
  const std::vector<glm::dvec2> uvs = {{wedge[0].uv[0][0], wedge[0].uv[0][1]}, {wedge[0].uv[1][0], wedge[0].uv[1][1]},
                                       {wedge[0].uv[2][0], wedge[0].uv[2][1]}};
  EXPECT_FALSE(uv_triangles_small(uvs, std::vector<std::uint32_t>{0, 1, 2}, width, height, FrameOptions{}.max_tile));
  for (int samples : {1, 16}) {  // at 16 samples, rows 16, 19 and 29 would have wrapped
    FrameOptions o;
    o.width = width;
    o.height = height;
    o.padding = 0;
    o.samples = samples;
    const FrameMap map = bake(wedge, o);
    const std::string what = "wedge, samples " + std::to_string(samples);
    // Not small once the tile around its box counts (with its texel box alone it was, and the samples of
    // row 29 came out covered).
    EXPECT_FALSE(map.stats.all_small) << what;
    std::uint64_t inside = 0, outside = 0;  // texels of row 24, the only one the wedge reaches, and of others
    for (int j = 0; j < height; ++j)
      for (int i = 0; i < width; ++i) (j == 24 ? inside : outside) += texel_of(map, i, j)[kFrameMask] > 0;
    EXPECT_GT(inside, samples == 1 ? 1000u : 50u) << what;
    EXPECT_EQ(outside, 0u) << what;
    expect_matches(map, ref::rasterize(wedge, width, height, samples), 1e-4, what);
  }
}

TEST_F(UvRaster, FourSamplesGiveQuarterMasksAtBorders) {
  // A rotated square island: its borders cut texels at every fraction.
  std::vector<RasterTriangle> island;
  const double c = 0.5, r = 0.35;
  double corner[4][2];
  for (int k = 0; k < 4; ++k)
    corner[k][0] = c + r * std::cos(0.3 + k * std::numbers::pi / 2), corner[k][1] = c + r * std::sin(0.3 + k * std::numbers::pi / 2);
  island.push_back(triangle_on(wavy_surface(), {{corner[0][0], corner[0][1]}, {corner[1][0], corner[1][1]}, {corner[2][0], corner[2][1]}}));
  island.push_back(triangle_on(wavy_surface(), {{corner[0][0], corner[0][1]}, {corner[2][0], corner[2][1]}, {corner[3][0], corner[3][1]}}));
  FrameOptions o;
  o.width = 48;
  o.height = 40;
  o.samples = 4;
  o.padding = 0;
  const FrameMap map = bake(island, o);
  int fractions[5] = {0, 0, 0, 0, 0};
  for (int j = 0; j < o.height; ++j)
    for (int i = 0; i < o.width; ++i) {
      const float mask = texel_of(map, i, j)[kFrameMask];
      const float quarters = mask * 4;
      ASSERT_EQ(quarters, std::round(quarters)) << i << ", " << j << ": " << mask;
      ++fractions[int(quarters)];
      // A texel whose whole square is inside the island has every sample covered.
      bool whole = true;
      for (double dy : {0.0, 1.0})
        for (double dx : {0.0, 1.0}) {
          const double u = (i + dx) / o.width, v = (j + dy) / o.height;
          bool in = false;
          for (const RasterTriangle& t : island) {
            double e[3];
            for (int k = 0; k < 3; ++k) {
              const int a = k, b = (k + 1) % 3;
              e[k] = (double(t.uv[b][0]) - t.uv[a][0]) * (v - t.uv[a][1]) - (double(t.uv[b][1]) - t.uv[a][1]) * (u - t.uv[a][0]);
            }
            in |= (e[0] > 1e-9 && e[1] > 1e-9 && e[2] > 1e-9) || (e[0] < -1e-9 && e[1] < -1e-9 && e[2] < -1e-9);
          }
          whole &= in;
        }
      if (whole) {
        EXPECT_EQ(mask, 1.0f) << i << ", " << j;
      }
    }
  for (int q = 1; q < 4; ++q) EXPECT_GT(fractions[q], 4) << q << " quarters";
  EXPECT_GT(fractions[4], 350);
  expect_matches(map, ref::rasterize(island, o.width, o.height, 4), 1e-4, "4 samples");
}

// Padding against brute force: every background texel within `padding` takes exactly the values of its
// nearest covered texel (the smaller linear index at equal distance) with mask 0; beyond, zero.
void expect_padded(const FrameMap& map, const FrameMap& unpadded, int padding, const std::string& what) {
  const int W = map.width, H = map.height;
  std::vector<std::pair<int, int>> covered;
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i)
      if (texel_of(unpadded, i, j)[kFrameMask] > 0) covered.emplace_back(i, j);
  int wrong = 0, filled = 0, empty = 0;
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      const float* got = texel_of(map, i, j);
      if (texel_of(unpadded, i, j)[kFrameMask] > 0) {
        if (std::memcmp(got, texel_of(unpadded, i, j), kFrameFloats * sizeof(float)) != 0 && ++wrong <= 5)
          ADD_FAILURE() << what << ": covered texel (" << i << ", " << j << ") changed";
        continue;
      }
      std::int64_t best_d = -1;
      std::pair<int, int> best{};
      for (auto [ci, cj] : covered) {  // row-major: the first of equally near ones has the smaller index
        const std::int64_t d = std::int64_t(ci - i) * (ci - i) + std::int64_t(cj - j) * (cj - j);
        if (best_d < 0 || d < best_d) best_d = d, best = {ci, cj};
      }
      float expected[kFrameFloats] = {};
      if (best_d >= 0 && (padding < 0 || best_d <= std::int64_t(padding) * padding)) {
        std::memcpy(expected, texel_of(unpadded, best.first, best.second), sizeof expected);
        expected[kFrameMask] = 0;
        ++filled;
      } else {
        ++empty;
      }
      if (std::memcmp(got, expected, sizeof expected) != 0 && ++wrong <= 5)
        ADD_FAILURE() << what << ": background texel (" << i << ", " << j << ") should copy (" << best.first << ", "
                      << best.second << ") at distance^2 " << best_d;
    }
  EXPECT_EQ(wrong, 0) << what;
  EXPECT_GT(filled, 0) << what;
  if (padding < 0) {
    EXPECT_EQ(empty, 0) << what;
  }
}

std::vector<RasterTriangle> padding_islands() {
  std::vector<RasterTriangle> islands;
  add_grid(islands, wavy_surface(), 0.10, 0.15, 0.30, 0.40, 3, 3);
  add_grid(islands, wavy_surface(-1), 0.55, 0.10, 0.70, 0.22, 2, 2);
  islands.push_back(triangle_on(wavy_surface(), {{0.62, 0.55}, {0.93, 0.72}, {0.57, 0.90}}));
  islands.push_back(triangle_on(wavy_surface(), {{0.20, 0.70}, {0.24, 0.71}, {0.22, 0.75}}));
  return islands;
}

TEST_F(UvRaster, PaddingCopiesTheNearestCoveredTexel) {
  const auto islands = padding_islands();
  FrameOptions o;
  o.width = 96;
  o.height = 64;
  o.padding = 0;
  const FrameMap unpadded = bake(islands, o);
  // Small tiles leave tiles out of padding's reach (not computed at all), small bands make many windows;
  // paddings up to KILN_PAD_SEPARABLE_MAX take the exact two-pass search, larger ones jump flooding.
  struct Case {
    int padding, tile;
    std::int64_t band;
  };
  for (Case c : {Case{1, 64, 0}, Case{3, 64, 0}, Case{7, 64, 0}, Case{3, 8, 0}, Case{2, 5, 500}, Case{9, 16, 2000},
                 Case{16, 8, 0}, Case{KILN_PAD_SEPARABLE_MAX, 8, 4000}, Case{KILN_PAD_SEPARABLE_MAX + 1, 8, 0}}) {
    o.padding = c.padding;
    o.max_tile = c.tile;
    o.max_band_texels = c.band;
    const std::string what =
        "padding " + std::to_string(c.padding) + " tile " + std::to_string(c.tile) + " band " + std::to_string(c.band);
    const FrameMap map = bake(islands, o);
    expect_padded(map, unpadded, c.padding, what);
    ref::Frames want = ref::rasterize(islands, o.width, o.height, 1);
    ref::pad(want, c.padding);
    expect_matches(map, want, 1e-4, what + " vs reference");
  }
}

TEST_F(UvRaster, PaddingAllFillsEveryTexel) {
  const auto islands = padding_islands();
  FrameOptions o;
  o.width = 80;
  o.height = 72;
  o.samples = 4;
  o.padding = 0;
  const FrameMap unpadded = bake(islands, o);
  o.padding = -1;
  const FrameMap map = bake(islands, o);
  expect_padded(map, unpadded, -1, "padding all");
  // Texels far from every island too: N is a unit vector everywhere.
  for (int j = 0; j < o.height; ++j)
    for (int i = 0; i < o.width; ++i) {
      const float* t = texel_of(map, i, j);
      EXPECT_NEAR(std::sqrt(t[3] * t[3] + t[4] * t[4] + t[5] * t[5]), 1.0, 1e-5) << i << ", " << j;
    }
}

// Same inputs, same bits: twice, and with other tile sizes and bands (also padding windows).
TEST_F(UvRaster, ResultsAreBitIdenticalAcrossRunsAndTilings) {
  auto scene = padding_islands();
  const auto soup = random_soup(30, 99);
  scene.insert(scene.end(), soup.begin(), soup.end());
  for (int padding : {5, -1}) {
    FrameOptions o;
    o.width = 70;
    o.height = 52;
    o.samples = 4;
    o.padding = padding;
    const FrameMap first = bake(scene, o);
    const FrameMap second = bake(scene, o);
    EXPECT_TRUE(first.texels == second.texels) << "padding " << padding << ": two runs differ";
    o.max_tile = 7;
    o.max_band_texels = 800;
    const FrameMap tiled = bake(scene, o);
    EXPECT_TRUE(first.texels == tiled.texels) << "padding " << padding << ": another tiling differs";
    EXPECT_GT(tiled.stats.tiles_total, first.stats.tiles_total);
  }
}

TEST_F(UvRaster, OneByOneTexture) {
  // A triangle over the whole texture, and one that misses the only texel centre.
  const std::vector<RasterTriangle> big = {triangle_on(wavy_surface(), {{-1, -1}, {3, -1}, {-1, 3}})};
  for (int samples : {1, 16}) {
    FrameOptions o;
    o.width = 1;
    o.height = 1;
    o.samples = samples;
    const FrameMap map = bake(big, o);
    EXPECT_EQ(texel_of(map, 0, 0)[kFrameMask], 1.0f);
    expect_matches(map, ref::rasterize(big, 1, 1, samples), 1e-4, "1x1 samples " + std::to_string(samples));
    EXPECT_EQ(map.stats.tiles_total, 1);
    EXPECT_EQ(map.stats.tiles_dispatched, 1);
  }
  const std::vector<RasterTriangle> corner = {triangle_on(wavy_surface(), {{0, 0}, {0.4, 0}, {0, 0.4}})};
  FrameOptions o;
  o.width = 1;
  o.height = 1;
  const FrameMap map = bake(corner, o);
  for (int c = 0; c < kFrameFloats; ++c) EXPECT_EQ(map.texels[c], 0.0f);
  EXPECT_EQ(map.stats.covered_texels, 0u);
}

// An 8x8 atlas, one tile, no padding: what a dense or stacked mesh's tests bake.
FrameOptions one_tile(int samples) {
  FrameOptions o;
  o.width = 8;
  o.height = 8;
  o.samples = samples;
  o.padding = 0;
  return o;
}

// A dense mesh at a low size: most of its triangles hold no sample point and go into no list (without
// that cull, an 8x8 tile listed all 72k triangles, and lavapipe's loop limit left its last rows
// uncovered); every texel is covered, as the reference says, at 1 and 4 samples.
TEST_F(UvRaster, DenseMeshesAtLowSizesCoverEveryTexel) {
  std::vector<RasterTriangle> dense;
  add_grid(dense, wavy_surface(), 0, 0, 1, 1, 190, 190);  // 72,200 triangles
  for (int samples : {1, 4}) {
    const FrameMap map = bake(dense, one_tile(samples));
    EXPECT_EQ(map.stats.covered_texels, 64u) << samples << " samples";
    expect_matches(map, ref::rasterize(dense, 8, 8, samples), 1e-4, "dense 8x8 samples " + std::to_string(samples));
  }
}

// A walk longer than lavapipe's coverage walk may take in one tile (its loop limit): slivers across the
// tile between its sample points (0.6 <= y - x <= 0.65 in texels: every sample of 1 or 16 a texel has y - x
// a multiple of 0.25), which every sample's walk must try, then one triangle that covers the texture. Past the limit,
// a clear error naming the tile, not a silently uncovered one; within it, every texel owned by the last
// triangle; and stacked triangles that own the tile at once (overlapping UV shells) bake whatever their
// number, since the walk stops there.
TEST_F(UvRaster, LongWalksOnLavapipeAreAnErrorNotUncoveredTexels) {
  if (context_->device_info().driver_name != "llvmpipe") GTEST_SKIP() << "a lavapipe limit";
  const RasterTriangle near_miss = triangle_on(wavy_surface(), {{0, 0.6 / 8}, {0, 0.65 / 8}, {7.35 / 8, 1.0}});
  const RasterTriangle whole = triangle_on(wavy_surface(), {{-1, -1}, {3, -1}, {-1, 3}});
  for (int samples : {1, 16}) {
    const FrameOptions o = one_tile(samples);
    const int limit = 16384;
    std::vector<RasterTriangle> many(limit + 100, near_miss);
    many.push_back(whole);
    try {
      bake_frames(*context_, many, o);
      ADD_FAILURE() << "baked, samples " << samples;
    } catch (const Failure& f) {
      EXPECT_EQ(f.error().code, ErrorCode::device);
      EXPECT_NE(f.error().message.find("the texel tile at (0, 0) of the 8x8 atlas needs more than 16384 of its 16485"),
                std::string::npos)
          << f.error().message;
    }
    std::vector<RasterTriangle> fewer(limit - 200, near_miss);
    fewer.push_back(whole);
    const FrameMap map = bake(fewer, o);
    EXPECT_EQ(map.stats.covered_texels, 64u) << samples << " samples";
    expect_matches(map, ref::rasterize(fewer, 8, 8, samples), 1e-4, "the last triangle owns every sample");
  }
  const std::vector<RasterTriangle> stack(40000, whole);
  EXPECT_EQ(bake(stack, one_tile(1)).stats.covered_texels, 64u);
}

TEST_F(UvRaster, DegenerateAndOutsideTrianglesCoverNothing) {
  const std::vector<RasterTriangle> none = {
      triangle_on(wavy_surface(), {{0.1, 0.1}, {0.5, 0.5}, {0.9, 0.9}}),    // collinear
      triangle_on(wavy_surface(), {{0.2, 0.3}, {0.2, 0.3}, {0.7, 0.1}}),    // two corners equal
      triangle_on(wavy_surface(), {{1.2, 0.1}, {1.9, 0.5}, {1.4, 0.9}}),    // outside [0, 1]^2
      triangle_on(wavy_surface(), {{5e6, 5e6}, {6e6, 5e6}, {5e6, 6e6}}),    // far outside: no error
  };
  FrameOptions o;
  o.width = 32;
  o.height = 32;
  o.padding = -1;
  const FrameMap map = bake(none, o);
  EXPECT_EQ(map.stats.covered_texels, 0u);
  EXPECT_EQ(map.stats.tiles_dispatched, 0);
  for (float v : map.texels) ASSERT_EQ(v, 0.0f);
  const FrameMap empty = bake({}, o);
  for (float v : empty.texels) ASSERT_EQ(v, 0.0f);
}

TEST_F(UvRaster, ErrorsNameTheProblem) {
  const auto quad = unit_quad();
  auto code_of = [&](std::span<const RasterTriangle> t, const FrameOptions& o) {
    try {
      bake_frames(*context_, t, o);
    } catch (const Failure& f) {
      return f.error().code;
    }
    return ErrorCode::internal;
  };
  for (auto change : std::vector<std::function<void(FrameOptions&)>>{
           [](FrameOptions& o) { o.width = 0; }, [](FrameOptions& o) { o.height = 40000; },
           [](FrameOptions& o) { o.samples = 2; }, [](FrameOptions& o) { o.padding = -2; },
           [](FrameOptions& o) { o.max_tile = 0; }}) {
    FrameOptions o;
    o.width = 8;
    o.height = 8;
    change(o);
    EXPECT_EQ(code_of(quad, o), ErrorCode::usage);
  }
  FrameOptions o;
  o.width = 8;
  o.height = 8;
  auto nan_uv = quad;
  nan_uv[1].uv[2][0] = std::nanf("");
  EXPECT_EQ(code_of(nan_uv, o), ErrorCode::input);
  auto nan_normal = quad;
  nan_normal[0].normal[1][2] = INFINITY;
  EXPECT_EQ(code_of(nan_normal, o), ErrorCode::input);
  auto far = quad;
  far[0].uv[1][0] = 1e6f;  // overlaps the texture, but its corner is beyond exact rasterization
  EXPECT_EQ(code_of(far, o), ErrorCode::input);
}

// The shading-pass interface (src/uv_raster.h): a diagnostic pass (compute/uv_raster_owners.comp) that
// writes each sample's owner, by global index through its attributes, and reads a per-band extra input,
// run beside the frames pass on one coverage. Owners must be the reference's, bands and padding must
// work on an 18-float output, and the frames must be those of bake_frames alone.
ShadingPass owners_pass(std::vector<int>& extra_calls) {
  ShadingPass pass;
  pass.shader = ShaderId::uv_raster_owners;
  pass.output_floats = 18;
  pass.attribute_texels = 1;
  pass.mask_channel = 16;
  // Tiles no triangle may cover are not dispatched: their texels take this (no owner, mask 0, no extra).
  pass.background.assign(18, 0.0f);
  std::fill_n(pass.background.begin(), 16, -1.0f);
  pass.fill_attributes = [](std::size_t triangle, float (*texels)[4]) { texels[0][0] = float(triangle); };
  pass.extra_texels = [](int y0, int y1) { return std::size_t(y1 - y0); };
  pass.fill_extra = [&extra_calls](int y0, int y1, float* texels) {
    extra_calls.push_back(y0);
    for (int y = y0; y < y1; ++y) texels[4 * (y - y0)] = float(1000 * y);
  };
  return pass;
}

TEST_F(UvRaster, ShadingPassesShareOneCoverage) {
  auto scene = padding_islands();
  const auto soup = random_soup(40, 7);
  scene.insert(scene.end(), soup.begin(), soup.end());
  struct Case {
    int width, height, samples, tile, padding;
    std::int64_t band;
  };
  for (Case c : {Case{64, 48, 1, 64, 0, 0}, Case{45, 38, 4, 8, 0, 300}, Case{33, 29, 16, 5, 3, 200},
                 Case{40, 36, 9, 16, -1, 0}}) {
    FrameOptions o;
    o.width = c.width;
    o.height = c.height;
    o.samples = c.samples;
    o.max_tile = c.tile;
    o.max_band_texels = c.band;
    o.padding = c.padding;
    const std::string what = std::to_string(c.width) + "x" + std::to_string(c.height) + " samples " +
                             std::to_string(c.samples) + " padding " + std::to_string(c.padding);
    std::vector<int> extra_calls;
    const ShadingPass passes[] = {frames_pass(scene), owners_pass(extra_calls)};
    const std::vector<FrameMap> maps = rasterize_and_shade(*context_, scene, o, passes);
    ASSERT_EQ(maps.size(), 2u);
    EXPECT_EQ(maps[0].floats_per_texel, kFrameFloats);
    EXPECT_EQ(maps[1].floats_per_texel, 18);
    ASSERT_EQ(maps[1].texels.size(), std::size_t(c.width) * c.height * 18);
    EXPECT_TRUE(maps[0].texels == bake(scene, o).texels) << what << ": frames differ from bake_frames alone";
    EXPECT_GT(extra_calls.size(), c.band > 0 ? 1u : 0u) << what;

    // Unpadded owners against the reference, sample by sample.
    o.padding = 0;
    const std::vector<FrameMap> unpadded = rasterize_and_shade(*context_, scene, o, passes);
    const ref::Frames want = ref::rasterize(scene, c.width, c.height, c.samples);
    int wrong = 0;
    for (int j = 0; j < c.height; ++j)
      for (int i = 0; i < c.width; ++i) {
        const float* got = &unpadded[1].texels[(std::size_t(j) * c.width + i) * 18];
        for (int q = 0; q < 16; ++q) {
          const int expected = q < c.samples ? want.owner[(std::size_t(j) * c.width + i) * c.samples + q] : -1;
          if (got[q] != float(expected) && ++wrong <= 5)
            ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") sample " << q << " owner " << got[q]
                          << ", reference " << expected;
        }
        if (got[16] != float(want.at(i, j, kFrameMask)) && ++wrong <= 5)
          ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") mask " << got[16];
        // Every texel the pass ran on has its extra input; texels of tiles not dispatched have none.
        if (got[17] != float(1000 * j + i) && !(got[17] == 0 && got[0] == -1) && ++wrong <= 5)
          ADD_FAILURE() << what << ": texel (" << i << ", " << j << ") extra " << got[17];
      }
    EXPECT_EQ(wrong, 0) << what;

    // Padding copies all 18 floats of the nearest covered texel, mask 0, exactly where the frames pad.
    if (c.padding != 0) {
      int mismatches = 0;
      for (std::size_t t = 0; t < std::size_t(c.width) * c.height; ++t) {
        const float* frames = &maps[0].texels[t * kFrameFloats];
        const float* plain_frames = &unpadded[0].texels[t * kFrameFloats];
        const float* owners = &maps[1].texels[t * 18];
        if (plain_frames[kFrameMask] > 0) {
          if (std::memcmp(owners, &unpadded[1].texels[t * 18], 18 * sizeof(float)) != 0 && ++mismatches <= 3)
            ADD_FAILURE() << what << ": covered texel " << t << " changed by padding";
          continue;
        }
        const bool padded = frames[3] != 0 || frames[4] != 0 || frames[5] != 0;  // N is a unit vector
        if (!padded) {  // as the pass wrote it (or zero, outside the dispatched tiles)
          if (std::memcmp(owners, &unpadded[1].texels[t * 18], 18 * sizeof(float)) != 0 && ++mismatches <= 3)
            ADD_FAILURE() << what << ": background texel " << t << " changed by padding";
          continue;
        }
        // The source: the covered texel whose frame was copied (P, N, T equal, mask 0).
        bool found = false;
        for (std::size_t u = 0; u < std::size_t(c.width) * c.height && !found; ++u) {
          const float* source = &unpadded[0].texels[u * kFrameFloats];
          if (source[kFrameMask] <= 0 || std::memcmp(source, frames, kFrameMask * sizeof(float)) != 0) continue;
          float expected[18];
          std::memcpy(expected, &unpadded[1].texels[u * 18], sizeof expected);
          expected[16] = 0.0f;
          found = std::memcmp(expected, owners, sizeof expected) == 0;
        }
        if (!found && ++mismatches <= 3) {
          std::string v;
          for (int f = 0; f < 18; ++f) v += " " + std::to_string(owners[f]);
          ADD_FAILURE() << what << ": padded texel " << t << " has no source:" << v;
        }
      }
      EXPECT_EQ(mismatches, 0) << what;
    }
  }
}

// A single pass finds its owners itself (no coverage pass, no owner map): the same owners, the same
// bits, as with the coverage pass, for every sample count, tiling and band split.
TEST_F(UvRaster, FusedCoverageMatchesTheCoveragePass) {
  auto scene = padding_islands();
  const auto soup = random_soup(40, 11);
  scene.insert(scene.end(), soup.begin(), soup.end());
  struct Case {
    int width, height, samples, tile;
    std::int64_t band;
  };
  for (Case c : {Case{64, 48, 1, 8, 0}, Case{45, 38, 4, 8, 300}, Case{33, 29, 16, 5, 200}, Case{40, 36, 9, 16, 0}}) {
    FrameOptions o;
    o.width = c.width;
    o.height = c.height;
    o.samples = c.samples;
    o.max_tile = c.tile;
    o.max_band_texels = c.band;
    o.padding = 0;
    const std::string what = std::to_string(c.width) + "x" + std::to_string(c.height) + " samples " +
                             std::to_string(c.samples) + " tile " + std::to_string(c.tile);
    std::vector<int> extra_calls;
    const ShadingPass owners[] = {owners_pass(extra_calls)};
    const std::vector<FrameMap> fused = rasterize_and_shade(*context_, scene, o, owners);
    o.fuse_coverage = false;
    const std::vector<FrameMap> separate = rasterize_and_shade(*context_, scene, o, owners);
    EXPECT_TRUE(fused[0].stats.fused_coverage) << what;
    EXPECT_FALSE(separate[0].stats.fused_coverage) << what;
    EXPECT_TRUE(fused[0].texels == separate[0].texels) << what << ": owners differ";
    const ref::Frames want = ref::rasterize(scene, c.width, c.height, c.samples);
    int wrong = 0;
    for (int j = 0; j < c.height; ++j)
      for (int i = 0; i < c.width; ++i)
        for (int q = 0; q < c.samples; ++q) {
          const float got = fused[0].texels[(std::size_t(j) * c.width + i) * 18 + std::size_t(q)];
          wrong += got != float(want.owner[(std::size_t(j) * c.width + i) * c.samples + q]);
        }
    EXPECT_EQ(wrong, 0) << what;
    const FrameMap frames_separate = bake(scene, o);  // o.fuse_coverage is false here
    o.fuse_coverage = true;
    EXPECT_TRUE(frames_separate.texels == bake(scene, o).texels) << what << ": frames differ";
  }
}

TEST_F(UvRaster, ShadingPassesAreValidated) {
  const auto quad = unit_quad();
  FrameOptions o;
  o.width = 8;
  o.height = 8;
  std::vector<int> calls;
  for (auto change : std::vector<std::function<void(ShadingPass&)>>{
           [](ShadingPass& p) { p.output_floats = 0; }, [](ShadingPass& p) { p.mask_channel = 18; },
           [](ShadingPass& p) { p.fill_attributes = nullptr; }, [](ShadingPass& p) { p.fill_extra = nullptr; },
           [](ShadingPass& p) { p.constants.push_back({KILN_SPEC_SAMPLES_PER_AXIS, 1}); }}) {
    ShadingPass pass = owners_pass(calls);
    change(pass);
    try {
      rasterize_and_shade(*context_, quad, o, {&pass, 1});
      ADD_FAILURE() << "accepted a bad pass";
    } catch (const Failure& f) {
      EXPECT_EQ(f.error().code, ErrorCode::usage) << f.error().message;
    }
  }
}

// Not a test (timings belong in `kiln bench`): `kiln_raster_tests --gtest_also_run_disabled_tests
// --gtest_filter=*Benchmark*` prints the stage's times at 4096^2, validation off as a bake runs it. The
// first bake also compiles the pipelines unless Mesa's shader cache is warm.
TEST(UvRasterBenchmark, DISABLED_Timings) {
  auto context = VulkanContext::create({"", false});
  const int side = 4096;
  auto report = [&](const char* what, std::span<const RasterTriangle> triangles, FrameOptions o) {
    o.width = side;
    o.height = side;
    const auto start = std::chrono::steady_clock::now();
    const FrameMap map = bake_frames(*context, triangles, o);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%-44s %zu triangles, samples %2d, padding %3d: host %.3f s (stage %.3f s), device %.3f s "
                "(coverage %.3f, shading %.3f), tiles %d/%d, covered %.1f %%\n",
                what, triangles.size(), o.samples, o.padding, wall, map.stats.host_seconds, map.stats.device_seconds,
                map.stats.coverage_seconds, map.stats.shading_seconds, map.stats.tiles_dispatched,
                map.stats.tiles_total, 100.0 * double(map.stats.covered_texels) / (double(side) * side));
  };
  std::vector<RasterTriangle> full;
  add_grid(full, wavy_surface(), 0, 0, 1, 1, 224, 224);  // 100352 triangles over the whole texture
  std::vector<RasterTriangle> sparse;  // the same count in 10 islands covering 10 % of it
  for (int k = 0; k < 10; ++k) {
    const double u = 0.03 + 0.19 * (k % 5), v = 0.1 + 0.5 * (k / 5), s = 0.1;
    add_grid(sparse, wavy_surface(), u, v, u + s, v + s, 71, 71);
  }
  FrameOptions o;
  o.padding = 0;
  if (const char* tile = std::getenv("KILN_RASTER_BENCH_TILE")) o.max_tile = std::atoi(tile);
  report("warm-up (pipelines compiled)", full, o);
  report("grid, 100 % of the texture", full, o);
  report("islands, 10 % of the texture", sparse, o);
  if (std::getenv("KILN_RASTER_BENCH_QUICK")) {  // the two cases of the targets, twice
    report("grid, 100 % of the texture", full, o);
    report("islands, 10 % of the texture", sparse, o);
    return;
  }
  o.padding = 16;
  report("grid, 100 % of the texture", full, o);
  report("islands, 10 % of the texture", sparse, o);
  o.padding = -1;
  report("islands, 10 % of the texture", sparse, o);
  o.padding = 0;
  o.samples = 4;
  report("grid, 100 % of the texture", full, o);
  report("islands, 10 % of the texture", sparse, o);
}

}  // namespace
}  // namespace kiln
