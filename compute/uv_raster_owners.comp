#version 460
// uv_raster_owners: a diagnostic shading pass that exposes the coverage itself, for tests of the shading
// interface (tests/gpu_uv_raster.cpp): per texel, the global index of each sample's owner triangle
// (attribute texel 0 .x, as float: exact below 2^24; -1 for none and past the last sample), the covered
// fraction, and extra[row].x + x from the pass's per-band extra input (one texel per band row).
#extension GL_GOOGLE_include_directive : require

#include "layouts.h"
#include "common/shading_pass.glsl"

const int OUTPUT_FLOATS = 18;
layout(set = 0, binding = KILN_SHADING_BINDING_OUTPUT, std430) writeonly buffer Output { float result[]; };

void main() {
  ivec2 texel;
  int index;
  if (!shading_texel(texel, index)) return;
  int base = index * OUTPUT_FLOATS;
  int covered = 0;
  for (int q = 0; q < 16; ++q) {
    int tri = q < SAMPLES ? sample_owner(index, q) : -1;
    // The owner covers its sample: a check of the setup records the passes read.
    if (tri >= 0 && !covers(inside_test(triangle_setup(tri)), sample_point(texel, q))) tri = -2;
    result[base + q] = tri < 0 ? float(tri) : imageLoad(attributes, tri).x;
    covered += tri >= 0 ? 1 : 0;
  }
  result[base + 16] = float(covered) / float(SAMPLES);
  result[base + 17] = imageLoad(extra, texel.y - p.band_y0).x + float(texel.x);
}
