// normal_eval: the evaluator must report ~0 for a map that encodes the exact truth, and must notice every
// way a map can be wrong (green flipped, the other bitangent rule, the wrong owner of a texel, the wrong
// height scale). The maps are made by the tests' own small encoder of CONVENTIONS.md, not by kiln.
#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>

#include <cmath>
#include <functional>
#include <numbers>

#include "analytic.h"
#include "mesh_frames.h"
#include "normal_eval.h"

namespace kiln {
namespace {

using glm::dvec2;
using glm::dvec3;
using glm::dvec4;

// The unit quad as a mesh: position (u, 1 - v, 0), normal +z, TANGENT (+x, +1), as in gltf_builder.h.
ScenePrimitive unit_quad() {
  ScenePrimitive p;
  p.positions = {{0, 1, 0}, {1, 1, 0}, {1, 0, 0}, {0, 0, 0}};
  p.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  p.normals.assign(4, dvec3(0, 0, 1));
  p.tangents.assign(4, dvec4(1, 0, 0, 1));
  p.indices = {0, 3, 2, 0, 2, 1};
  return p;
}

Scene scene_of(std::vector<ScenePrimitive> primitives) {
  Scene s;
  s.file = "memory.glb";
  for (const ScenePrimitive& p : primitives) s.triangles += p.indices.size() / 3;
  s.primitives = std::move(primitives);
  return s;
}

dvec3 store(dvec3 t, const NormalDecode& d) {
  if (d.normal_y == NormalY::down) t.y = -t.y;
  return d.encoding == Encoding::unorm ? 0.5 * t + 0.5 : t;
}

// The test's encoder: for every texel centre, `owner(u, v)` gives the triangle (index into the scene's
// flattened triangles, -1: none) and barycentrics; the exact bump normal is encoded in that triangle's
// frame as CONVENTIONS.md says (t = normalize(M^-1 n'), M = [T B N]).
using Owner = std::function<int(double u, double v, double b[3])>;

NormalImage encode(const Scene& scene, int width, int height, AnalyticField field, double scale, const Owner& owner,
                   const NormalDecode& d = {}) {
  const std::vector<PrimitiveFrames> frames = corner_frames(scene, false);
  struct Corner {
    dvec3 n, t, b;
    double w;
  };
  struct Tri {
    Corner c[3];
    dvec3 pu, pv;
    glm::dmat3 linear;
  };
  std::vector<Tri> tris;
  for (std::size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const ScenePrimitive& p = scene.primitives[pi];
    const glm::dmat3 linear(p.world), nm = glm::transpose(glm::inverse(linear));
    const double mirror = glm::determinant(linear) < 0 ? -1 : 1;
    for (std::size_t c = 0; c < p.indices.size(); c += 3) {
      Tri t;
      t.linear = linear;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = p.indices[c + k];
        t.c[k].n = glm::normalize(nm * p.normals[v]);
        t.c[k].t = glm::normalize(linear * dvec3(frames[pi].tangents[c + k]));
        t.c[k].w = frames[pi].tangents[c + k].w * mirror;
        t.c[k].b = t.c[k].w * glm::cross(t.c[k].n, t.c[k].t);
      }
      const std::uint32_t a = p.indices[c], b = p.indices[c + 1], e = p.indices[c + 2];
      const glm::dmat2 uv(p.uvs[b] - p.uvs[a], p.uvs[e] - p.uvs[a]);  // columns: the two edges in UV
      const glm::dmat2 inv = glm::inverse(uv);
      // [P_u P_v] = [e1 e2] * inverse([duv1 duv2])
      const dvec3 e1 = linear * (p.positions[b] - p.positions[a]), e2 = linear * (p.positions[e] - p.positions[a]);
      t.pu = e1 * inv[0][0] + e2 * inv[0][1];
      t.pv = e1 * inv[1][0] + e2 * inv[1][1];
      tris.push_back(t);
    }
  }
  NormalImage image;
  image.width = width;
  image.height = height;
  image.rgb.assign(std::size_t(width) * height * 3, 0.5f);
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i) {
      const double u = (i + 0.5) / width, v = (j + 0.5) / height;
      double b[3];
      const int index = owner(u, v, b);
      if (index < 0) continue;
      const Tri& t = tris[std::size_t(index)];
      dvec3 n(0), T(0), B(0);
      for (int k = 0; k < 3; ++k) {
        n += b[k] * t.c[k].n;
        T += b[k] * t.c[k].t;
        B += b[k] * t.c[k].b;
      }
      if (d.bitangent == Bitangent::pixel) {
        int major = 0;
        for (int k = 1; k < 3; ++k)
          if (b[k] > b[major]) major = k;
        B = t.c[major].w * glm::cross(n, T);
      }
      const dvec3 N = n;
      n = glm::normalize(n);
      const HeightSample h = evaluate_analytic(field, u, v);
      const dvec3 r1 = glm::cross(t.pv, n), r2 = glm::cross(n, t.pu);
      const double det = glm::dot(t.pu, r1);
      const dvec3 truth = glm::normalize(n - (scale * h.h_u * r1 + scale * h.h_v * r2) / det);
      dvec3 stored;
      if (d.space == NormalSpace::object) {
        stored = store(glm::normalize(glm::transpose(t.linear) * truth), NormalDecode{});
      } else {
        stored = store(glm::normalize(glm::inverse(glm::dmat3(T, B, N)) * truth), d);
      }
      for (int c = 0; c < 3; ++c) image.rgb[(std::size_t(j) * width + i) * 3 + c] = float(stored[c]);
    }
  return image;
}

// Barycentrics of (u, v) in a UV triangle; true when inside (or on an edge).
bool barycentrics(dvec2 a, dvec2 b, dvec2 c, double u, double v, double out[3]) {
  const double area = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
  out[0] = ((b.x - u) * (c.y - v) - (c.x - u) * (b.y - v)) / area;
  out[1] = ((c.x - u) * (a.y - v) - (a.x - u) * (c.y - v)) / area;
  out[2] = 1 - out[0] - out[1];
  return out[0] >= 0 && out[1] >= 0 && out[2] >= 0;
}

// The owner function of one primitive whose triangles do not overlap and whose edges no centre touches.
Owner plain_owner(const ScenePrimitive& p, int first_triangle = 0) {
  return [p, first_triangle](double u, double v, double b[3]) {
    for (std::size_t c = 0; c < p.indices.size(); c += 3)
      if (barycentrics(p.uvs[p.indices[c]], p.uvs[p.indices[c + 1]], p.uvs[p.indices[c + 2]], u, v, b))
        return first_triangle + int(c / 3);
    return -1;
  };
}

NormalEvalStats evaluate(const Scene& s, const NormalImage& image, AnalyticField field, double scale,
                         const NormalDecode& d = {}, bool invert = false) {
  NormalEvalOptions o;
  o.field = field;
  o.height_scale = scale;
  o.invert_height = invert;
  o.decode = d;
  return evaluate_normal_image(s, corner_frames(s, false), image, o);
}

// A curved, mirrored patch: a quarter cylinder around y (normals turning 90 degrees across it) whose
// UVs run against x (so MikkTSpace gives w = -1). 64x48 texels: no texel centre lies on the diagonal.
ScenePrimitive mirrored_cylinder_patch() {
  ScenePrimitive p;
  const double a0 = -std::numbers::pi / 4, a1 = std::numbers::pi / 4;
  auto at = [](double a, double y) { return dvec3(std::sin(a), y, std::cos(a)); };
  p.positions = {at(a0, 1), at(a1, 1), at(a1, 0), at(a0, 0)};
  p.normals = {at(a0, 0), at(a1, 0), at(a1, 0), at(a0, 0)};
  p.uvs = {{1, 0}, {0, 0}, {0, 1}, {1, 1}};  // u decreases with x: mirrored
  p.indices = {0, 3, 2, 0, 2, 1};
  return p;
}

TEST(NormalEval, ExactTruthOnTheUnitQuadGivesZero) {
  const Scene s = scene_of({unit_quad()});
  for (AnalyticField field : analytic_fields()) {
    const NormalImage image = encode(s, 64, 48, field, 0.05, plain_owner(s.primitives[0]));
    const NormalEvalStats st = evaluate(s, image, field, 0.05);
    EXPECT_EQ(st.error.count, 64u * 48u) << analytic_field_name(field);
    EXPECT_EQ(st.uncovered, 0u);
    EXPECT_EQ(st.degenerate, 0u);
    EXPECT_LT(st.error.max_deg, 1e-3) << analytic_field_name(field);
    EXPECT_LE(st.error.mean_deg, st.error.p99_deg + 1e-12);
    EXPECT_LE(st.error.p99_deg, st.error.max_deg);
  }
}

TEST(NormalEval, UnitQuadTruthIsTheClosedForm) {
  // On the unit quad n' = normalize(-h_u, +h_v, 1) (docs/conventions.md): a map written from the closed
  // form alone, with no frames at all, must measure ~0.
  const Scene s = scene_of({unit_quad()});
  const double scale = 0.1;
  NormalImage image;
  image.width = 40;
  image.height = 30;
  for (int j = 0; j < 30; ++j)
    for (int i = 0; i < 40; ++i) {
      const HeightSample h = evaluate_analytic(AnalyticField::bumps, (i + 0.5) / 40, (j + 0.5) / 30);
      const dvec3 n = glm::normalize(dvec3(-scale * h.h_u, scale * h.h_v, 1));
      for (int c = 0; c < 3; ++c) image.rgb.push_back(float(0.5 * n[c] + 0.5));
    }
  const NormalEvalStats st = evaluate(s, image, AnalyticField::bumps, scale);
  EXPECT_LT(st.error.max_deg, 1e-3);
  // The wrong height scale, and the inverted height, are seen.
  EXPECT_GT(evaluate(s, image, AnalyticField::bumps, 0.05).error.max_deg, 1.0);
  EXPECT_GT(evaluate(s, image, AnalyticField::bumps, scale, {}, true).error.max_deg, 5.0);
}

TEST(NormalEval, FlippedGreenIsDetectedAndDecodeOptionsRoundTrip) {
  const Scene s = scene_of({unit_quad()});
  const NormalImage up = encode(s, 64, 48, AnalyticField::sines, 0.05, plain_owner(s.primitives[0]));
  NormalDecode down;
  down.normal_y = NormalY::down;
  EXPECT_GT(evaluate(s, up, AnalyticField::sines, 0.05, down).error.mean_deg, 1.0);
  const NormalImage stored_down = encode(s, 64, 48, AnalyticField::sines, 0.05, plain_owner(s.primitives[0]), down);
  EXPECT_LT(evaluate(s, stored_down, AnalyticField::sines, 0.05, down).error.max_deg, 1e-3);
  EXPECT_GT(evaluate(s, stored_down, AnalyticField::sines, 0.05).error.mean_deg, 1.0);
  NormalDecode signed_values;
  signed_values.encoding = Encoding::signed_values;
  const NormalImage raw = encode(s, 64, 48, AnalyticField::sines, 0.05, plain_owner(s.primitives[0]), signed_values);
  EXPECT_LT(evaluate(s, raw, AnalyticField::sines, 0.05, signed_values).error.max_deg, 1e-3);
  EXPECT_GT(evaluate(s, raw, AnalyticField::sines, 0.05).error.mean_deg, 1.0);
  // Inverted heights: encoded with 1 - h, measured with --invert-height.
  const NormalImage inverted = encode(s, 64, 48, AnalyticField::sines, -0.05, plain_owner(s.primitives[0]));
  EXPECT_LT(evaluate(s, inverted, AnalyticField::sines, 0.05, {}, true).error.max_deg, 1e-3);
}

TEST(NormalEval, BitangentRuleOnAMirroredCurvedIslandIsDetected) {
  const Scene s = scene_of({mirrored_cylinder_patch()});
  ASSERT_LT(corner_frames(s, false)[0].tangents[0].w, 0.0) << "the patch must be mirrored";
  NormalDecode vertex, pixel;
  pixel.bitangent = Bitangent::pixel;
  const Owner owner = plain_owner(s.primitives[0]);
  const NormalImage v_map = encode(s, 64, 48, AnalyticField::sines, 0.2, owner, vertex);
  const NormalImage p_map = encode(s, 64, 48, AnalyticField::sines, 0.2, owner, pixel);
  const NormalEvalStats vv = evaluate(s, v_map, AnalyticField::sines, 0.2, vertex);
  const NormalEvalStats pp = evaluate(s, p_map, AnalyticField::sines, 0.2, pixel);
  EXPECT_EQ(vv.error.count, 64u * 48u);
  EXPECT_LT(vv.error.max_deg, 1e-3);
  EXPECT_LT(pp.error.max_deg, 1e-3);
  EXPECT_GT(evaluate(s, v_map, AnalyticField::sines, 0.2, pixel).error.max_deg, 0.5);
  EXPECT_GT(evaluate(s, p_map, AnalyticField::sines, 0.2, vertex).error.max_deg, 0.5);
  // Decoded with the mirroring ignored (TANGENT.w = +1 on the mirrored island), the same map is far off.
  ScenePrimitive unmirrored = s.primitives[0];
  const std::vector<PrimitiveFrames> frames = corner_frames(s, false);
  unmirrored.tangents.assign(unmirrored.positions.size(), dvec4(0));
  for (std::size_t c = 0; c < unmirrored.indices.size(); ++c)
    unmirrored.tangents[unmirrored.indices[c]] = dvec4(dvec3(frames[0].tangents[c]), 1.0);
  EXPECT_GT(evaluate(scene_of({unmirrored}), v_map, AnalyticField::sines, 0.2).error.mean_deg, 1.0);
}

TEST(NormalEval, SharedEdgeCentresBelongToTheTopLeftTriangle) {
  // 128x128: the quad's diagonal runs through the centres (i, i). A fold along the diagonal gives the two
  // triangles different normals, so taking the wrong one for a diagonal texel is a large error.
  // A crease: the triangles share no vertex, and the second one's normals tilt.
  ScenePrimitive p = unit_quad();
  p.positions.push_back(p.positions[0]);
  p.positions.push_back(p.positions[2]);
  p.positions.push_back(p.positions[1]);
  p.uvs.push_back(p.uvs[0]);
  p.uvs.push_back(p.uvs[2]);
  p.uvs.push_back(p.uvs[1]);
  p.normals.resize(7, glm::normalize(dvec3(0, 0.4, 1)));
  p.indices = {0, 3, 2, 4, 5, 6};
  p.tangents.clear();  // MikkTSpace
  const Scene s = scene_of({p});
  // The top-left rule (docs/conventions.md): a centre on the diagonal enters, nudged right (+u), the
  // triangle with u > v: triangle 1.
  const Owner owner = [&](double u, double v, double b[3]) {
    if (u >= v) {
      barycentrics(p.uvs[4], p.uvs[5], p.uvs[6], u, v, b);
      return 1;
    }
    barycentrics(p.uvs[0], p.uvs[3], p.uvs[2], u, v, b);
    return 0;
  };
  const NormalImage image = encode(s, 128, 128, AnalyticField::bumps, 0.05, owner);
  const NormalEvalStats st = evaluate(s, image, AnalyticField::bumps, 0.05);
  EXPECT_EQ(st.error.count, 128u * 128u);
  EXPECT_LT(st.error.max_deg, 1e-3);
  // Owned the other way, the diagonal (and only it) is wrong.
  const Owner other = [&](double u, double v, double b[3]) {
    if (u > v) {
      barycentrics(p.uvs[4], p.uvs[5], p.uvs[6], u, v, b);
      return 1;
    }
    barycentrics(p.uvs[0], p.uvs[3], p.uvs[2], u, v, b);
    return 0;
  };
  const NormalEvalStats wrong = evaluate(s, encode(s, 128, 128, AnalyticField::bumps, 0.05, other), AnalyticField::bumps, 0.05);
  EXPECT_GT(wrong.error.max_deg, 1.0);
  EXPECT_LT(wrong.error.p99_deg, 1e-3);  // 128 of 16384 texels: under 1 %
}

TEST(NormalEval, OverlappingIslandsTakeTheLowestTriangle) {
  // Two quads on the same UV square; the second one is stretched (3 times wider, half as tall), so the
  // same heights tilt its normals differently. Texels belong to the first.
  ScenePrimitive a = unit_quad(), b = unit_quad();
  b.world = glm::scale(glm::dmat4(1.0), dvec3(3, 0.5, 1));
  const Scene s = scene_of({a, b});
  const NormalImage image = encode(s, 64, 48, AnalyticField::sines, 0.05, plain_owner(a));
  const NormalEvalStats st = evaluate(s, image, AnalyticField::sines, 0.05);
  EXPECT_EQ(st.error.count, 64u * 48u);
  EXPECT_LT(st.error.max_deg, 1e-3);
  const NormalImage from_second = encode(s, 64, 48, AnalyticField::sines, 0.05, plain_owner(b, 2));
  EXPECT_GT(evaluate(s, from_second, AnalyticField::sines, 0.05).error.mean_deg, 1.0);
}

TEST(NormalEval, RigidTransformsFarFromTheOriginLoseNothing) {
  // A tangent-space map does not change when its object moves: the unit quad's exact map must still
  // measure ~0 on a rotated copy 10^7 units away (P_u, P_v come from local positions).
  const Scene here = scene_of({unit_quad()});
  const NormalImage image = encode(here, 64, 48, AnalyticField::sines_hf, 0.002, plain_owner(here.primitives[0]));
  ScenePrimitive far = unit_quad();
  far.world = glm::translate(glm::dmat4(1.0), dvec3(1e7, -3e7, 2e7)) *
              glm::rotate(glm::dmat4(1.0), 0.7, glm::normalize(dvec3(1, 2, 3)));
  for (dvec3& q : far.positions) q += dvec3(1e7, 1e7, 0);  // far in local space too
  const NormalEvalStats st = evaluate(scene_of({far}), image, AnalyticField::sines_hf, 0.002);
  EXPECT_EQ(st.error.count, 64u * 48u);
  EXPECT_LT(st.error.max_deg, 1e-3);
  // A mirroring transform flips w, so the same map still fits.
  ScenePrimitive mirrored = unit_quad();
  mirrored.world = glm::scale(glm::dmat4(1.0), dvec3(-1, 1, 1));
  EXPECT_LT(evaluate(scene_of({mirrored}), image, AnalyticField::sines_hf, 0.002).error.max_deg, 1e-3);
}

TEST(NormalEval, ObjectSpaceMapsIgnoreTheNodeTransform) {
  ScenePrimitive p = mirrored_cylinder_patch();
  p.world = glm::rotate(glm::dmat4(1.0), 0.5, dvec3(0, 1, 0));
  const Scene s = scene_of({p});
  NormalDecode os;
  os.space = NormalSpace::object;
  const NormalImage image = encode(s, 64, 48, AnalyticField::bumps, 0.1, plain_owner(p), os);
  EXPECT_LT(evaluate(s, image, AnalyticField::bumps, 0.1, os).error.max_deg, 1e-3);
  // The same vectors read as tangent space are wrong.
  EXPECT_GT(evaluate(s, image, AnalyticField::bumps, 0.1).error.mean_deg, 5.0);
}

TEST(NormalEval, UncoveredAndDegenerateTexelsAreCountedNotMeasured) {
  // One triangle of the quad (half the texels) and a triangle with UV area but no 3D area.
  ScenePrimitive p = unit_quad();
  p.indices = {0, 3, 2};
  ScenePrimitive flat = unit_quad();
  flat.positions.assign(4, dvec3(0.5, 0.5, 0));
  flat.indices = {0, 2, 1};  // the other half of the UVs
  flat.tangents.clear();
  const Scene s = scene_of({p, flat});
  const NormalImage image = encode(s, 64, 48, AnalyticField::sines, 0.05, plain_owner(p));
  const NormalEvalStats st = evaluate(s, image, AnalyticField::sines, 0.05);
  EXPECT_LT(st.error.max_deg, 1e-3);
  EXPECT_EQ(st.error.count + st.degenerate, 64u * 48u);
  EXPECT_EQ(st.uncovered, 0u);
  EXPECT_GT(st.degenerate, 1000u);
  const NormalEvalStats half = evaluate(scene_of({p}), image, AnalyticField::sines, 0.05);
  EXPECT_EQ(half.uncovered, st.degenerate);
  EXPECT_EQ(half.error.count, st.error.count);
}

TEST(NormalEval, WrongOwnerInsideAnIslandIsSeen) {
  // The test's p99 and mean are over measured texels only: a map with one bad texel has max >> p99.
  const Scene s = scene_of({unit_quad()});
  NormalImage image = encode(s, 100, 100, AnalyticField::sines, 0.05, plain_owner(s.primitives[0]));
  image.rgb[(50 * 100 + 50) * 3 + 0] = 1.0f;
  const NormalEvalStats st = evaluate(s, image, AnalyticField::sines, 0.05);
  EXPECT_GT(st.error.max_deg, 10.0);
  EXPECT_LT(st.error.p99_deg, 1e-3);
  EXPECT_NEAR(st.error.mean_deg, st.error.max_deg / 10000.0, 1e-3);
}

}  // namespace
}  // namespace kiln
