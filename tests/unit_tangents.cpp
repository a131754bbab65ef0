// MikkTSpace tangents (src/tangents.cpp): agreement with the reference mikktspace.c on the meshes of
// tests/data/mikktspace (made by tests/tools/make_mikktspace_reference.py), and analytic frames that need
// no reference (docs/conventions.md, "The unit quad"; shared CONVENTIONS.md, "Tangent frames").
#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "tangents.h"

namespace kiln {
namespace {

struct Mesh {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  std::vector<std::uint32_t> indices;
  TangentInput input() const { return {positions, normals, uvs, indices}; }
};

struct ReferenceMesh {
  Mesh mesh;
  std::vector<bool> degenerate;  // per triangle
  std::vector<glm::vec4> tangents;
};

ReferenceMesh load(const std::string& name) {
  const std::string path = std::string(KILN_SOURCE_DIR) + "/tests/data/mikktspace/" + name + ".json";
  std::ifstream file(path);
  EXPECT_TRUE(file) << path;
  const nlohmann::json j = nlohmann::json::parse(file);
  auto floats = [&](const char* key) { return j.at(key).get<std::vector<float>>(); };
  ReferenceMesh r;
  const std::vector<float> p = floats("positions"), n = floats("normals"), t = floats("uvs"),
                           tangents = floats("reference_tangents");
  for (std::size_t i = 0; i + 2 < p.size(); i += 3) r.mesh.positions.emplace_back(p[i], p[i + 1], p[i + 2]);
  for (std::size_t i = 0; i + 2 < n.size(); i += 3) r.mesh.normals.emplace_back(n[i], n[i + 1], n[i + 2]);
  for (std::size_t i = 0; i + 1 < t.size(); i += 2) r.mesh.uvs.emplace_back(t[i], t[i + 1]);
  r.mesh.indices = j.at("indices").get<std::vector<std::uint32_t>>();
  for (std::size_t i = 0; i + 4 <= tangents.size(); i += 4)
    r.tangents.emplace_back(tangents[i], tangents[i + 1], tangents[i + 2], tangents[i + 3]);
  r.degenerate.assign(r.mesh.indices.size() / 3, false);
  for (std::size_t f : j.at("degenerate_triangles").get<std::vector<std::size_t>>()) r.degenerate.at(f) = true;
  return r;
}

double angle_deg(const glm::vec3& a, const glm::vec3& b) {
  const glm::dvec3 x(a), y(b);
  return std::atan2(glm::length(glm::cross(x, y)), glm::dot(x, y)) * (180 / std::numbers::pi);
}

// The contract of every returned tangent: finite, unit length, in the normal's plane, w = +-1.
void expect_valid_frame(const glm::vec4& t, const glm::vec3& n, std::size_t corner) {
  ASSERT_TRUE(std::isfinite(t.x) && std::isfinite(t.y) && std::isfinite(t.z)) << "corner " << corner;
  EXPECT_NEAR(glm::length(glm::vec3(t)), 1.0f, 1e-3f) << "corner " << corner;
  EXPECT_NEAR(glm::dot(glm::vec3(t), n), 0.0f, 1e-3f) << "corner " << corner;
  EXPECT_TRUE(t.w == 1.0f || t.w == -1.0f) << "corner " << corner << ": w = " << t.w;
}

class AgainstReference : public testing::TestWithParam<const char*> {};

TEST_P(AgainstReference, EveryCornerWithinATenthOfADegreeAndSameHandedness) {
  const ReferenceMesh r = load(GetParam());
  const Mesh& m = r.mesh;
  ASSERT_EQ(r.tangents.size(), m.indices.size());
  const std::vector<glm::vec4> got = mikktspace_tangents(m.input());
  ASSERT_EQ(got.size(), m.indices.size());

  double max_good = 0, max_degenerate = 0;
  std::size_t good = 0, degenerate_compared = 0, fallbacks = 0;
  for (std::size_t c = 0; c < got.size(); ++c) {
    const glm::vec3 n = m.normals[m.indices[c]];
    expect_valid_frame(got[c], n, c);
    const glm::vec4& ref = r.tangents[c];
    const bool ref_is_frame =
        std::abs(glm::length(glm::vec3(ref)) - 1) < 1e-3f && std::abs(glm::dot(glm::vec3(ref), n)) < 1e-3f;
    const double angle = angle_deg(got[c], ref);
    if (!r.degenerate[c / 3]) {
      ++good;
      max_good = std::max(max_good, angle);
      EXPECT_LT(angle, 0.1) << GetParam() << " corner " << c;
      EXPECT_EQ(got[c].w, ref.w) << GetParam() << " corner " << c;
    } else if (ref_is_frame) {
      // A degenerate triangle's corner the reference does give a frame to (borrowed from a neighbour, or from
      // the group that adopted it): kiln borrows the same one.
      ++degenerate_compared;
      max_degenerate = std::max(max_degenerate, angle);
      EXPECT_LT(angle, 0.1) << GetParam() << " degenerate corner " << c;
      EXPECT_EQ(got[c].w, ref.w) << GetParam() << " degenerate corner " << c;
    } else {
      // No frame from MikkTSpace: its default, (1, 0, 0) with w = -1, or a zero vector with its group's w.
      // kiln keeps the w and makes +x orthogonal to N.
      ++fallbacks;
      EXPECT_EQ(got[c].w, ref.w) << GetParam() << " degenerate corner " << c;
      EXPECT_LT(angle_deg(got[c], glm::vec3(1, 0, 0) - n.x * n), 1e-3) << GetParam() << " degenerate corner " << c;
    }
  }
  std::printf("[ %-14s ] %zu corners: max %.3g deg; degenerate corners: %zu compared, max %.3g deg; %zu fallbacks\n",
              GetParam(), good, max_good, degenerate_compared, max_degenerate, fallbacks);
  RecordProperty("max_angle_deg", std::to_string(max_good));
}

INSTANTIATE_TEST_SUITE_P(Meshes, AgainstReference,
                         testing::Values("cube", "mirror_strip", "sphere", "degenerate", "zero_uv_column", "fin", "soup",
                                         "perturbed_grid"),
                         [](const testing::TestParamInfo<const char*>& mesh) { return std::string(mesh.param); });

// The unit quad of docs/conventions.md: position (u, 1 - v, 0), normal +z.
Mesh unit_quad(bool mirror_u) {
  Mesh m;
  for (glm::vec2 uv : {glm::vec2(0, 0), glm::vec2(1, 0), glm::vec2(1, 1), glm::vec2(0, 1)}) {
    m.positions.emplace_back(uv.x, 1 - uv.y, 0);
    m.normals.emplace_back(0, 0, 1);
    m.uvs.emplace_back(mirror_u ? 1 - uv.x : uv.x, uv.y);
  }
  m.indices = {0, 3, 2, 0, 2, 1};  // counter-clockwise seen from +z
  return m;
}

TEST(Tangents, UnitQuadIsPlusXWithBitangentImageUp) {
  const Mesh m = unit_quad(false);
  const std::vector<glm::vec4> t = mikktspace_tangents(m.input());
  ASSERT_EQ(t.size(), 6u);
  for (const glm::vec4& x : t) {
    EXPECT_LT(angle_deg(x, glm::vec3(1, 0, 0)), 1e-4);
    EXPECT_EQ(x.w, 1.0f);
    EXPECT_LT(angle_deg(x.w * glm::cross(glm::vec3(0, 0, 1), glm::vec3(x)), glm::vec3(0, 1, 0)), 1e-4);
  }
}

TEST(Tangents, MirroredUQuadFlipsTangentAndHandedness) {
  const Mesh m = unit_quad(true);
  for (const glm::vec4& x : mikktspace_tangents(m.input())) {
    EXPECT_LT(angle_deg(x, glm::vec3(-1, 0, 0)), 1e-4);
    EXPECT_EQ(x.w, -1.0f);
    // The bitangent still points to image up, which is still +y.
    EXPECT_LT(angle_deg(x.w * glm::cross(glm::vec3(0, 0, 1), glm::vec3(x)), glm::vec3(0, 1, 0)), 1e-4);
  }
}

TEST(Tangents, ThreePerTriangleInTriangleOrder) {
  // Two separate triangles with different uv rotations: the first +x, the second (uv turned a quarter) +y.
  Mesh m;
  auto add = [&](glm::vec3 p, glm::vec2 uv) {
    m.positions.push_back(p);
    m.normals.emplace_back(0, 0, 1);
    m.uvs.push_back(uv);
    m.indices.push_back(std::uint32_t(m.indices.size()));
  };
  add({0, 0, 0}, {0, 1});
  add({1, 0, 0}, {1, 1});
  add({0, 1, 0}, {0, 0});
  // u grows along +y, v grows along +x (so image up, -v, is -x): T = +y, B = -x = cross(z, y), w = +1.
  add({2, 0, 0}, {0, 0});
  add({3, 0, 0}, {0, 1});
  add({2, 1, 0}, {1, 0});
  // The same corners again in the opposite triangle order.
  for (int c = 0; c < 3; ++c) m.indices.push_back(std::uint32_t(c));
  const std::vector<glm::vec4> t = mikktspace_tangents(m.input());
  ASSERT_EQ(t.size(), 9u);
  for (int c = 0; c < 3; ++c) EXPECT_LT(angle_deg(t[c], glm::vec3(1, 0, 0)), 1e-4) << c;
  for (int c = 3; c < 6; ++c) {
    EXPECT_LT(angle_deg(t[c], glm::vec3(0, 1, 0)), 1e-4) << c;
    EXPECT_EQ(t[c].w, 1.0f) << c;
  }
  for (int c = 6; c < 9; ++c) EXPECT_EQ(t[c], t[c - 6]) << c;
}

TEST(Tangents, SharingIsByValueNotByIndex) {
  // The reference welds identical corners whatever the index buffer says; so must kiln.
  const ReferenceMesh r = load("sphere");
  const std::vector<glm::vec4> indexed = mikktspace_tangents(r.mesh.input());
  Mesh flat;
  for (std::uint32_t i : r.mesh.indices) {
    flat.positions.push_back(r.mesh.positions[i]);
    flat.normals.push_back(r.mesh.normals[i]);
    flat.uvs.push_back(r.mesh.uvs[i]);
    flat.indices.push_back(std::uint32_t(flat.indices.size()));
  }
  EXPECT_EQ(mikktspace_tangents(flat.input()), indexed);
}

TEST(Tangents, EmptyMesh) { EXPECT_TRUE(mikktspace_tangents(TangentInput{}).empty()); }

// A wavy n x n grid of quads, 2 n^2 triangles, uvs over [0, 1]^2 with v = 0 at the top.
Mesh wavy_grid(int n) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const float x = float(i) / n, y = float(j) / n;
      const float z = 0.05f * std::sin(20 * x) * std::cos(17 * y);
      const float dzdx = std::cos(20 * x) * std::cos(17 * y), dzdy = -0.85f * std::sin(20 * x) * std::sin(17 * y);
      m.positions.emplace_back(x, y, z);
      m.normals.push_back(glm::normalize(glm::vec3(-dzdx, -dzdy, 1)));
      m.uvs.emplace_back(x, 1 - y);
    }
  const auto row = std::uint32_t(n + 1);
  for (std::uint32_t j = 0; j < std::uint32_t(n); ++j)
    for (std::uint32_t i = 0; i < std::uint32_t(n); ++i) {
      const std::uint32_t a = j * row + i, b = a + 1, c = a + row + 1, d = a + row;
      m.indices.insert(m.indices.end(), {a, b, c, a, c, d});
    }
  return m;
}

TEST(Tangents, LargeGrid) {
  const Mesh m = wavy_grid(317);  // 201,000 triangles
  const std::vector<glm::vec4> t = mikktspace_tangents(m.input());
  ASSERT_EQ(t.size(), m.indices.size());
  double worst = 0;
  for (std::size_t c = 0; c < t.size(); ++c) {
    const glm::vec3 n = m.normals[m.indices[c]];
    ASSERT_EQ(t[c].w, 1.0f) << c;
    ASSERT_NEAR(glm::length(glm::vec3(t[c])), 1.0f, 1e-3f) << c;
    ASSERT_NEAR(glm::dot(glm::vec3(t[c]), n), 0.0f, 1e-3f) << c;
    // u = x on the height field z(x, y): the tangent is dP/dx = (1, 0, z_x), with z_x = -n.x / n.z.
    worst = std::max(worst, angle_deg(t[c], glm::vec3(1, 0, -n.x / n.z)));
  }
  EXPECT_LT(worst, 1.0);
}

// A timing, not a test: run it by hand with --gtest_also_run_disabled_tests --gtest_filter=*Million*.
TEST(Tangents, DISABLED_MillionTriangleTiming) {
  const Mesh m = wavy_grid(708);  // 1,002,528 triangles
  double best = 1e9;
  for (int run = 0; run < 5; ++run) {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<glm::vec4> t = mikktspace_tangents(m.input());
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    ASSERT_EQ(t.size(), m.indices.size());
  }
  std::printf("%zu triangles: best of 5 %.1f ms\n", m.indices.size() / 3, best * 1e3);
}

}  // namespace
}  // namespace kiln
