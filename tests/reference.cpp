// CPU reference of the height-to-normal bake (docs/conventions.md), double precision.
#include "reference.h"

#include <cmath>

namespace kiln::reference {
namespace {

// Kernels along u as 3x3 weights [row dy][column dx], with their normalization: a linear ramp of
// slope 1 per texel gives exactly 1. Along v the transpose.
struct Kernel {
  double w[3][3];
  double divisor;
};

Kernel kernel_u(Filter f) {
  switch (f) {
    case Filter::central: return {{{0, 0, 0}, {-1, 0, 1}, {0, 0, 0}}, 2};
    case Filter::sobel: return {{{-1, 0, 1}, {-2, 0, 2}, {-1, 0, 1}}, 8};
    case Filter::scharr: return {{{-3, 0, 3}, {-10, 0, 10}, {-3, 0, 3}}, 32};
    case Filter::prewitt: return {{{-1, 0, 1}, {-1, 0, 1}, {-1, 0, 1}}, 6};
    case Filter::central4:
    case Filter::central6: break;  // the unit-quad stage's reference has only the 3x3 filters
  }
  return {};
}

}  // namespace

double height_at(const HeightField& h, int i, int j, Wrap wrap, bool invert) {
  auto index = [wrap](int k, int n) {
    switch (wrap) {
      case Wrap::repeat: return ((k % n) + n) % n;
      case Wrap::clamp: return k < 0 ? 0 : (k >= n ? n - 1 : k);
      case Wrap::mirror: {
        // Mirrored repeat: ..., 1, 0 | 0, 1, ..., n-1 | n-1, n-2, ...
        int period = 2 * n;
        int m = ((k % period) + period) % period;
        return m < n ? m : period - 1 - m;
      }
    }
    return 0;
  };
  double v = h.texels[std::size_t(index(j, h.height)) * h.width + index(i, h.width)];
  return invert ? 1.0 - v : v;
}

void derivatives_at(const HeightField& h, int i, int j, const NormalOptions& o, double& hu, double& hv) {
  const Kernel k = kernel_u(o.filter);
  double su = 0, sv = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      double value = height_at(h, i + dx, j + dy, o.wrap, o.invert_height);
      su += k.w[dy + 1][dx + 1] * value;
      sv += k.w[dx + 1][dy + 1] * value;  // transposed kernel: along v (rows, increasing v downwards)
    }
  hu = o.height_scale * su / k.divisor * h.width;
  hv = o.height_scale * sv / k.divisor * h.height;
}

void encode(const double t[3], const NormalOptions& o, double rgb[3]) {
  double s[3] = {t[0], o.normal_y == NormalY::down ? -t[1] : t[1], t[2]};
  for (int c = 0; c < 3; ++c) rgb[c] = o.encoding == Encoding::unorm ? 0.5 * s[c] + 0.5 : s[c];
}

void decode(const float rgb[3], const NormalOptions& o, double t[3]) {
  for (int c = 0; c < 3; ++c) t[c] = o.encoding == Encoding::unorm ? 2.0 * rgb[c] - 1.0 : rgb[c];
  if (o.normal_y == NormalY::down) t[1] = -t[1];
}

double angle_degrees(const double a[3], const double b[3]) {
  double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  double cross = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::atan2(cross, dot) * 180.0 / M_PI;
}

std::vector<NormalTexel> bake_normals(const HeightField& h, const NormalOptions& o) {
  const int W = o.output_width ? o.output_width : h.width;
  const int H = o.output_height ? o.output_height : h.height;
  std::vector<NormalTexel> out(std::size_t(W) * H);
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      // The texel centre (u, v) and its position in height-map texels (centres at integers).
      const double u = (i + 0.5) / W, v = (j + 0.5) / H;
      const double x = u * h.width - 0.5, y = v * h.height - 0.5;
      const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
      const double fx = x - x0, fy = y - y0;
      double hu = 0, hv = 0;
      for (int dy = 0; dy <= 1; ++dy)
        for (int dx = 0; dx <= 1; ++dx) {
          const double weight = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
          if (weight == 0) continue;
          double du, dv;
          derivatives_at(h, x0 + dx, y0 + dy, o, du, dv);
          hu += weight * du;
          hv += weight * dv;
        }
      // Unit quad: n' = normalize(-h_u, +h_v, 1), and the tangent frame is the identity.
      NormalTexel& t = out[std::size_t(j) * W + i];
      const double n[3] = {-hu, hv, 1.0};
      const double length = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      for (int c = 0; c < 3; ++c) t.t[c] = n[c] / length;
      encode(t.t, o, t.rgb);
    }
  return out;
}

}  // namespace kiln::reference
