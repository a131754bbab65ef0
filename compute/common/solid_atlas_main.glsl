// solid_atlas_main: the solid-texture shading pass's bindings, the noise (its table is the start of the
// pass's extra input, then the colour table) and main() (src/uv_raster.h ShadingPass; docs/conventions.md,
// "Solid textures"). Include after solid_params.glsl; the including file defines
// `vec4 kiln_pattern_value(dvec3 p)` (the built-in pattern, or the user's), before or after. Per sample, the pattern-space point is the triangle's
// double anchor plus float barycentric offsets along its edges, so the lattice survives far from the
// origin; the texel stores the mean over its covered samples.
#ifndef KILN_SOLID_ATLAS_MAIN_GLSL
#define KILN_SOLID_ATLAS_MAIN_GLSL

#include "layouts.h"
// The pattern's parameters are push constants (compute/solid_layout.h SolidParams): a new value
// needs no new pipeline.
#define KILN_SHADING_PUSH_TAIL SolidParams kiln_params
#include "common/shading_pass.glsl"
#include "common/solid_params_push.glsl"

layout(set = 0, binding = KILN_SHADING_BINDING_OUTPUT, std430) writeonly buffer Solid { float solid[]; };
// The same buffer as pairs and quads of floats (variables of one binding alias, all storage buffers, as
// Vulkan allows). lavapipe stores a vector in one pass over a subgroup's lanes and each scalar in a pass
// of its own, whether any lane is active or not (both sides of an `if` run): so a texel of 2 or 4 floats
// is one store, and a check record 2 or 3 (docs/benchmarks.md, "A store is a pass over the lanes").
layout(set = 0, binding = KILN_SHADING_BINDING_OUTPUT, std430) writeonly buffer SolidPairs { vec2 solid_pairs[]; };
layout(set = 0, binding = KILN_SHADING_BINDING_OUTPUT, std430) writeonly buffer SolidQuads { vec4 solid_quads[]; };
layout(constant_id = KILN_SOLID_SPEC_CHANNELS) const int kiln_channels = 1;
#define KILN_NOISE_TABLE extra
#define KILN_SOLID_TABLE(k) imageLoad(extra, KILN_NOISE_TABLE_TEXELS + (k))
#include "common/noise.glsl"
#include "common/solid_color.glsl"

vec4 kiln_pattern_value(dvec3 p);

void main() {
  ivec2 texel;
  int index;
  if (!shading_texel(texel, index)) return;
  const int floats = 1 + kiln_channels;
  int out_index = floats * index;

  vec4 sum = vec4(0.0), first = vec4(0.0);
  vec3 first_hi = vec3(0.0), first_lo = vec3(0.0);
  int covered = 0, loaded = -1;
  RasterSetup s;
  float abs_inverse_area = 0.0;  // |1 / 2A| (owner_barycentrics)
  dvec3 anchor = dvec3(0.0);
  vec3 e1 = vec3(0.0), e2 = vec3(0.0);
  for (int q = 0; q < SAMPLES; ++q) {
    int tri = sample_owner(index, q);
    if (tri < 0) continue;
    if (tri != loaded) {
      if (!WALK_EDGES) s = triangle_setup(tri);
      int a = KILN_SOLID_ATTRIBUTE_TEXELS * tri;
      vec4 anchor_hi = imageLoad(attributes, a + KILN_SOLID_ATTR_ANCHOR_HI);
      abs_inverse_area = anchor_hi.w;
      anchor = dvec3(anchor_hi.xyz) +
               dvec3(imageLoad(attributes, a + KILN_SOLID_ATTR_ANCHOR_LO).xyz);
      e1 = imageLoad(attributes, a + KILN_SOLID_ATTR_EDGE1).xyz;
      e2 = imageLoad(attributes, a + KILN_SOLID_ATTR_EDGE2).xyz;
      loaded = tri;
    }
    vec3 b = owner_barycentrics(s, abs_inverse_area, texel, q);
    dvec3 p = anchor + dvec3(b.y * e1 + b.z * e2);
    vec4 value = kiln_solid_output(kiln_pattern_value(p));
    if (covered == 0) {
      first = value;
      first_hi = vec3(p);
      first_lo = vec3(p - dvec3(first_hi));
    }
    sum += value;
    ++covered;
  }
  float mask = float(covered) / float(SAMPLES);
  vec4 value = kiln_loops_checked(covered > 0 ? sum / float(covered) : vec4(0.0));
  if (floats == 2) {
    solid_pairs[index] = vec2(mask, value.x);
  } else if (floats == 4) {
    solid_quads[index] = vec4(mask, value.xyz);
  } else {
    solid[out_index] = mask;
    solid[out_index + 1] = value.x;
    solid[out_index + 2] = value.y;
    solid[out_index + 3] = value.z;
    solid[out_index + 4] = value.w;
  }
  // The check record only where the host reads it (each store costs at every texel on lavapipe, hence
  // vec4s), at the tail's 16-byte boundary (src/uv_raster.h shading_tail_start).
  const int E = KILN_SOLID_CHECK_EVERY;
  if (texel.x % E == 0 && texel.y % E == 0) {
    int lattice_row = texel.y / E - (p.band_y0 + E - 1) / E;  // in the band
    int tail_quads = (p.band_rows * p.width * floats + 3) / 4;
    int record = tail_quads + (KILN_SOLID_CHECK_FLOATS / 4) * (lattice_row * ((p.width + E - 1) / E) + texel.x / E);
    solid_quads[record] = vec4(first_hi, covered > 0 ? 1.0 : 0.0);
    solid_quads[record + 1] = vec4(first_lo, first.x);
    if (kiln_channels > 1) solid_quads[record + 2] = vec4(first.yzw, 0.0);
  }
}

#endif
