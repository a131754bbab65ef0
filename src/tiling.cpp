// tiling: bands and tiles within device limits; wrapped gathers of the height region of a tile.
#include "tiling.h"

#include <algorithm>
#include <cstring>

namespace kiln {

void source_interval(int a, int b, int output_size, int height_size, int& first, int& last) {
  if (output_size == height_size) {
    first = a - 1;
    last = b;  // b - 1 + 1
    return;
  }
  // x(i) = (i + 0.5) * N / No - 0.5 = ((2i + 1) N - No) / (2 No), exactly, in integers.
  const std::int64_t n = height_size, no = output_size;
  first = floor_div((2 * std::int64_t(a) + 1) * n - no, 2 * no) - 1;
  last = floor_div((2 * std::int64_t(b - 1) + 1) * n - no, 2 * no) + 2;
}

TilePlan plan_tiles(int output_width, int output_height, int height_width, int height_height,
                    const TileLimits& limits) {
  TilePlan plan;
  const std::int64_t band_texels = limits.max_band_texels > 0 ? limits.max_band_texels : (std::int64_t(2) << 20);
  const int multiple = std::max(limits.row_multiple, 1);
  const double ratio_x = double(height_width) / output_width;
  const double ratio_y = double(height_height) / output_height;

  int tile_width = limits.max_tile_width > 0 ? std::min(output_width, limits.max_tile_width) : output_width;
  const int columns = (output_width + tile_width - 1) / tile_width;
  tile_width = (output_width + columns - 1) / columns;  // even split

  // Band rows: as many as the band budget allows, fewer while the band's height regions (the source is
  // ~ratio larger than the output, plus a halo of up to 3 texels) would overflow one texel buffer.
  int band_rows = int(std::clamp<std::int64_t>(band_texels / output_width, 1, output_height));
  auto source_texels = [&](int rows) {
    return double(columns) * (tile_width * ratio_x + 4) * (rows * ratio_y + 4);
  };
  while (band_rows > 1 && source_texels(band_rows) > double(limits.max_buffer_texels)) band_rows /= 2;
  if (band_rows >= multiple) band_rows -= band_rows % multiple;

  for (int y0 = 0; y0 < output_height; y0 += band_rows) {
    Band band;
    band.y0 = y0;
    band.height = std::min(band_rows, output_height - y0);
    for (int c = 0; c < columns; ++c) {
      Tile t;
      t.x0 = c * tile_width;
      t.width = std::min(tile_width, output_width - t.x0);
      if (t.width <= 0) break;
      t.y0 = band.y0;
      t.height = band.height;
      int first = 0, last = 0;
      source_interval(t.x0, t.x0 + t.width, output_width, height_width, first, last);
      if (limits.left_halo > 0) first = std::min(first, t.x0 - limits.left_halo);
      t.source_x0 = first;
      // The vec4 path reads up to 4 texels past its last column group: whole groups plus 2 spare.
      if (limits.left_halo > 0) last = std::max(last, t.x0 + 4 * ((t.width + 3) / 4) + 3);
      const int pitch = std::max(limits.pitch_multiple, 1);
      t.source_width = (last - first + 1 + pitch - 1) / pitch * pitch;
      source_interval(t.y0, t.y0 + t.height, output_height, height_height, first, last);
      t.source_y0 = first;
      t.source_height = last - first + 1;
      plan.max_tile_width = std::max(plan.max_tile_width, t.width);
      plan.max_tile_height = std::max(plan.max_tile_height, t.height);
      plan.max_source_width = std::max(plan.max_source_width, t.source_width);
      plan.max_source_height = std::max(plan.max_source_height, t.source_height);
      band.tiles.push_back(t);
    }
    plan.max_band_texels = std::max(plan.max_band_texels, std::int64_t(band.height) * output_width);
    plan.bands.push_back(std::move(band));
  }
  return plan;
}

int wrap_index(int i, int n, Wrap wrap) {
  switch (wrap) {
    case Wrap::repeat: {
      int m = i % n;
      return m < 0 ? m + n : m;
    }
    case Wrap::clamp:
      return std::clamp(i, 0, n - 1);
    case Wrap::mirror: {
      // Period 2n: 0..n-1 forwards, then n-1..0 (each border texel repeated once).
      int period = 2 * n;
      int m = i % period;
      if (m < 0) m += period;
      return m < n ? m : period - 1 - m;
    }
  }
  return 0;
}

void gather_height_region(const float* heights, int width, int height, Wrap wrap, int x0, int y0, int w,
                          int h, float* dst) {
  // The interior columns of a row are one memcpy; only the few halo columns need wrapping.
  const int inner_first = std::clamp(x0, 0, width);
  const int inner_last = std::clamp(x0 + w, 0, width);  // exclusive
  for (int r = 0; r < h; ++r) {
    const float* src = heights + std::size_t(wrap_index(y0 + r, height, wrap)) * width;
    float* out = dst + std::size_t(r) * w;
    for (int x = x0; x < std::min(inner_first, x0 + w); ++x) out[x - x0] = src[wrap_index(x, width, wrap)];
    if (inner_last > inner_first)
      std::memcpy(out + (inner_first - x0), src + inner_first, sizeof(float) * (inner_last - inner_first));
    for (int x = std::max(inner_last, x0); x < x0 + w; ++x) out[x - x0] = src[wrap_index(x, width, wrap)];
  }
}

}  // namespace kiln
