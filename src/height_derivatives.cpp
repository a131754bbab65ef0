// height_derivatives: the extended height field of a window, its stencils in double, in rows over
// every core.
#include "height_derivatives.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include "mesh_normal_layout.h"

namespace kiln {
namespace {

// Index `i` of the extended field of an n-texel axis (docs/conventions.md, wrap modes).
int wrap_index(int i, int n, Wrap wrap) {
  switch (wrap) {
    case Wrap::repeat: {
      const int r = i % n;
      return r < 0 ? r + n : r;
    }
    case Wrap::clamp: return std::clamp(i, 0, n - 1);
    case Wrap::mirror: {
      const int period = 2 * n;
      int r = i % period;
      if (r < 0) r += period;
      return r < n ? r : period - 1 - r;
    }
  }
  return 0;
}

// Central-difference weights for offsets 1..reach (the weight of -k is the negative).
constexpr std::array<double, 4> kCentral2{0.5, 0, 0, 0};
constexpr std::array<double, 4> kCentral4{2.0 / 3.0, -1.0 / 12.0, 0, 0};
constexpr std::array<double, 4> kCentral6{3.0 / 4.0, -3.0 / 20.0, 1.0 / 60.0, 0};
constexpr std::array<double, 4> kCentral8{4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0};

// sum_k w_k (row[k stride] - row[-k stride]) for k = 1..Reach (a constant: the loop unrolls).
template <int Reach>
double central(const double* row, std::ptrdiff_t stride, const std::array<double, 4>& w) {
  double s = 0;
  for (int k = 1; k <= Reach; ++k) s += w[std::size_t(k - 1)] * (row[k * stride] - row[-k * stride]);
  return s;
}

}  // namespace

int filter_reach(Filter filter) {
  switch (filter) {
    case Filter::central4: return 2;
    case Filter::central6: return 3;
    default: return 1;
  }
}

DerivativeWindow derivative_window(const HeightSource& source, int output_width, int output_height, int y0, int y1) {
  // Sample points of rows [y0, y1) have v in (y0 / H_out, y1 / H_out); their bilinear neighbours lie in
  // rows floor(v H - 0.5) .. that + 1. One texel of slack on each side absorbs float rounding of the
  // device's position arithmetic. Exact integers (compute/mesh_normal_layout.h), as the device derives
  // the same window: floor(y H / H_out - 0.5) = (2 y H + H_out) / (2 H_out) - 1.
  DerivativeWindow w;
  const std::int64_t h = source.height, ho = output_height;
  w.row0 = int((2 * y0 * h + ho) / (2 * ho)) - 2;
  const int last = int((2 * y1 * h + ho) / (2 * ho)) + 1;
  w.rows = last - w.row0 + 1;
  (void)output_width;  // columns: the whole width, plus two texels of slack on each side
  w.col0 = KILN_MN_WINDOW_COL0;
  w.cols = source.width + 2 * KILN_MN_WINDOW_MARGIN;
  return w;
}

HeightSample analytic_derivatives(const HeightSource& source, double u, double v) {
  HeightSample s = evaluate_analytic(*source.analytic, u, v);
  s.h_u *= source.scale;
  s.h_v *= source.scale;
  return s;
}

void fill_derivatives(const HeightSource& source, const DerivativeWindow& window, float* out) {
  const int reach = kReferenceReach;  // >= every filter's reach
  const int ext_cols = window.cols + 2 * reach;
  const int W = source.width, H = source.height;
  const double su = source.scale * W, sv = source.scale * H;  // per texel -> per unit of u, v
  const std::array<double, 4>& filter_weights = source.filter == Filter::central4   ? kCentral4
                                                : source.filter == Filter::central6 ? kCentral6
                                                                                    : kCentral2;
  // The 3x3 filters: [s m s] across, [-1 0 1] along, divided by their sum of weights times 2.
  double side = 0, middle = 1;
  switch (source.filter) {
    case Filter::sobel: side = 1, middle = 2; break;
    case Filter::scharr: side = 3, middle = 10; break;
    case Filter::prewitt: side = 1, middle = 1; break;
    default: break;
  }
  const double cross_sum = 2 * side + middle;
  const int filter_width = filter_reach(source.filter);

  auto analytic_height = [&](int i, int j) -> double {
    return evaluate_analytic(*source.analytic, (i + 0.5) / W, (j + 0.5) / H).h;
  };

  // A map's columns through the wrap mode, once per window (not two integer divisions a texel).
  std::vector<std::size_t> wrapped_cols;
  if (!source.analytic) {
    wrapped_cols.resize(std::size_t(ext_cols));
    for (int c = 0; c < ext_cols; ++c) wrapped_cols[std::size_t(c)] = std::size_t(wrap_index(window.col0 - reach + c, W, source.wrap));
  }

  auto rows_job = [&](int first, int last) {
    // The extended heights of the rows this job needs, `reach` texels of margin all round.
    const int ext_rows = last - first + 2 * reach;
    std::vector<double> h(std::size_t(ext_rows) * std::size_t(ext_cols));
    for (int r = 0; r < ext_rows; ++r) {
      double* row = h.data() + std::size_t(r) * ext_cols;
      const int j = window.row0 + first - reach + r;
      if (source.analytic) {
        for (int c = 0; c < ext_cols; ++c) row[c] = analytic_height(window.col0 - reach + c, j);
      } else {
        const float* texels = source.field->texels.data() + std::size_t(wrap_index(j, H, source.wrap)) * std::size_t(W);
        for (int c = 0; c < ext_cols; ++c) row[c] = texels[wrapped_cols[std::size_t(c)]];
      }
    }
    // One row's texels, the filter's reach a constant (0: the 3 x 3 cross filters).
    auto row_texels = [&]<int Reach>(const double* centre_row, float* o) {
      for (int c = 0; c < window.cols; ++c, o += 4) {
        const double* p = centre_row + c;
        double du, dv;
        if constexpr (Reach == 0) {
          du = (side * (p[-ext_cols + 1] - p[-ext_cols - 1]) + middle * (p[1] - p[-1]) +
                side * (p[ext_cols + 1] - p[ext_cols - 1])) /
               (2 * cross_sum);
          dv = (side * (p[ext_cols - 1] - p[-ext_cols - 1]) + middle * (p[ext_cols] - p[-ext_cols]) +
                side * (p[ext_cols + 1] - p[-ext_cols + 1])) /
               (2 * cross_sum);
        } else {
          du = central<Reach>(p, 1, filter_weights);
          dv = central<Reach>(p, ext_cols, filter_weights);
        }
        o[0] = float(du * su);
        o[1] = float(dv * sv);
        o[2] = float(central<4>(p, 1, kCentral8) * su);
        o[3] = float(central<4>(p, ext_cols, kCentral8) * sv);
      }
    };
    for (int r = first; r < last; ++r) {
      const double* centre_row = h.data() + std::size_t(r - first + reach) * ext_cols + reach;
      float* o = out + std::size_t(r) * window.cols * 4;
      if (filter_width == 1 && side != 0) row_texels.template operator()<0>(centre_row, o);
      else if (filter_width == 1) row_texels.template operator()<1>(centre_row, o);
      else if (filter_width == 2) row_texels.template operator()<2>(centre_row, o);
      else row_texels.template operator()<3>(centre_row, o);
    }
  };
  const unsigned cores = std::max(1u, std::min(8u, std::thread::hardware_concurrency()));
  const int jobs = int(std::min<unsigned>(cores, unsigned(std::max(1, window.rows / 16))));
  if (jobs <= 1) {
    rows_job(0, window.rows);
    return;
  }
  std::vector<std::thread> threads;
  for (int k = 0; k < jobs; ++k) {
    const int first = window.rows * k / jobs, last = window.rows * (k + 1) / jobs;
    threads.emplace_back(rows_job, first, last);
  }
  for (std::thread& t : threads) t.join();
}

AngleStats unit_quad_discretization(const HeightSource& source, int step) {
  // One window per lattice row: the derivatives of that row, then every step-th of them.
  std::vector<float> angles;
  std::vector<float> row(std::size_t(source.width + 4) * 4);
  for (int j = 0; j < source.height; j += step) {
    DerivativeWindow w;
    w.col0 = 0;
    w.cols = source.width;
    w.row0 = j;
    w.rows = 1;
    fill_derivatives(source, w, row.data());
    for (int i = 0; i < source.width; i += step) {
      const float* d = row.data() + std::size_t(i) * 4;
      const double a[3] = {-d[0], d[1], 1.0}, b[3] = {-d[2], d[3], 1.0};
      const double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
      const double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
      angles.push_back(float(std::atan2(std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), dot) * 57.29577951308232));
    }
  }
  AngleStats s;
  s.count = angles.size();
  if (angles.empty()) return s;
  double sum = 0;
  for (float a : angles) sum += a, s.max_deg = std::max<double>(s.max_deg, a);
  s.mean_deg = sum / double(angles.size());
  const std::size_t k = std::min(angles.size() - 1, std::size_t(std::ceil(0.99 * double(angles.size()))) - 1);
  std::nth_element(angles.begin(), angles.begin() + std::ptrdiff_t(k), angles.end());
  s.p99_deg = angles[k];
  return s;
}

}  // namespace kiln
