#version 460
// uv_raster_jfa: one pass of jump flooding (Rong & Tan 2006, "Jump flooding in GPU with applications to
// Voronoi diagram and distance transform") over a window of whole image rows. Each texel keeps the
// nearest of the seeds held by itself and its 8 neighbours `step` texels away, so that after passes of
// step 2^k ... 1 every background texel knows (almost always exactly) its nearest covered texel: the
// source of its padding (docs/conventions.md, "UV rasterization and frames"). A small padding takes the
// exact two-pass search below instead (MODE).
//
// A seed is the covered texel's position packed as (y << 16) | x, -1 for none: decoding it costs shifts
// (no integer division), and comparing packed values orders seeds as their linear indices y * W + x,
// which is the tie rule: at equal distance the smaller index wins, so the result is deterministic.
#extension GL_GOOGLE_include_directive : require

#include "layouts.h"

layout(local_size_x = KILN_JFA_GROUP_X, local_size_y = 1, local_size_z = 1) in;

layout(set = 0, binding = 0, r32i) uniform readonly iimageBuffer seeds_in;
layout(set = 0, binding = 1, r32i) uniform writeonly iimageBuffer seeds_out;
// The texels to compute: with a finite padding only those near non-empty raster tiles can reach a
// covered texel; the others keep their "none" in both buffers.
layout(set = 0, binding = 2, rgba32i) uniform readonly iimageBuffer rects;

layout(push_constant) uniform Push { UvJfaPush p; };

// KILN_JFA_MODE_STEP: one pass of jump flooding, `step` texels. For a finite padding K = `step` (small):
// KILN_JFA_MODE_COLUMNS writes, per texel, the window row of the nearest covered texel in its column within
// K rows (-1: none; at equal distance the upper, the smaller index), and KILN_JFA_MODE_ROWS, reading those,
// the nearest covered texel within K columns: exactly the nearest seed within K along each axis, so
// exactly the nearest within distance K, with jump flooding's tie rule (the nearest seed s lies in some
// column c, whose column-nearest is at least as near; among equal distances the smaller packed index).
layout(constant_id = 0) const int MODE = KILN_JFA_MODE_STEP;

// Squared distance between texel centres: at most 2 * 32767^2, which fits a uint.
uint distance2(int seed, ivec2 texel) {
  ivec2 d = ivec2(seed & 0xffff, seed >> 16) - texel;
  return uint(d.x * d.x) + uint(d.y * d.y);
}

void main() {
  ivec4 rect = imageLoad(rects, p.first_rect + int(gl_WorkGroupID.z));
  if (int(gl_GlobalInvocationID.x) >= rect.z || int(gl_GlobalInvocationID.y) >= rect.w) return;
  int x = rect.x + int(gl_GlobalInvocationID.x);
  int row = rect.y + int(gl_GlobalInvocationID.y);
  ivec2 texel = ivec2(x, p.window_y0 + row);
  if (MODE == KILN_JFA_MODE_COLUMNS) {
    int found = imageLoad(seeds_in, row * p.width + x).r >= 0 ? row : -1;
    for (int d = 1; d <= p.step && found < 0; ++d) {
      if (row - d >= 0 && imageLoad(seeds_in, (row - d) * p.width + x).r >= 0) found = row - d;
      else if (row + d < p.rows && imageLoad(seeds_in, (row + d) * p.width + x).r >= 0) found = row + d;
    }
    imageStore(seeds_out, row * p.width + x, ivec4(found, 0, 0, 0));
    return;
  }
  if (MODE == KILN_JFA_MODE_ROWS) {
    int best = -1;
    uint best_d = 0xffffffffu;
    for (int dx = 0; dx <= p.step && uint(dx * dx) <= best_d; ++dx) {
      for (int side = -1; side <= 1; side += 2) {
        int c = x + side * dx;
        if ((dx == 0 && side > 0) || c < 0 || c >= p.width) continue;
        int r = imageLoad(seeds_in, row * p.width + c).r;
        if (r < 0) continue;
        int seed = ((p.window_y0 + r) << 16) | c;
        uint d = distance2(seed, texel);
        if (d < best_d || (d == best_d && seed < best)) {
          best = seed;
          best_d = d;
        }
      }
    }
    imageStore(seeds_out, row * p.width + x, ivec4(best, 0, 0, 0));
    return;
  }
  int best = imageLoad(seeds_in, row * p.width + x).r;
  uint best_d = best < 0 ? 0xffffffffu : distance2(best, texel);
  if (best_d != 0u) {  // a covered texel is its own nearest seed
    for (int dy = -1; dy <= 1; ++dy) {
      int r = row + dy * p.step;
      if (r < 0 || r >= p.rows) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        int c = x + dx * p.step;
        if (c < 0 || c >= p.width || (dx == 0 && dy == 0)) continue;
        int seed = imageLoad(seeds_in, r * p.width + c).r;
        if (seed < 0) continue;
        uint d = distance2(seed, texel);
        if (d < best_d || (d == best_d && seed < best)) {
          best = seed;
          best_d = d;
        }
      }
    }
  }
  imageStore(seeds_out, row * p.width + x, ivec4(best, 0, 0, 0));
}
