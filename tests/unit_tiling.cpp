// Unit tests of tiling: wrap modes, source intervals, band and tile plans, wrapped gathers.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "reference.h"
#include "test_support.h"
#include "tiling.h"

namespace kiln {
namespace {

TEST(WrapIndex, FollowsTheConventions) {
  // n = 4: repeat ..., 2, 3 | 0 1 2 3 | 0, 1; clamp 0 | ... | 3; mirror 1, 0 | 0 1 2 3 | 3, 2.
  const int repeat[] = {2, 3, 0, 1, 2, 3, 0, 1};
  const int clamp[] = {0, 0, 0, 1, 2, 3, 3, 3};
  const int mirror[] = {1, 0, 0, 1, 2, 3, 3, 2};
  for (int k = 0; k < 8; ++k) {
    EXPECT_EQ(wrap_index(k - 2, 4, Wrap::repeat), repeat[k]) << k - 2;
    EXPECT_EQ(wrap_index(k - 2, 4, Wrap::clamp), clamp[k]) << k - 2;
    EXPECT_EQ(wrap_index(k - 2, 4, Wrap::mirror), mirror[k]) << k - 2;
  }
  // Far outside and tiny axes.
  EXPECT_EQ(wrap_index(-9, 4, Wrap::repeat), 3);
  EXPECT_EQ(wrap_index(9, 4, Wrap::mirror), 1);  // 9 mod 8 = 1
  for (Wrap w : {Wrap::repeat, Wrap::clamp, Wrap::mirror})
    for (int i = -5; i <= 5; ++i) EXPECT_EQ(wrap_index(i, 1, w), 0);
}

TEST(SourceInterval, SameSizeReadsOneTexelEitherSide) {
  int first = 0, last = 0;
  source_interval(10, 20, 64, 64, first, last);
  EXPECT_EQ(first, 9);
  EXPECT_EQ(last, 20);
}

TEST(SourceInterval, ResampledCoversEveryBilinearStencil) {
  // For each output range, every height texel the reference reads lies inside the interval.
  for (auto [no, n] : {std::pair{50, 37}, std::pair{20, 64}, std::pair{7, 3}, std::pair{64, 1000}}) {
    for (int a = 0; a < no; a += 3) {
      const int b = std::min(no, a + 5);
      int first = 0, last = 0;
      source_interval(a, b, no, n, first, last);
      for (int i = a; i < b; ++i) {
        const double x = (i + 0.5) * n / no - 0.5;
        const int x0 = int(std::floor(x));
        EXPECT_LE(first, x0 - 1) << no << " " << n << " " << i;
        EXPECT_GE(last, x0 + 2) << no << " " << n << " " << i;
      }
    }
  }
}

TEST(PlanTiles, CoversEveryTexelOnceWithinLimits) {
  TileLimits limits;
  limits.max_tile_width = 37;
  limits.max_band_texels = 1000;
  limits.row_multiple = 16;
  limits.left_halo = 4;
  limits.pitch_multiple = 4;
  const TilePlan plan = plan_tiles(130, 70, 130, 70, limits);
  std::vector<int> covered(130 * 70, 0);
  int expected_y = 0;
  for (const Band& band : plan.bands) {
    EXPECT_EQ(band.y0, expected_y);
    expected_y += band.height;
    // Within the budget of 1000 texels (7 rows of 130: less than one strip, so not rounded to 16).
    EXPECT_LE(std::int64_t(band.height) * 130, 1000);
    if (&band != &plan.bands.back()) {
      EXPECT_EQ(band.height, 7);
    }
    for (const Tile& t : band.tiles) {
      EXPECT_LE(t.width, 37);
      EXPECT_EQ(t.source_width % 4, 0);
      EXPECT_LE(t.source_x0, t.x0 - 4);
      for (int j = t.y0; j < t.y0 + t.height; ++j)
        for (int i = t.x0; i < t.x0 + t.width; ++i) ++covered[j * 130 + i];
    }
  }
  EXPECT_EQ(expected_y, 70);
  for (int c : covered) ASSERT_EQ(c, 1);
}

TEST(PlanTiles, BandHeightsAreWholeStripsWhenTheBudgetAllows) {
  TileLimits limits;
  limits.max_band_texels = 100 * 40;  // 40 rows of 100 -> 32, a multiple of 16
  const TilePlan plan = plan_tiles(100, 90, 100, 90, limits);
  ASSERT_EQ(plan.bands.size(), 3u);
  EXPECT_EQ(plan.bands[0].height, 32);
  EXPECT_EQ(plan.bands[1].height, 32);
  EXPECT_EQ(plan.bands[2].height, 26);
}

TEST(PlanTiles, BandsShrinkToFitTheTexelBufferLimit) {
  TileLimits limits;
  limits.max_buffer_texels = 20000;
  limits.max_band_texels = 1 << 20;
  const TilePlan plan = plan_tiles(1000, 1000, 1000, 1000, limits);
  for (const Band& band : plan.bands) {
    std::int64_t source = 0;
    for (const Tile& t : band.tiles) source += std::int64_t(t.source_width) * t.source_height;
    EXPECT_LE(source, limits.max_buffer_texels);
  }
}

TEST(GatherHeightRegion, AppliesTheWrapModeToEveryTexel) {
  const HeightField h = test::random_heights(9, 5, 7);
  for (Wrap w : {Wrap::repeat, Wrap::clamp, Wrap::mirror}) {
    const int x0 = -6, y0 = -3, rw = 24, rh = 12;  // wider than the map on both sides
    std::vector<float> region(std::size_t(rw) * rh);
    gather_height_region(h.texels.data(), h.width, h.height, w, x0, y0, rw, rh, region.data());
    for (int j = 0; j < rh; ++j)
      for (int i = 0; i < rw; ++i)
        ASSERT_EQ(region[j * rw + i], float(reference::height_at(h, x0 + i, y0 + j, w, false)))
            << to_string(w) << " " << i << " " << j;
  }
}

TEST(GatherHeightRegion, RegionEntirelyOutsideTheMap) {
  const HeightField h = test::random_heights(4, 4, 3);
  std::vector<float> region(3 * 2);
  gather_height_region(h.texels.data(), 4, 4, Wrap::repeat, -20, 9, 3, 2, region.data());
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 3; ++i)
      EXPECT_EQ(region[j * 3 + i], float(reference::height_at(h, -20 + i, 9 + j, Wrap::repeat, false)));
}

}  // namespace
}  // namespace kiln
