// gpu: the raster preview (src/preview.h) renders what it should: a flat quad seen head-on has the analytic
// Blinn-Phong colour at the centre pixel, the normal map is decoded as docs/conventions.md says, the depth
// test keeps the nearer surface, the displaced mesh of a ramp shades like the ramp's normal map, and
// parallax occlusion mapping moves the lookup only where the eye ray is slanted and the relief deep.
#include <glm/geometric.hpp>

#include <cmath>

#include "device_test.h"
#include "mesh_frames.h"
#include "preview.h"

namespace kiln {
namespace {

using glm::dvec3;

// One quad of side 1 at height z, facing `normal` (vertex normals), UVs (u, v) over [0, 1]^2:
// position (x0 + u, y0 + 1 - v, z), as the unit quad (docs/conventions.md).
ScenePrimitive quad(double x0, double y0, double z, double side, dvec3 normal) {
  ScenePrimitive p;
  const double uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (const auto& c : uv) {
    p.positions.push_back({x0 + side * c[0], y0 + side * (1 - c[1]), z});
    p.normals.push_back(glm::normalize(normal));
    p.uvs.push_back({c[0], c[1]});
  }
  p.indices = {0, 3, 2, 0, 2, 1};
  p.mode = "triangles";
  return p;
}

Scene scene_of(std::vector<ScenePrimitive> primitives) {
  Scene s;
  s.file = "test quads";
  for (ScenePrimitive& p : primitives) {
    s.triangles += p.indices.size() / 3;
    s.primitives.push_back(std::move(p));
  }
  return s;
}

NormalImage constant_map(dvec3 n, int size = 4) {
  NormalImage m;
  m.width = m.height = size;
  n = glm::normalize(n);
  for (int t = 0; t < size * size; ++t)
    for (int c = 0; c < 3; ++c) m.rgb.push_back(float(0.5 * n[c] + 0.5));
  return m;
}

// The shader's Blinn-Phong (PreviewView's comment) in double.
double blinn_phong(const PreviewView& v, dvec3 n, dvec3 l, dvec3 eye_dir) {
  n = glm::normalize(n), l = glm::normalize(l);
  const dvec3 h = glm::normalize(l + glm::normalize(eye_dir));
  const double ndl = std::max(glm::dot(n, l), 0.0);
  const double spec = ndl > 0 ? std::pow(std::max(glm::dot(n, h), 0.0), v.shininess) : 0.0;
  return v.albedo * (v.ambient + ndl) + v.specular * spec;
}

double srgb(double linear) {
  linear = std::clamp(linear, 0.0, 1.0);
  return linear <= 0.0031308 ? 12.92 * linear : 1.055 * std::pow(linear, 1.0 / 2.4) - 0.055;
}

class Preview : public test::DeviceTest {
 protected:
  // A 63x63 head-on view: the centre pixel (31, 31) looks straight down -z at the mesh's centre.
  PreviewView head_on(dvec3 light) {
    PreviewView v;
    v.width = v.height = 63;
    v.yaw_deg = 0, v.pitch_deg = 0;
    v.distance = 3.0;
    v.light = light;
    return v;
  }
  const float* centre(const PreviewImage& image) { return &image.rgba[(std::size_t(31) * 63 + 31) * 4]; }
};

TEST_F(Preview, FlatQuadHeadOnHasTheBlinnPhongColour) {
  const Scene scene = scene_of({quad(0, 0, 0, 1, {0, 0, 1})});
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  const NormalImage map = constant_map({0, 0, 1});
  PreviewInput input;
  input.scene = &scene, input.frames = &frames, input.normal_map = &map;
  const dvec3 light(0.6, 0, 0.8);
  const PreviewView view = head_on(light);
  const PreviewImage image = render_preview(*context_, input, PreviewMode::lit, view);
  ASSERT_EQ(image.width, 63);
  const double expected = blinn_phong(view, {0, 0, 1}, light, {0, 0, 1});
  EXPECT_GT(expected, 0.5);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(centre(image)[c], expected, 1e-4);
    EXPECT_NEAR(srgb(centre(image)[c]), srgb(expected), 1.0 / 255);
  }
  EXPECT_EQ(centre(image)[3], 1.0f);
  EXPECT_EQ(image.rgba[3], 0.0f) << "the corner pixel is background";
}

// --base-color: the diffuse term is multiplied by the texture's linear colour, the specular term is not.
TEST_F(Preview, BaseColourScalesTheDiffuseTerm) {
  const Scene scene = scene_of({quad(0, 0, 0, 1, {0, 0, 1})});
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  const NormalImage map = constant_map({0, 0, 1});
  NormalImage colour;
  colour.width = colour.height = 2;
  for (int t = 0; t < 4; ++t) colour.rgb.insert(colour.rgb.end(), {0.5f, 0.25f, 1.0f});
  PreviewInput input;
  input.scene = &scene, input.frames = &frames, input.normal_map = &map, input.base_color = &colour;
  const dvec3 light(0.6, 0, 0.8);
  const PreviewView view = head_on(light);
  const PreviewImage image = render_preview(*context_, input, PreviewMode::lit, view);
  const dvec3 n(0, 0, 1), l = glm::normalize(light), h = glm::normalize(l + dvec3(0, 0, 1));
  const double diffuse = view.albedo * (view.ambient + glm::dot(n, l));
  const double specular = view.specular * std::pow(glm::dot(n, h), view.shininess);
  const double c[3] = {0.5, 0.25, 1.0};
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(centre(image)[k], c[k] * diffuse + specular, 1e-4) << "channel " << k;
}

TEST_F(Preview, TiltedMapIsDecodedInTheTangentFrame) {
  // Unit quad: T = +x, B = +y, N = +z, so the world normal is the map's t; with --normal-y down the file
  // stores -t.y.
  const Scene scene = scene_of({quad(0, 0, 0, 1, {0, 0, 1})});
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  const dvec3 t = glm::normalize(dvec3(0.3, -0.4, 1.0));
  const NormalImage map = constant_map(t);
  PreviewInput input;
  input.scene = &scene, input.frames = &frames, input.normal_map = &map;
  const PreviewView view = head_on({0.2, 0.3, 1});
  const PreviewImage lit = render_preview(*context_, input, PreviewMode::lit, view);
  const double expected = blinn_phong(view, t, {0.2, 0.3, 1}, {0, 0, 1});
  EXPECT_NEAR(centre(lit)[0], expected, 1e-4);
  const PreviewImage normals = render_preview(*context_, input, PreviewMode::normals, view);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(centre(normals)[c], 0.5 * t[c] + 0.5, 1e-4) << c;
  input.decode.normal_y = NormalY::down;
  const PreviewImage down = render_preview(*context_, input, PreviewMode::normals, view);
  EXPECT_NEAR(centre(down)[1], 0.5 * -t.y + 0.5, 1e-4);
  input.decode.encoding = Encoding::signed_values;  // the unorm file read as signed: t = rgb
  const PreviewImage wrong = render_preview(*context_, input, PreviewMode::normals, view);
  EXPECT_GT(std::fabs(centre(wrong)[0] - centre(normals)[0]), 0.05);
}

TEST_F(Preview, NearerQuadHidesTheFartherOne) {
  // The near quad (tilted normal) is drawn first: without the depth test the far one would cover it.
  const dvec3 tilted(0.6, 0, 0.8);
  for (bool near_first : {true, false}) {
    std::vector<ScenePrimitive> quads = {quad(0.25, 0.25, 0.3, 0.5, tilted), quad(0, 0, 0, 1, {0, 0, 1})};
    if (!near_first) std::swap(quads[0], quads[1]);
    const Scene scene = scene_of(std::move(quads));
    const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
    const NormalImage map = constant_map({0, 0, 1});
    PreviewInput input;
    input.scene = &scene, input.frames = &frames, input.normal_map = &map;
    const PreviewImage image = render_preview(*context_, input, PreviewMode::normals, head_on({0, 0, 1}));
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(centre(image)[c], 0.5 * tilted[c] + 0.5, 1e-4) << near_first;
    // A pixel near the border sees only the far quad.
    const float* edge = &image.rgba[(std::size_t(31) * 63 + 20) * 4];
    EXPECT_NEAR(edge[2], 1.0, 1e-4) << near_first;
  }
}

TEST_F(Preview, DisplacedRampShadesLikeItsNormalMap) {
  // h = u on the unit quad with scale s: the surface z = s u has the normal (-s, 0, 1), which is the bump
  // formula's n' = normalize(-h_u, +h_v, 1) (docs/conventions.md) that a normal map would store.
  const double s = 0.4;
  const Scene scene = scene_of({quad(0, 0, 0, 1, {0, 0, 1})});
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  HeightField ramp;
  ramp.width = ramp.height = 32;
  for (int j = 0; j < 32; ++j)
    for (int i = 0; i < 32; ++i) ramp.texels.push_back(float((i + 0.5) / 32));
  const NormalImage map = constant_map({-s, 0, 1});
  PreviewInput input;
  input.scene = &scene, input.frames = &frames, input.normal_map = &map, input.height = &ramp;
  input.height_scale = s;
  input.wrap = Wrap::clamp;
  const dvec3 light(-0.5, 0.2, 1);
  const PreviewView view = head_on(light);
  const PreviewImage displaced = render_preview(*context_, input, PreviewMode::displaced, view);
  // About one sub-triangle edge per height texel along the longest UV edge (the diagonal, 45.3 texels).
  EXPECT_EQ(displaced.subdivision, 46);
  EXPECT_EQ(displaced.triangles, 2u * 46 * 46);
  const PreviewImage lit = render_preview(*context_, input, PreviewMode::lit, view);
  // The displaced centre point is (0.5, 0.5, s/2), straight below the eye: the view direction is +z.
  const double expected = blinn_phong(view, {-s, 0, 1}, light, {0, 0, 1});
  EXPECT_NEAR(centre(displaced)[0], expected, 2e-3);
  EXPECT_NEAR(srgb(centre(displaced)[0]), srgb(centre(lit)[0]), 1.0 / 255);
}

TEST_F(Preview, ParallaxShiftsTheLookupAlongTheEyeRay) {
  // A map whose normal turns along u. With h = 1 everywhere there is no relief (depth |s| (1 - h) = 0): the
  // parallax picture is the lit one. With h = 0 the ray goes down s before it meets the relief: straight
  // down at the centre (no shift), sideways elsewhere.
  const Scene scene = scene_of({quad(0, 0, 0, 1, {0, 0, 1})});
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, true);
  NormalImage map;
  map.width = 64, map.height = 1;
  for (int i = 0; i < 64; ++i) {
    const dvec3 n = glm::normalize(dvec3(std::sin(6.28 * (i + 0.5) / 64), 0, 1));
    for (int c = 0; c < 3; ++c) map.rgb.push_back(float(0.5 * n[c] + 0.5));
  }
  HeightField flat;
  flat.width = flat.height = 8;
  flat.texels.assign(64, 1.0f);
  PreviewInput input;
  input.scene = &scene, input.frames = &frames, input.normal_map = &map, input.height = &flat;
  input.height_scale = 0.2;
  const PreviewView view = head_on({0.3, 0.2, 1});
  const PreviewImage lit = render_preview(*context_, input, PreviewMode::lit, view);
  const PreviewImage same = render_preview(*context_, input, PreviewMode::parallax, view);
  double most = 0;
  for (std::size_t k = 0; k < lit.rgba.size(); ++k) most = std::max(most, double(std::fabs(lit.rgba[k] - same.rgba[k])));
  EXPECT_LT(most, 1e-5);
  flat.texels.assign(64, 0.0f);
  const PreviewImage deep = render_preview(*context_, input, PreviewMode::parallax, view);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(centre(deep)[c], centre(lit)[c], 1e-4);
  // Pixel (22, 31) sees the quad at x = 0.5 + x_ndc tan(20 deg) 3 (the eye 3 above its centre); the ray
  // (x - 0.5, 0, -3) moves s (x - 0.5) / 3 along u (P_u = +x) on its way down to the relief.
  const double offset = ((22.5 / 63) * 2 - 1) * std::tan(20.0 * std::numbers::pi / 180) * 3;
  const double u = 0.5 + offset, shifted = u + 0.2 * offset / 3;
  auto lit_at = [&](double at) {  // the map sampled bilinearly at `at`, lit at the fragment (u, 0.5, 0)
    const double x = at * 64 - 0.5, f = x - std::floor(x);
    const int i = int(std::floor(x));
    dvec3 n(0.0);
    for (int c = 0; c < 3; ++c) n[c] = (1 - f) * map.rgb[std::size_t(i) * 3 + c] + f * map.rgb[std::size_t(i + 1) * 3 + c];
    return blinn_phong(view, 2.0 * n - 1.0, {0.3, 0.2, 1}, dvec3(0.5, 0.5, 3) - dvec3(u, 0.5, 0));
  };
  const std::size_t side = (std::size_t(31) * 63 + 22) * 4;
  EXPECT_NEAR(lit.rgba[side], lit_at(u), 2e-3);
  EXPECT_NEAR(deep.rgba[side], lit_at(shifted), 2e-3);
  EXPECT_GT(std::fabs(lit_at(shifted) - lit_at(u)), 4e-3);
}

}  // namespace
}  // namespace kiln
