// normal_reference: one sample point at a time, in double.
#include "normal_reference.h"

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include <cmath>

#include "raster_reference.h"

namespace kiln::normal_reference {
namespace {

using glm::dvec3;

double height_texel(const HeightField* field, std::optional<AnalyticField> analytic, int width, int height, int i, int j,
                    Wrap wrap) {
  if (analytic) return evaluate_analytic(*analytic, (i + 0.5) / width, (j + 0.5) / height).h;
  auto index = [wrap](int k, int n) {
    switch (wrap) {
      case Wrap::repeat: return ((k % n) + n) % n;
      case Wrap::clamp: return k < 0 ? 0 : (k >= n ? n - 1 : k);
      case Wrap::mirror: {
        const int period = 2 * n;
        const int m = ((k % period) + period) % period;
        return m < n ? m : period - 1 - m;
      }
    }
    return 0;
  };
  return field->texels[std::size_t(index(j, height)) * std::size_t(width) + std::size_t(index(i, width))];
}

struct Surface {
  dvec3 n[3], t[3], pu, pv;
  double w[3];
  glm::dmat3 to_object;
};

}  // namespace

void filter_derivatives(const HeightField* field, std::optional<AnalyticField> analytic, int width, int height, int i,
                        int j, const Options& o, double& hu, double& hv) {
  auto h = [&](int di, int dj) { return height_texel(field, analytic, width, height, i + di, j + dj, o.wrap); };
  double su = 0, sv = 0;
  switch (o.filter) {
    case Filter::central: su = (h(1, 0) - h(-1, 0)) / 2, sv = (h(0, 1) - h(0, -1)) / 2; break;
    case Filter::central4:
      su = (-h(2, 0) + 8 * h(1, 0) - 8 * h(-1, 0) + h(-2, 0)) / 12;
      sv = (-h(0, 2) + 8 * h(0, 1) - 8 * h(0, -1) + h(0, -2)) / 12;
      break;
    case Filter::central6:
      su = (h(3, 0) - 9 * h(2, 0) + 45 * h(1, 0) - 45 * h(-1, 0) + 9 * h(-2, 0) - h(-3, 0)) / 60;
      sv = (h(0, 3) - 9 * h(0, 2) + 45 * h(0, 1) - 45 * h(0, -1) + 9 * h(0, -2) - h(0, -3)) / 60;
      break;
    default: {
      const double side = o.filter == Filter::sobel ? 1 : o.filter == Filter::scharr ? 3 : 1;
      const double middle = o.filter == Filter::sobel ? 2 : o.filter == Filter::scharr ? 10 : 1;
      const double divisor = 2 * (2 * side + middle);
      su = (side * (h(1, -1) - h(-1, -1)) + middle * (h(1, 0) - h(-1, 0)) + side * (h(1, 1) - h(-1, 1))) / divisor;
      sv = (side * (h(-1, 1) - h(-1, -1)) + middle * (h(0, 1) - h(0, -1)) + side * (h(1, 1) - h(1, -1))) / divisor;
    }
  }
  const double scale = o.invert ? -o.height_scale : o.height_scale;
  hu = scale * su * width;
  hv = scale * sv * height;
}

std::vector<Texel> bake(const Scene& scene, const std::vector<PrimitiveFrames>& frames, const HeightField* field,
                        std::optional<AnalyticField> analytic, const Options& o) {
  // World-space triangles and their surfaces.
  std::vector<RasterTriangle> triangles;
  std::vector<Surface> surfaces;
  for (std::size_t pi = 0; pi < scene.primitives.size(); ++pi) {
    const ScenePrimitive& p = scene.primitives[pi];
    const glm::dmat3 a(p.world);
    const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(a));
    const double mirror = glm::determinant(a) < 0 ? -1 : 1;
    for (std::size_t c = 0; c < p.indices.size(); c += 3) {
      RasterTriangle r{};
      Surface s{};
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = p.indices[c + std::size_t(k)];
        const dvec3 pos = dvec3(p.world * glm::dvec4(p.positions[v], 1.0));
        const dvec3 nobj = p.normals.empty() ? dvec3(frames[pi].normals[c + std::size_t(k)]) : p.normals[v];
        s.n[k] = glm::normalize(normal_matrix * nobj);
        const glm::dvec4 tg = glm::dvec4(frames[pi].tangents[c + std::size_t(k)]);
        s.t[k] = glm::normalize(a * dvec3(tg));
        s.w[k] = tg.w * mirror;
        for (int e = 0; e < 3; ++e) {
          r.position[k][e] = float(pos[e]);
          r.normal[k][e] = float(s.n[k][e]);
          r.tangent[k][e] = float(s.t[k][e]);
        }
        r.tangent[k][3] = float(s.w[k]);
        r.uv[k][0] = float(p.uvs[v].x);
        r.uv[k][1] = float(p.uvs[v].y);
      }
      const dvec3 e1 = p.positions[p.indices[c + 1]] - p.positions[p.indices[c]];
      const dvec3 e2 = p.positions[p.indices[c + 2]] - p.positions[p.indices[c]];
      const glm::dvec2 d1 = p.uvs[p.indices[c + 1]] - p.uvs[p.indices[c]];
      const glm::dvec2 d2 = p.uvs[p.indices[c + 2]] - p.uvs[p.indices[c]];
      const double det = d1.x * d2.y - d2.x * d1.y;
      if (det != 0) {
        s.pu = a * ((e1 * d2.y - e2 * d1.y) / det);
        s.pv = a * ((e2 * d1.x - e1 * d2.x) / det);
      }
      s.to_object = glm::transpose(a);
      triangles.push_back(r);
      surfaces.push_back(s);
    }
  }
  const raster_reference::Frames coverage = raster_reference::rasterize(triangles, o.width, o.height, o.samples);
  const int S = int(std::lround(std::sqrt(double(o.samples))));
  const int hw = field ? field->width : o.width, hh = field ? field->height : o.height;

  std::vector<Texel> out(std::size_t(o.width) * std::size_t(o.height));
  for (int j = 0; j < o.height; ++j)
    for (int i = 0; i < o.width; ++i) {
      Texel& texel = out[std::size_t(j) * std::size_t(o.width) + std::size_t(i)];
      dvec3 ts_sum(0), os_sum(0);
      int covered = 0;
      for (int q = 0; q < o.samples; ++q) {
        const int tri = coverage.owner[(std::size_t(j) * std::size_t(o.width) + std::size_t(i)) * std::size_t(o.samples) +
                                       std::size_t(q)];
        if (tri < 0) continue;
        const Surface& s = surfaces[std::size_t(tri)];
        const RasterTriangle& r = triangles[std::size_t(tri)];
        const double u = (i + (q % S + 0.5) / S) / o.width, v = (j + (q / S + 0.5) / S) / o.height;
        // Barycentrics of (u, v) in the UV triangle.
        const double x = u, y = v;
        const double x0 = r.uv[0][0], y0 = r.uv[0][1], x1 = r.uv[1][0], y1 = r.uv[1][1], x2 = r.uv[2][0], y2 = r.uv[2][1];
        const double area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
        const double b1 = ((x - x0) * (y2 - y0) - (x2 - x0) * (y - y0)) / area;
        const double b2 = ((x1 - x0) * (y - y0) - (x - x0) * (y1 - y0)) / area;
        const double b[3] = {1 - b1 - b2, b1, b2};
        dvec3 N(0), T(0), B(0);
        double wsum = 0;
        for (int k = 0; k < 3; ++k) {
          N += b[k] * s.n[k];
          T += b[k] * s.t[k];
          B += b[k] * s.w[k] * glm::cross(s.n[k], s.t[k]);
          wsum += b[k] * s.w[k];
        }
        if (o.bitangent == Bitangent::pixel) B = (wsum < 0 ? -1.0 : 1.0) * glm::cross(N, T);
        const dvec3 n = glm::normalize(N);
        // Bilinear derivatives at the sample.
        const double hx = u * hw - 0.5, hy = v * hh - 0.5;
        const int ix = int(std::floor(hx)), iy = int(std::floor(hy));
        const double fx = hx - ix, fy = hy - iy;
        double hu = 0, hv = 0;
        if (o.exact) {
          const HeightSample e = evaluate_analytic(*analytic, u, v);
          const double scale = o.invert ? -o.height_scale : o.height_scale;
          hu = scale * e.h_u;
          hv = scale * e.h_v;
        } else
        for (int dy = 0; dy <= 1; ++dy)
          for (int dx = 0; dx <= 1; ++dx) {
            const double weight = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
            if (weight == 0) continue;
            double du, dv;
            filter_derivatives(field, analytic, hw, hh, ix + dx, iy + dy, o, du, dv);
            hu += weight * du;
            hv += weight * dv;
          }
        const dvec3 r1 = glm::cross(s.pv, n), r2 = glm::cross(n, s.pu);
        const double det = glm::dot(s.pu, r1);
        dvec3 bumped = n;
        if (std::fabs(det) > 1e-3 * glm::length(glm::cross(s.pu, s.pv))) bumped = glm::normalize(n - (hu * r1 + hv * r2) / det);
        const glm::dmat3 m(T, B, N);
        const dvec3 t = glm::normalize(glm::inverse(m) * bumped);
        ts_sum += t;
        os_sum += glm::normalize(s.to_object * bumped);
        if (covered == 0) {
          const dvec3 w = glm::normalize(m * t);
          texel.world[0] = w.x, texel.world[1] = w.y, texel.world[2] = w.z;
          for (int col = 0; col < 3; ++col)
            for (int row = 0; row < 3; ++row) texel.frame[3 * col + row] = m[col][row];
        }
        ++covered;
      }
      if (covered == 0) continue;
      texel.mask = double(covered) / o.samples;
      const dvec3 ts = glm::normalize(ts_sum), os = glm::normalize(os_sum);
      for (int c = 0; c < 3; ++c) texel.ts[c] = ts[c], texel.os[c] = os[c];
    }
  return out;
}

}  // namespace kiln::normal_reference
