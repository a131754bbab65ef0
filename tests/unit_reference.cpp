// Unit tests that pin the reference's maths to analytic truth (no device).
#include <gtest/gtest.h>

#include <cmath>

#include "reference.h"

namespace kiln {
namespace {

// h(u, v) = a u + b v sampled at texel centres.
HeightField ramp(int w, int h, double a, double b) {
  HeightField f;
  f.width = w;
  f.height = h;
  f.texels.resize(std::size_t(w) * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) f.texels[j * w + i] = float(a * (i + 0.5) / w + b * (j + 0.5) / h);
  return f;
}

TEST(Reference, EveryFilterGivesARampItsExactSlope) {
  const HeightField f = ramp(32, 16, 0.5, 0.25);
  for (Filter filter : {Filter::central, Filter::sobel, Filter::scharr, Filter::prewitt}) {
    reference::NormalOptions o;
    o.filter = filter;
    o.height_scale = 2.0;
    for (int j = 1; j < 15; ++j)
      for (int i = 1; i < 31; ++i) {
        double hu, hv;
        reference::derivatives_at(f, i, j, o, hu, hv);
        EXPECT_NEAR(hu, 2.0 * 0.5, 1e-5) << to_string(filter);
        EXPECT_NEAR(hv, 2.0 * 0.25, 1e-5) << to_string(filter);
      }
  }
}

TEST(Reference, UnitQuadNormalIsMinusHuPlusHv) {
  // docs/conventions.md: on the unit quad n' = normalize(-h_u, +h_v, 1). Height rising to the right
  // (+u) tilts the normal left (-x); rising downwards in the image (+v) tilts it up (+y).
  const HeightField f = ramp(16, 16, 1.0, 0.0);
  reference::NormalOptions o;
  o.height_scale = 1.0;
  auto texels = reference::bake_normals(f, o);
  const auto& t = texels[8 * 16 + 8].t;
  EXPECT_NEAR(t[0], -1 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(t[1], 0.0, 1e-9);
  EXPECT_NEAR(t[2], 1 / std::sqrt(2.0), 1e-6);
  const HeightField g = ramp(16, 16, 0.0, 1.0);
  auto down = reference::bake_normals(g, o);
  EXPECT_NEAR(down[8 * 16 + 8].t[1], 1 / std::sqrt(2.0), 1e-6);
}

TEST(Reference, EncodingsAndGreenDirection) {
  const double t[3] = {0.6, 0.0, 0.8};
  const double s[3] = {0.0, 0.6, 0.8};
  reference::NormalOptions o;
  double rgb[3];
  reference::encode(t, o, rgb);
  EXPECT_DOUBLE_EQ(rgb[0], 0.8);
  EXPECT_DOUBLE_EQ(rgb[2], 0.9);
  o.normal_y = NormalY::down;
  reference::encode(s, o, rgb);
  EXPECT_DOUBLE_EQ(rgb[1], 0.2);  // stores -y
  o.encoding = Encoding::signed_values;
  reference::encode(s, o, rgb);
  EXPECT_DOUBLE_EQ(rgb[1], -0.6);
  float stored[3] = {float(rgb[0]), float(rgb[1]), float(rgb[2])};
  double back[3];
  reference::decode(stored, o, back);
  EXPECT_NEAR(reference::angle_degrees(back, s), 0.0, 1e-5);
}

TEST(Reference, ResamplingSameSizeIsTheIdentityOfPositions) {
  // At the height map's own size the bilinear weights are (1, 0, 0, 0): the texel's own derivative.
  HeightField f = ramp(8, 8, 0.3, 0.1);
  f.texels[3 * 8 + 4] += 0.2f;
  reference::NormalOptions o;
  o.output_width = 8;
  o.output_height = 8;
  auto a = reference::bake_normals(f, o);
  o.output_width = o.output_height = 0;
  auto b = reference::bake_normals(f, o);
  for (std::size_t k = 0; k < a.size(); ++k)
    for (int c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(a[k].rgb[c], b[k].rgb[c]);
}

TEST(Reference, AngleIsAccurateForTinyAngles) {
  const double a[3] = {0, 0, 1};
  const double b[3] = {1e-7, 0, 1};
  EXPECT_NEAR(reference::angle_degrees(a, b), 1e-7 * 180 / M_PI, 1e-15);
}

}  // namespace
}  // namespace kiln
