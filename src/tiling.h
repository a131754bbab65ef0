// tiling: splits an output image into bands of rows and bands into tiles that respect the device's
// limits (texel buffer elements, memory per band), and copies the height region a tile needs, wrap
// mode applied.
#pragma once

#include <cstdint>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

// One tile: an output rectangle and the height-map rectangle its stencils read (source coordinates
// may lie outside the height map; gather_height_region() applies the wrap mode).
struct Tile {
  int x0 = 0, y0 = 0, width = 0, height = 0;
  int source_x0 = 0, source_y0 = 0, source_width = 0, source_height = 0;
};

// A band: full-width rows [y0, y0 + height) of the output, made of tiles side by side. The writer
// receives whole bands, in order.
struct Band {
  int y0 = 0;
  int height = 0;
  std::vector<Tile> tiles;
};

struct TilePlan {
  std::vector<Band> bands;
  int max_tile_width = 0, max_tile_height = 0;      // largest output tile
  int max_source_width = 0, max_source_height = 0;  // largest source region
  std::int64_t max_band_texels = 0;                 // largest band, output texels
};

struct TileLimits {
  std::int64_t max_buffer_texels = std::int64_t(1) << 27;  // the device's maxTexelBufferElements
  int max_tile_width = 0;              // 0: the whole output width
  std::int64_t max_band_texels = 0;    // 0: the default (2 Mi texels)
  int row_multiple = 16;               // band heights are multiples of this (KILN_STRIP_ROWS)
  int left_halo = 0;                   // > 0: the source starts this many texels left of the tile
                                       //   (instead of the stencil's own reach), as the vec4 path needs
  int pitch_multiple = 1;              // source widths are rounded up to a multiple of this
};

// Source interval [first, last] of height texels read by output texels [a, b) along an axis of
// `output_size` texels over a height axis of `height_size` texels (docs/conventions.md: a texel
// centre maps to x = u * height_size - 0.5; filters read one texel either side, bilinear one more).
void source_interval(int a, int b, int output_size, int height_size, int& first, int& last);

TilePlan plan_tiles(int output_width, int output_height, int height_width, int height_height,
                    const TileLimits& limits);

// Index i of an axis of n texels under a wrap mode (docs/conventions.md, "Texture space"):
// repeat: i mod n; clamp: [0, n - 1]; mirror: GL's MIRRORED_REPEAT (-1 -> 0, n -> n - 1).
int wrap_index(int i, int n, Wrap wrap);

// Copies height texels [x0, x0 + w) x [y0, y0 + h) (wrapped) into dst, row-major with pitch w.
// `heights` is width x height, row 0 at the top.
void gather_height_region(const float* heights, int width, int height, Wrap wrap, int x0, int y0, int w,
                          int h, float* dst);

// floor(a / b) for b > 0.
inline int floor_div(std::int64_t a, std::int64_t b) {
  std::int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return static_cast<int>(q);
}

}  // namespace kiln
