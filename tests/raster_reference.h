// raster_reference: a plain C++ implementation of UV rasterization, frames and padding, written from
// docs/conventions.md ("UV rasterization and frames") and sharing no code with src/uv_raster.cpp or its
// shaders: double-precision barycentrics, one sample at a time, brute-force nearest covered texel.
// Slow by design; for the small scenes of the tests.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "uv_raster.h"

namespace kiln::raster_reference {

struct Frames {
  int width = 0, height = 0, samples = 1;
  std::vector<double> texels;    // 12 per texel, laid out as FrameMap::texels
  // Per sample point (texel-major, then sample a + s * b): the triangle that owns it (-1 none), the
  // number of triangles that cover it before overlaps are resolved, and the number of triangles whose
  // snapped edges pass exactly through it (those the tie rule decides).
  std::vector<int> owner;
  std::vector<int> cover_count;
  std::vector<int> edge_count;

  double at(int i, int j, int channel) const {
    return texels[(std::size_t(j) * width + i) * kFrameFloats + channel];
  }
  int count_at(int i, int j, int sample = 0) const {
    return cover_count[(std::size_t(j) * width + i) * samples + sample];
  }
  int edges_at(int i, int j, int sample = 0) const {
    return edge_count[(std::size_t(j) * width + i) * samples + sample];
  }
};

// Coverage and per-texel frames. The corners must snap to within +-2^26 units of 1/768 texel, so that
// every edge function is exact in double (the tests' sizes are far below).
Frames rasterize(std::span<const RasterTriangle> triangles, int width, int height, int samples);

// Padding: every background texel within `padding` texels (Euclidean, between centres; -1: any distance)
// of a covered texel takes the values of the nearest one (at equal distance the smaller linear index),
// with mask 0.
void pad(Frames& frames, int padding);

// Per texel, the squared distance to the nearest covered texel; -1 when nothing is covered.
std::vector<std::int64_t> nearest_covered_distance2(const Frames& frames);

// Whether the texel centre (i + 0.5, j + 0.5) lies inside the unsnapped UV triangle with at least `margin`
// texels to each of its edges (double precision).
bool centre_strictly_inside(const RasterTriangle& triangle, int width, int height, int i, int j, double margin);

}  // namespace kiln::raster_reference
