// height_derivatives: the scaled height derivatives a mesh normal bake samples (docs/conventions.md,
// "Height to normal"), computed on the host in double precision for the window of height-map texels
// that a band of output rows needs. Each window texel holds four floats: h_u, h_v from the chosen
// --filter and r_u, r_v from the 8th-order reference stencil whose difference is the report's
// discretization estimate; all per unit of u and v and multiplied by the height scale (negated for
// --invert-height).
#pragma once

#include <optional>

#include "analytic.h"
#include "kiln/kiln.h"

namespace kiln {

struct HeightSource {
  const HeightField* field = nullptr;      // a height map, extended beyond its borders by `wrap`
  std::optional<AnalyticField> analytic;   // or an analytic field, sampled at the texel centres of a
                                           //   width x height map and beyond its borders by itself
  int width = 0, height = 0;               // the height map's size in texels
  Filter filter = Filter::central;
  Wrap wrap = Wrap::repeat;
  double scale = 1.0;                      // height-scale, negated for --invert-height
};

// Height texels [col0, col0 + cols) x [row0, row0 + rows) of the extended field (indices may lie
// beyond the map: the window holds what the wrap mode, or the analytic field, puts there).
struct DerivativeWindow {
  int col0 = 0, row0 = 0, cols = 0, rows = 0;
  std::size_t texels() const { return std::size_t(cols) * std::size_t(rows); }
};

// The window that bilinear sampling at every sample point of output rows [y0, y1) of an
// output_width x output_height map reads: the texels around x = u W - 0.5, y = v H - 0.5.
DerivativeWindow derivative_window(const HeightSource& source, int output_width, int output_height, int y0, int y1);

// Fills `out` (4 floats per window texel, row-major) with h_u, h_v, r_u, r_v. Uses every core.
void fill_derivatives(const HeightSource& source, const DerivativeWindow& window, float* out);

// The filter's half-width in texels (1 for the 3x3 filters, 2 for central4, 3 for central6) and the
// reference stencil's (4).
int filter_reach(Filter filter);
inline constexpr int kReferenceReach = 4;

// The discretization estimate of the unit-quad stage (docs/conventions.md): the angle between
// normalize(-h_u, h_v, 1) from the filter and from the reference stencil at every `step`-th height
// texel along both axes (a lattice of 1 / step^2 of them). Uses every core.
AngleStats unit_quad_discretization(const HeightSource& source, int step);

// The exact derivative of an analytic source at (u, v), scaled like the filters' (h_u, h_v).
HeightSample analytic_derivatives(const HeightSource& source, double u, double v);

}  // namespace kiln
