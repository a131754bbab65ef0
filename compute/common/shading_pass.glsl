// shading_pass: the bindings, push constants and helpers every shading pass shares (layouts.h,
// "Shading passes"; src/uv_raster.h ShadingPass). A pass includes this after layouts.h, declares its own
// output at binding KILN_SHADING_BINDING_OUTPUT, and in main():
//   ivec2 texel; int index;
//   if (!shading_texel(texel, index)) return;          // outside the tile
//   for (int q = 0; q < SAMPLES; ++q) {
//     int tri = sample_owner(index, q);                 // band-local, -1 = not covered
//     if (tri < 0) continue;
//     RasterSetup s;
//     if (!WALK_EDGES) s = triangle_setup(tri);       // the walk's edge functions serve instead
//     ... imageLoad(attributes, ATTRIBUTE_TEXELS * tri + k) ..., among them |1 / 2A| (inverse_area_float)
//     vec3 b = owner_barycentrics(s, abs_inverse_area, texel, q);
//   }
//   ... write output[index * OUTPUT_FLOATS + c], every texel of the tile, covered or not ...
#ifndef KILN_SHADING_PASS_GLSL
#define KILN_SHADING_PASS_GLSL

#include "common/raster_setup.glsl"

#if KILN_RASTER_GROUP != 8
#error "shading_texel's Morton order is written for 8 x 8 workgroups"
#endif
layout(local_size_x = KILN_RASTER_GROUP, local_size_y = KILN_RASTER_GROUP, local_size_z = 1) in;

layout(set = 0, binding = KILN_SHADING_BINDING_RECORDS, rgba32i) uniform readonly iimageBuffer records;
layout(set = 0, binding = KILN_SHADING_BINDING_ATTRIBUTES, rgba32f) uniform readonly imageBuffer attributes;
layout(set = 0, binding = KILN_SHADING_BINDING_OWNERS, r32i) uniform readonly iimageBuffer owners;
layout(set = 0, binding = KILN_SHADING_BINDING_EXTRA, rgba32f) uniform readonly imageBuffer extra;

// A pass with push words of its own (ShadingPass::push_words) defines KILN_SHADING_PUSH_TAIL, the members
// that follow the header, before including this.
#ifdef KILN_SHADING_PUSH_TAIL
layout(push_constant) uniform Push {
  UvRasterPush p;
  KILN_SHADING_PUSH_TAIL;
};
#else
layout(push_constant) uniform Push { UvRasterPush p; };
#endif

#include "common/coverage.glsl"

// 1: no coverage pass ran; this pass finds each texel's owners itself (common/coverage.glsl, the same
// walk, so the same owners) and never reads the owner map.
layout(constant_id = KILN_SPEC_FUSED_COVERAGE) const int FUSED_COVERAGE = 0;
// Fused, with every triangle small: the walk keeps each sample's edge functions, and owner_barycentrics
// takes them with the owner's |1 / 2A| from the pass's attributes (ShadingPass::inverse_area_float)
// instead of loading its setup (two loads a sample on lavapipe, where both sides of an `if` run).
const bool WALK_EDGES = FUSED_COVERAGE != 0 && ALL_SMALL != 0;
int g_owners[SAMPLES];
ivec3 g_edges[SAMPLES];

// This invocation's texel (image coordinates) and its index in the band's outputs, (y - band_y0) *
// width + x; false for invocations outside their tile.
bool shading_texel(out ivec2 texel, out int index) {
  int entry = p.first_entry + int(gl_WorkGroupID.z);
  ivec4 rect = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry);  // x0 y0 w h
  // Invocation i of the 8 x 8 workgroup takes the texel of Morton order i (x0 y0 x1 y1 x2 y2), so that
  // lavapipe's 8-wide subgroups are 4 x 2 blocks rather than rows: a block needs fewer of the tile's
  // triangles, and the walk stops after 2.41 instead of 2.65 of them a subgroup (the 4096² bench sphere).
  uint i = gl_LocalInvocationIndex;
  ivec2 local_texel = ivec2(gl_WorkGroupID.xy * uint(KILN_RASTER_GROUP)) +
                      ivec2((i & 1u) | ((i >> 1u) & 2u) | ((i >> 2u) & 4u), ((i >> 1u) & 1u) | ((i >> 2u) & 2u) | ((i >> 3u) & 4u));
  texel = rect.xy + local_texel;
  index = (texel.y - p.band_y0) * p.width + texel.x;
  bool inside = local_texel.x < rect.z && local_texel.y < rect.w;
  if (FUSED_COVERAGE != 0 && inside) tile_owners(entry, texel, true, WALK_EDGES, g_owners, g_edges);
  return inside;
}

// The band-local triangle owning sample q of the texel at `index`, -1 when none covers it.
int sample_owner(int index, int q) {
  return FUSED_COVERAGE != 0 ? g_owners[q] : imageLoad(owners, index * SAMPLES + q).r;
}

RasterSetup triangle_setup(int tri) {
  int setup = p.setup_offset + KILN_RASTER_SETUP_TEXELS * tri;
  return unpack_setup(imageLoad(records, setup), imageLoad(records, setup + 1));
}

// The barycentrics of sample q of `texel` in its owner: from the walk's edge functions and the owner's
// |1 / 2A| (abs_inverse_double_area) when WALK_EDGES, else from the owner's setup `s` (triangle_setup,
// not loaded when WALK_EDGES). The same bits either way: float(E_k) * (1 / 2A), signs cancelling.
vec3 owner_barycentrics(RasterSetup s, float abs_inverse_double_area, ivec2 texel, int q) {
  if (WALK_EDGES) return vec3(g_edges[q]) * abs_inverse_double_area;
  return barycentrics(s, sample_point(texel, q));
}

#endif
