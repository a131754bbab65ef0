// tangents: per-corner tangent frames by MikkTSpace. kiln's own implementation of the algorithm of
// M. S. Mikkelsen, "Simulation of Wrinkled Surfaces Revisited", MSc thesis, University of Copenhagen,
// 2008 (chapter 4 and appendix), written to give the frames of the reference implementation
// (mikktspace.c, 2011, used by Blender and the glTF exporters), which is what a normal map baked elsewhere
// was made for. Conventions: docs/conventions.md and shared CONVENTIONS.md, "Tangent frames".
//
// Outline (the numbered steps below follow it):
//   1. weld corners with identical (position, normal, uv) into shared vertices: the frame is smooth
//      exactly where the mesh is, whatever the input's index buffer shares;
//   2. per triangle, the direction of dP/ds and whether the uv map keeps its orientation;
//   3. adjacency through shared (welded) edges;
//   4. around each shared vertex, the triangles reachable through shared edges with the same orientation
//      form a group (a mirrored island or a uv seam splits the frame there);
//   5. per group, the triangles' dP/ds, projected into the vertex normal's plane and weighted by the
//      corner angle, summed and normalized;
//   6. degenerate triangles (two corners at one position) borrow the frame of another corner at the same
//      vertex.
#include "tangents.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cfloat>
#include <cmath>
#include <numbers>
#include <system_error>
#include <thread>

namespace kiln {
namespace {

constexpr std::uint32_t kNone = 0xffffffffu;

// Triangle flags, as in the thesis: the sign of the uv area decides the handedness of the frame; a
// triangle whose uv map has no usable derivative takes any group (and that group's handedness).
constexpr std::uint8_t kPreserving = 1;
constexpr std::uint8_t kGroupWithAny = 2;
constexpr std::uint8_t kDegenerate = 4;  // two corners at the same position: no area, no edges to share

// The reference's test for "not zero": anything above the smallest normal float counts, so the decisions
// (which triangles are usable, which vectors get normalized) are the same as there.
bool not_zero(float x) { return std::fabs(x) > FLT_MIN; }
bool not_zero(const glm::vec3& v) { return not_zero(v.x) || not_zero(v.y) || not_zero(v.z); }

glm::vec3 normalize_if_not_zero(const glm::vec3& v) {
  return not_zero(v) ? v * (1.0f / std::sqrt(glm::dot(v, v))) : v;
}

inline glm::vec3 project_normalized(const glm::vec3& v, const glm::vec3& n) {
  return normalize_if_not_zero(v - glm::dot(n, v) * n);
}

// The corner angle only weighs the tangents; glibc's acosf took a sixth of the run time. Abramowitz and
// Stegun 4.4.46: |error| <= 2e-8 rad, below float's own resolution near pi.
float fast_acos(float x) {
  const float a = std::fabs(std::clamp(x, -1.0f, 1.0f));
  float p = -0.0012624911f;
  for (float k : {0.0066700901f, -0.0170881256f, 0.0308918810f, -0.0501743046f, 0.0889789874f, -0.2145988016f,
                  1.5707963050f})
    p = p * a + k;
  const float r = std::sqrt(1.0f - a) * p;
  return x < 0 ? std::numbers::pi_v<float> - r : r;
}

// MikkTSpace's default frame is +x. kiln keeps that direction but makes it orthogonal to the normal, so
// every returned tangent is a valid frame (the header's contract), even where MikkTSpace has none.
glm::vec3 fallback_tangent(const glm::vec3& n) {
  glm::vec3 t = glm::vec3(1, 0, 0) - n.x * n;
  if (glm::dot(t, t) < 1e-6f) t = glm::vec3(0, 1, 0) - n.y * n;
  const float length = std::sqrt(glm::dot(t, t));
  return length > 0 && std::isfinite(length) ? t / length : glm::vec3(1, 0, 0);
}

// Runs body(begin, end) over [0, n) in a few slices on their own threads; serially when n is small or no
// thread can be started (the library reports no exceptions, STYLE.md 5).
template <class Body>
void parallel_for(std::size_t n, const Body& body) {
  constexpr std::size_t kGrain = 1 << 15;
  const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t slices = std::min<std::size_t>({hardware, 8, std::max<std::size_t>(n / kGrain, 1)});
  if (slices <= 1) {
    body(std::size_t(0), n);
    return;
  }
  std::vector<std::jthread> threads;
  std::size_t s = 1;
  try {
    for (; s < slices; ++s) threads.emplace_back([&body, n, s, slices] { body(n * s / slices, n * (s + 1) / slices); });
  } catch (const std::system_error&) {
    for (; s < slices; ++s) body(n * s / slices, n * (s + 1) / slices);
  }
  body(0, n / slices);
}

using VertexKey = std::array<std::uint32_t, 8>;

std::uint32_t key_bits(float x) {
  return x == 0.0f ? 0u : std::bit_cast<std::uint32_t>(x);  // the reference compares with ==: -0 == +0
}

std::uint64_t hash_key(const VertexKey& key) {
  std::uint64_t h = 0x9e3779b97f4a7c15ull;
  for (std::uint32_t word : key) {
    h ^= word;
    h *= 0xff51afd7ed558ccdull;
    h ^= h >> 32;
  }
  return h;
}

// Step 1: a dense welded id per input vertex; identical (position, normal, flipped uv) share one.
std::vector<std::uint32_t> weld(const TangentInput& in, const std::vector<glm::vec2>& st) {
  const std::size_t count = in.positions.size();
  std::vector<VertexKey> keys(count);
  parallel_for(count, [&](std::size_t begin, std::size_t end) {
    for (std::size_t v = begin; v < end; ++v) {
      const glm::vec3& p = in.positions[v];
      const glm::vec3& n = in.normals[v];
      keys[v] = {key_bits(p.x), key_bits(p.y), key_bits(p.z), key_bits(n.x),
                 key_bits(n.y), key_bits(n.z), key_bits(st[v].x), key_bits(st[v].y)};
    }
  });
  const std::size_t size = std::bit_ceil(std::max<std::size_t>(2 * count, 16));
  std::vector<std::uint32_t> table(size, kNone);  // input vertex holding each welded id's key
  std::vector<std::uint32_t> welded(count);
  std::uint32_t next_id = 0;
  for (std::size_t v = 0; v < count; ++v) {
    std::size_t slot = hash_key(keys[v]) & (size - 1);
    while (table[slot] != kNone && keys[table[slot]] != keys[v]) slot = (slot + 1) & (size - 1);
    if (table[slot] == kNone) {
      table[slot] = std::uint32_t(v);
      welded[v] = next_id++;
    } else {
      welded[v] = welded[table[slot]];
    }
  }
  return welded;
}

struct Triangle {
  glm::vec3 os{0.0f}, ot{0.0f};  // unit dP/ds and dP/dt when usable
  std::uint8_t flags = 0;
};

}  // namespace

std::vector<glm::vec4> mikktspace_tangents(const TangentInput& in) {
  const std::size_t corners = in.indices.size();
  const std::size_t triangles = corners / 3;
  std::vector<glm::vec4> out(corners);
  if (corners == 0) return out;

  // MikkTSpace's t axis points up the image; glTF's v points down (CONVENTIONS.md: run on (u, 1 - v)).
  std::vector<glm::vec2> st(in.uvs.size());
  for (std::size_t v = 0; v < st.size(); ++v) st[v] = glm::vec2(in.uvs[v].x, 1.0f - in.uvs[v].y);

  const std::vector<std::uint32_t> welded_of_input = weld(in, st);
  std::vector<std::uint32_t> vertex(corners);  // welded id per corner
  for (std::size_t c = 0; c < corners; ++c) vertex[c] = welded_of_input[in.indices[c]];
  std::uint32_t welded_count = 0;
  for (std::uint32_t w : welded_of_input) welded_count = std::max(welded_count, w + 1);

  // Step 2. vOs = dP/ds scaled by twice the signed uv area (the reference's unnormalized vOs); the
  // magnitudes of dP/ds and dP/dt only decide whether the triangle is usable.
  std::vector<Triangle> tri(triangles);
  std::vector<float> corner_angle(corners, 0.0f);
  parallel_for(triangles, [&](std::size_t begin, std::size_t end) {
    for (std::size_t f = begin; f < end; ++f) {
      const std::uint32_t* idx = &in.indices[3 * f];
      Triangle& t = tri[f];
      const glm::vec3 &p0 = in.positions[idx[0]], &p1 = in.positions[idx[1]], &p2 = in.positions[idx[2]];
      if (p0 == p1 || p0 == p2 || p1 == p2) {
        t.flags = kDegenerate;
        continue;
      }
      const glm::vec3 d1 = p1 - p0;
      const glm::vec3 d2 = p2 - p0;
      const glm::vec2 s1 = st[idx[1]] - st[idx[0]];
      const glm::vec2 s2 = st[idx[2]] - st[idx[0]];
      const float signed_area_x2 = s1.x * s2.y - s1.y * s2.x;
      const glm::vec3 os = s2.y * d1 - s1.y * d2;
      const glm::vec3 ot = -s2.x * d1 + s1.x * d2;
      t.flags = (signed_area_x2 > 0 ? kPreserving : 0) | kGroupWithAny;
      if (not_zero(signed_area_x2)) {
        const float area = std::fabs(signed_area_x2);
        const float sign = signed_area_x2 > 0 ? 1.0f : -1.0f;
        const float length_s = std::sqrt(glm::dot(os, os)), length_t = std::sqrt(glm::dot(ot, ot));
        t.os = not_zero(length_s) ? os * (sign / length_s) : os;
        t.ot = not_zero(length_t) ? ot * (sign / length_t) : ot;
        if (not_zero(length_s / area) && not_zero(length_t / area)) t.flags &= std::uint8_t(~kGroupWithAny);
      }
      if (t.flags & kGroupWithAny) continue;
      // The weight of the triangle in each corner's sum: its angle there, seen along the corner's normal.
      const glm::vec3* p[3] = {&p0, &p1, &p2};
      for (int k = 0; k < 3; ++k) {
        const glm::vec3 n = in.normals[idx[k]];
        const glm::vec3 e1 = project_normalized(*p[(k + 2) % 3] - *p[k], n);
        const glm::vec3 e2 = project_normalized(*p[(k + 1) % 3] - *p[k], n);
        corner_angle[3 * f + k] = fast_acos(glm::dot(e1, e2));
      }
    }
  });

  // Step 3: pair each directed edge with an opposite one of a later triangle, as the reference does
  // (first unpaired match in triangle order), so non-manifold edges pair the same way. Edges are bucketed
  // by their lower vertex: an O(n) counting sort, and each bucket owns the neighbour slots it writes.
  // Not reproduced: mikktspace.c leaves the last run of its edge sort (the edges of the vertex it sorts
  // last) unsorted by the second vertex, so it can miss a pair there and split that one vertex's frame;
  // kiln pairs every such edge. (Against 600 random non-manifold meshes, that was the one difference.)
  std::vector<std::int32_t> neighbour(corners, -1);  // triangle across the edge from corner c to the next
  {
    std::vector<std::uint32_t> offset(std::size_t(welded_count) + 1, 0);
    auto lower = [&](std::size_t c) { return std::min(vertex[c], vertex[c - c % 3 + (c % 3 + 1) % 3]); };
    for (std::size_t f = 0; f < triangles; ++f)
      if (!(tri[f].flags & kDegenerate))
        for (std::size_t c = 3 * f; c < 3 * f + 3; ++c) ++offset[lower(c) + 1];
    for (std::size_t v = 0; v < welded_count; ++v) offset[v + 1] += offset[v];
    std::vector<std::uint32_t> edges(offset[welded_count]);
    {
      std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
      for (std::size_t f = 0; f < triangles; ++f)
        if (!(tri[f].flags & kDegenerate))
          for (std::size_t c = 3 * f; c < 3 * f + 3; ++c) edges[fill[lower(c)]++] = std::uint32_t(c);
    }
    auto end_of = [&](std::uint32_t c) { return vertex[c - c % 3 + (c % 3 + 1) % 3]; };
    parallel_for(welded_count, [&](std::size_t begin, std::size_t end) {
      std::vector<std::uint32_t> sorted;
      for (std::size_t v = begin; v < end; ++v) {
        std::uint32_t* first = edges.data() + offset[v];
        std::uint32_t* last = edges.data() + offset[v + 1];
        const bool by_upper = last - first > 16;
        if (by_upper) {  // a vertex of high valence: keep the pairing linear in its edges
          sorted.assign(first, last);
          std::stable_sort(sorted.begin(), sorted.end(), [&](std::uint32_t a, std::uint32_t b) {
            return std::max(vertex[a], end_of(a)) < std::max(vertex[b], end_of(b));
          });
          first = sorted.data();
          last = first + sorted.size();
        }
        for (std::uint32_t* a = first; a != last; ++a) {
          if (neighbour[*a] >= 0) continue;
          const std::uint32_t a0 = vertex[*a], a1 = end_of(*a);
          const std::uint32_t upper = std::max(a0, a1);
          for (std::uint32_t* b = a + 1; b != last; ++b) {
            const std::uint32_t b0 = vertex[*b], b1 = end_of(*b);
            if (by_upper && std::max(b0, b1) != upper) break;
            if (b0 == a1 && b1 == a0 && neighbour[*b] < 0) {
              neighbour[*a] = std::int32_t(*b / 3);
              neighbour[*b] = std::int32_t(*a / 3);
              break;
            }
          }
        }
      }
    });
  }

  // Step 4: groups. Visited in the reference's order (triangles in order, corners in order, depth first
  // across the edge leaving the corner, then the edge entering it), because a group-with-any triangle takes
  // the handedness of the first group that reaches it.
  std::vector<std::uint32_t> group_of(corners, kNone);
  std::vector<std::uint32_t> members;  // corners, group by group
  std::vector<std::uint32_t> group_begin;
  std::vector<std::uint8_t> group_preserving;
  members.reserve(corners);
  {
    std::vector<std::int32_t> stack;
    auto push_neighbours = [&](std::size_t c) {
      const std::size_t entering = c - c % 3 + (c % 3 + 2) % 3;
      if (neighbour[entering] >= 0) stack.push_back(neighbour[entering]);
      if (neighbour[c] >= 0) stack.push_back(neighbour[c]);
    };
    for (std::size_t f = 0; f < triangles; ++f) {
      if (tri[f].flags & (kDegenerate | kGroupWithAny)) continue;
      for (std::size_t c = 3 * f; c < 3 * f + 3; ++c) {
        if (group_of[c] != kNone) continue;
        const auto g = std::uint32_t(group_begin.size());
        const std::uint32_t shared = vertex[c];
        const bool preserving = tri[f].flags & kPreserving;
        group_begin.push_back(std::uint32_t(members.size()));
        group_preserving.push_back(preserving);
        group_of[c] = g;
        members.push_back(std::uint32_t(c));
        push_neighbours(c);
        while (!stack.empty()) {
          const std::size_t t = std::size_t(stack.back());
          stack.pop_back();
          std::size_t k = 3 * t;
          while (vertex[k] != shared) ++k;  // the neighbour shares the edge, so it holds the vertex
          if (group_of[k] != kNone) continue;
          Triangle& other = tri[t];
          if ((other.flags & kGroupWithAny) && group_of[3 * t] == kNone && group_of[3 * t + 1] == kNone &&
              group_of[3 * t + 2] == kNone)
            other.flags = std::uint8_t((other.flags & ~kPreserving) | (preserving ? kPreserving : 0));
          if (bool(other.flags & kPreserving) != preserving) continue;
          group_of[k] = g;
          members.push_back(std::uint32_t(k));
          push_neighbours(k);
        }
      }
    }
    group_begin.push_back(std::uint32_t(members.size()));
  }

  // Step 5. A corner's tangent: the sum over its group's usable triangles of dP/ds in the normal's plane,
  // weighted by the corner angle. The reference leaves out of a corner's sum the triangles whose projected
  // dP/ds or dP/dt is exactly opposite to its own triangle's: its angular threshold (180 degrees by default)
  // is compared with > on the cosine, and cos 180 = -1. That matters only where the tangents around a vertex
  // span a half turn or more (a pole, a fan), and there it decides the result, since the full sum nearly
  // cancels; so the test uses the reference's float operations, and the usual case is found in O(k).
  const std::size_t groups = group_preserving.size();
  parallel_for(groups, [&](std::size_t begin, std::size_t end) {
    struct Member {
      glm::vec3 s, t, weighted;
      bool usable;
    };
    std::vector<Member> scratch;
    std::vector<glm::vec4> results;
    for (std::size_t g = begin; g < end; ++g) {
      const std::uint32_t* first = members.data() + group_begin[g];
      const std::uint32_t* last = members.data() + group_begin[g + 1];
      const glm::vec3 n = in.normals[in.indices[*first]];
      scratch.clear();
      std::size_t reference = 0;  // the first usable member (the group's first member is usable)
      for (const std::uint32_t* m = first; m != last; ++m) {
        const Triangle& t = tri[*m / 3];
        Member& x = scratch.emplace_back(Member{glm::vec3(0), glm::vec3(0), glm::vec3(0), false});
        if (t.flags & kGroupWithAny) continue;
        x.usable = true;
        x.s = project_normalized(t.os, n);
        x.t = project_normalized(t.ot, n);
        x.weighted = corner_angle[*m] * x.s;
      }
      while (reference < scratch.size() && !scratch[reference].usable) ++reference;
      // All within a quarter turn of one of them: no two can be opposite.
      bool opposite_possible = reference == scratch.size();
      for (const Member& x : scratch)
        if (!opposite_possible && x.usable &&
            (glm::dot(x.s, scratch[reference].s) <= 0.01f || glm::dot(x.t, scratch[reference].t) <= 0.01f)) {
          opposite_possible = true;
          break;
        }
      const float w = group_preserving[g] ? 1.0f : -1.0f;
      // Each term lies in the normal's plane, but where they nearly cancel (the centre of a fan whose
      // tangents turn full circle) the rounding residue need not; projecting once more keeps the contract.
      auto finish = [&](const glm::vec3& sum) {
        glm::vec3 t = project_normalized(sum, n);
        if (!not_zero(t) || !std::isfinite(t.x + t.y + t.z)) t = fallback_tangent(n);
        return glm::vec4(t, w);
      };
      if (!opposite_possible) {
        glm::vec3 sum(0.0f);
        for (const Member& x : scratch) sum += x.weighted;
        const glm::vec4 t = finish(sum);
        for (const std::uint32_t* m = first; m != last; ++m) out[*m] = t;
        continue;
      }
      constexpr float kThresholdCos = -1.0f;
      results.clear();
      for (std::size_t i = 0; i < scratch.size(); ++i) {
        const Member& a = scratch[i];
        glm::vec3 sum(0.0f);
        for (std::size_t j = 0; j < scratch.size(); ++j) {
          const Member& b = scratch[j];
          if (b.usable && (!a.usable || i == j ||
                           (glm::dot(a.s, b.s) > kThresholdCos && glm::dot(a.t, b.t) > kThresholdCos)))
            sum += b.weighted;
        }
        results.push_back(finish(sum));
      }
      for (std::size_t i = 0; i < results.size(); ++i) out[first[i]] = results[i];
    }
  });

  // Corners no group reached (of group-with-any triangles) keep MikkTSpace's default handedness (-1).
  for (std::size_t c = 0; c < corners; ++c)
    if (group_of[c] == kNone) out[c] = glm::vec4(fallback_tangent(in.normals[in.indices[c]]), -1.0f);

  // Step 6: a degenerate triangle's corner copies the first usable triangle's corner at its vertex.
  std::vector<std::uint32_t> first_corner(welded_count, kNone);
  bool any_degenerate = false;
  for (std::size_t f = 0; f < triangles; ++f) {
    if (tri[f].flags & kDegenerate) {
      any_degenerate = true;
      continue;
    }
    for (std::size_t c = 3 * f; c < 3 * f + 3; ++c)
      if (first_corner[vertex[c]] == kNone) first_corner[vertex[c]] = std::uint32_t(c);
  }
  if (any_degenerate)
    for (std::size_t f = 0; f < triangles; ++f)
      if (tri[f].flags & kDegenerate)
        for (std::size_t c = 3 * f; c < 3 * f + 3; ++c)
          if (first_corner[vertex[c]] != kNone) out[c] = out[first_corner[vertex[c]]];
  return out;
}

}  // namespace kiln
