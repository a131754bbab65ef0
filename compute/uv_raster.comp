#version 460
// uv_raster: the coverage pass. One invocation per texel of a raster tile finds, for each of its sample
// points, the first triangle of the tile's list that covers it, and writes it to the owner map
// (layouts.h); shading passes (uv_raster_frames.comp, ...) then turn owners into values
// (docs/conventions.md, "UV rasterization and frames").
//
// Coverage is exact: corners and sample points are integers in 1/768 texel (KILN_RASTER_SUBPIXELS), and
// each edge function is an exact integer (int32 when the host found that it fits, otherwise 64-bit from
// imulExtended), so a sample on an edge shared by two triangles is decided by the same tie rule (the
// flags the host derived from the edge's direction: the top-left rule) in both, and is covered exactly
// once. Lists hold triangles in increasing index, and a sample keeps the first triangle that covers it:
// the lowest index wins.
//
// Tiles are small (8 x 8 texels by default: one workgroup), so a tile's list holds only the few
// triangles whose box meets it, and each invocation simply walks it (common/coverage.glsl). On lavapipe
// (a subgroup of 8 runs in lockstep; cost is per executed instruction and access, NOTES.md) this
// measured ~4x faster at 4096^2 than 64-texel tiles whose longer lists each subgroup culled with ballots
// and shuffles (docs/benchmarks.md).
//
// A bake with a single shading pass skips this pass: the shading pass finds its owners itself
// (KILN_SPEC_FUSED_COVERAGE), and the owner map is neither written nor read.
#extension GL_GOOGLE_include_directive : require

#include "layouts.h"
#include "common/raster_setup.glsl"

layout(local_size_x = KILN_RASTER_GROUP, local_size_y = KILN_RASTER_GROUP, local_size_z = 1) in;

// The band's input: dispatch entries, triangle setup and packed tile lists.
layout(set = 0, binding = 0, rgba32i) uniform readonly iimageBuffer records;
layout(set = 0, binding = 1, r32i) uniform writeonly iimageBuffer owners;

layout(push_constant) uniform Push { UvRasterPush p; };

#include "common/coverage.glsl"

void main() {
  int entry = p.first_entry + int(gl_WorkGroupID.z);
  ivec4 rect = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry);  // x0 y0 w h
  ivec2 local_texel = ivec2(gl_GlobalInvocationID.xy);
  bool in_tile = local_texel.x < rect.z && local_texel.y < rect.w;
  ivec2 texel = rect.xy + local_texel;
  int owner[SAMPLES];
  ivec3 edges[SAMPLES];  // not asked for
  tile_owners(entry, texel, in_tile, false, owner, edges);
  if (!in_tile) return;
  int index = SAMPLES * ((texel.y - p.band_y0) * p.width + texel.x);
  for (int q = 0; q < SAMPLES; ++q) imageStore(owners, index + q, ivec4(owner[q]));
}
