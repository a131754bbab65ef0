// raster_reference: docs/conventions.md, "UV rasterization and frames", one sample point at a time.
#include "raster_reference.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace kiln::raster_reference {
namespace {

using Vec3 = std::array<double, 3>;

constexpr double kGrid = 768.0;  // snapping grid: 1/768 texel

Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// normalize, or `fallback` when the vector has (almost) no length.
Vec3 unit_or(const Vec3& v, const Vec3& fallback) {
  const double l2 = dot(v, v);
  return l2 > 1e-24 ? scale(v, 1.0 / std::sqrt(l2)) : fallback;
}

Vec3 corner3(const float (&values)[3][3], int k) { return {values[k][0], values[k][1], values[k][2]}; }
Vec3 tangent3(const RasterTriangle& t, int k) { return {t.tangent[k][0], t.tangent[k][1], t.tangent[k][2]}; }

// The sign of a polynomial in an infinitesimal eta > 0 from its coefficients, lowest order first.
int sign_for_small_eta(double c0, double c1, double c2) {
  for (double c : {c0, c1, c2})
    if (c != 0) return c > 0 ? 1 : -1;
  return 0;
}

struct Sample {
  int triangle = -1;
  Vec3 position{}, normal{}, tangent{};
  double w = 1.0;
};

}  // namespace

Frames rasterize(std::span<const RasterTriangle> triangles, int width, int height, int samples) {
  const int s = int(std::lround(std::sqrt(double(samples))));
  Frames f;
  f.width = width;
  f.height = height;
  f.samples = samples;
  const std::size_t points = std::size_t(width) * height * samples;
  f.owner.assign(points, -1);
  f.cover_count.assign(points, 0);
  f.edge_count.assign(points, 0);
  std::vector<Sample> owned(points);

  for (std::size_t index = 0; index < triangles.size(); ++index) {
    const RasterTriangle& t = triangles[index];
    // Corners on the 1/768-texel grid, nearest, halves away from zero (docs/conventions.md).
    double x[3], y[3];
    for (int k = 0; k < 3; ++k) {
      x[k] = std::round(double(t.uv[k][0]) * width * kGrid);
      y[k] = std::round(double(t.uv[k][1]) * height * kGrid);
      if (!(std::fabs(x[k]) < 67108864.0 && std::fabs(y[k]) < 67108864.0))
        throw std::runtime_error("raster_reference: corner outside the exactly representable range");
    }
    // Edge functions: cross(to - from, p - from) along edge k = corner k+1 -> corner k+2; their sum is
    // twice the signed area; products of integers below 2^27 are exact in double.
    const double area2 = (x[2] - x[1]) * (y[0] - y[1]) - (y[2] - y[1]) * (x[0] - x[1]);
    if (area2 == 0) continue;  // zero UV area: covers nothing
    const double orientation = area2 > 0 ? 1.0 : -1.0;

    const double lo_x = std::min({x[0], x[1], x[2]}), hi_x = std::max({x[0], x[1], x[2]});
    const double lo_y = std::min({y[0], y[1], y[2]}), hi_y = std::max({y[0], y[1], y[2]});
    const int i0 = std::max(0, int(std::floor(lo_x / kGrid))), i1 = std::min(width - 1, int(std::floor(hi_x / kGrid)));
    const int j0 = std::max(0, int(std::floor(lo_y / kGrid))), j1 = std::min(height - 1, int(std::floor(hi_y / kGrid)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        for (int b = 0; b < s; ++b)
          for (int a = 0; a < s; ++a) {
            // Sample point ((i + (a + 0.5) / s), (j + (b + 0.5) / s)) texels, on the grid for s <= 4.
            const double px = i * kGrid + kGrid * (2 * a + 1) / (2 * s);
            const double py = j * kGrid + kGrid * (2 * b + 1) / (2 * s);
            double e[3];
            bool inside = true, closed = true, on_edge = false;
            for (int k = 0; k < 3; ++k) {
              const int from = (k + 1) % 3, to = (k + 2) % 3;
              const double ex = orientation * (x[to] - x[from]), ey = orientation * (y[to] - y[from]);
              e[k] = orientation * ((x[to] - x[from]) * (py - y[from]) - (y[to] - y[from]) * (px - x[from]));
              // Top-left rule as a perturbation: the sample is moved to (px + eta, py + eta^2), so
              // e(eta) = e - ey * eta + ex * eta^2, and inside means e(eta) > 0 for every small eta.
              inside = inside && sign_for_small_eta(e[k], -ey, ex) > 0;
              closed = closed && e[k] >= 0;
              on_edge = on_edge || e[k] == 0;
            }
            const std::size_t point = (std::size_t(j) * width + i) * samples + std::size_t(a + s * b);
            if (closed && on_edge) ++f.edge_count[point];
            if (!inside) continue;
            ++f.cover_count[point];
            if (f.owner[point] >= 0) continue;  // a lower index already owns it
            f.owner[point] = int(index);
            const double bary[3] = {e[0] / std::fabs(area2), e[1] / std::fabs(area2), e[2] / std::fabs(area2)};
            int major = 0;
            for (int k = 1; k < 3; ++k)
              if (bary[k] > bary[major]) major = k;
            Sample& out = owned[point];
            out.triangle = int(index);
            Vec3 n{}, tan{};
            for (int k = 0; k < 3; ++k) {
              out.position = add(out.position, scale(corner3(t.position, k), bary[k]));
              n = add(n, scale(corner3(t.normal, k), bary[k]));
              tan = add(tan, scale(tangent3(t, k), bary[k]));
            }
            out.normal = unit_or(n, corner3(t.normal, major));
            out.tangent = unit_or(tan, tangent3(t, major));
            out.w = t.tangent[major][3] < 0 ? -1.0 : 1.0;
          }
  }

  f.texels.assign(std::size_t(width) * height * kFrameFloats, 0.0);
  for (std::size_t texel = 0; texel < std::size_t(width) * height; ++texel) {
    Vec3 p{}, n{}, tan{};
    int covered = 0, negative = 0;
    const Sample* first = nullptr;  // the fallback: the first covered sample
    for (int q = 0; q < samples; ++q) {
      const Sample& sample = owned[texel * samples + q];
      if (sample.triangle < 0) continue;
      ++covered;
      negative += sample.w < 0;
      p = add(p, sample.position);
      n = add(n, sample.normal);
      tan = add(tan, sample.tangent);
      if (!first) first = &sample;
    }
    if (covered == 0) continue;
    const Vec3 position = scale(p, 1.0 / covered), normal = unit_or(n, first->normal),
               tangent = unit_or(tan, first->tangent);
    double* out = &f.texels[texel * kFrameFloats];
    for (int c = 0; c < 3; ++c) {
      out[kFramePosition + c] = position[c];
      out[kFrameNormal + c] = normal[c];
      out[kFrameTangent + c] = tangent[c];
    }
    out[kFrameTangent + 3] = 2 * negative > covered ? -1.0 : 1.0;
    out[kFrameMask] = double(covered) / samples;
  }
  return f;
}

std::vector<std::int64_t> nearest_covered_distance2(const Frames& f) {
  std::vector<std::pair<int, int>> covered;
  for (int j = 0; j < f.height; ++j)
    for (int i = 0; i < f.width; ++i)
      if (f.at(i, j, kFrameMask) > 0) covered.emplace_back(i, j);
  std::vector<std::int64_t> d2(std::size_t(f.width) * f.height, -1);
  for (int j = 0; j < f.height; ++j)
    for (int i = 0; i < f.width; ++i) {
      std::int64_t best = -1;
      for (auto [ci, cj] : covered) {
        const std::int64_t d = std::int64_t(ci - i) * (ci - i) + std::int64_t(cj - j) * (cj - j);
        if (best < 0 || d < best) best = d;
      }
      d2[std::size_t(j) * f.width + i] = best;
    }
  return d2;
}

void pad(Frames& f, int padding) {
  if (padding == 0) return;
  std::vector<std::size_t> covered;
  for (std::size_t t = 0; t < std::size_t(f.width) * f.height; ++t)
    if (f.texels[t * kFrameFloats + kFrameMask] > 0) covered.push_back(t);  // increasing linear index
  const std::vector<double> before = f.texels;
  for (int j = 0; j < f.height; ++j)
    for (int i = 0; i < f.width; ++i) {
      const std::size_t t = std::size_t(j) * f.width + i;
      if (before[t * kFrameFloats + kFrameMask] > 0) continue;
      std::int64_t best_d = std::numeric_limits<std::int64_t>::max();
      std::size_t best = 0;
      for (std::size_t c : covered) {
        const std::int64_t ci = std::int64_t(c % f.width), cj = std::int64_t(c / f.width);
        const std::int64_t d = (ci - i) * (ci - i) + (cj - j) * (cj - j);
        if (d < best_d) {  // strict: the first (smallest index) of equally near ones stays
          best_d = d;
          best = c;
        }
      }
      if (covered.empty() || (padding > 0 && best_d > std::int64_t(padding) * padding)) continue;
      std::copy_n(&before[best * kFrameFloats], kFrameFloats, &f.texels[t * kFrameFloats]);
      f.texels[t * kFrameFloats + kFrameMask] = 0.0;
    }
}

bool centre_strictly_inside(const RasterTriangle& t, int width, int height, int i, int j, double margin) {
  const double px = i + 0.5, py = j + 0.5;
  double x[3], y[3];
  for (int k = 0; k < 3; ++k) {
    x[k] = double(t.uv[k][0]) * width;
    y[k] = double(t.uv[k][1]) * height;
  }
  const double area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
  if (area2 == 0) return false;
  for (int k = 0; k < 3; ++k) {
    const int a = k, b = (k + 1) % 3;
    const double dx = x[b] - x[a], dy = y[b] - y[a];
    // Signed distance of the centre from the edge, positive inside.
    const double distance = (dx * (py - y[a]) - dy * (px - x[a])) / std::hypot(dx, dy) * (area2 > 0 ? 1 : -1);
    if (!(distance > margin)) return false;
  }
  return true;
}

}  // namespace kiln::raster_reference
