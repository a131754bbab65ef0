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
// On lavapipe a subgroup runs in lockstep and cost is per executed instruction and access (NOTES.md),
// so the walk tests gl_SubgroupSize boxes per step, one per lane, instead of every lane loading every
// box; only triangles whose box meets the subgroup's texels get edge tests.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_shuffle : require

#include "layouts.h"
#include "common/raster_setup.glsl"

layout(local_size_x = KILN_RASTER_GROUP, local_size_y = KILN_RASTER_GROUP, local_size_z = 1) in;

// The band's input: dispatch entries, triangle setup and packed tile lists.
layout(set = 0, binding = 0, rgba32i) uniform readonly iimageBuffer records;
layout(set = 0, binding = 1, r32i) uniform writeonly iimageBuffer owners;

layout(push_constant) uniform Push { UvRasterPush p; };

void main() {
  int entry = p.first_entry + int(gl_WorkGroupID.z);
  ivec4 rect = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry);  // x0 y0 w h
  ivec4 list = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry + 1);  // first count
  ivec2 local_texel = ivec2(gl_GlobalInvocationID.xy);
  bool in_tile = local_texel.x < rect.z && local_texel.y < rect.w;
  ivec2 texel = rect.xy + local_texel;
  // The subgroup's texels (those in the tile), for its coarse test.
  ivec2 block_lo = subgroupMin(in_tile ? texel : ivec2(0x7fffffff));
  ivec2 block_hi = subgroupMax(in_tile ? texel : ivec2(-1));

  // The subgroup walks the list one item per lane at a time, each lane loading one and testing its box
  // against the subgroup's texels; then only the triangles whose box meets them are tried, in list
  // order, by every lane for its own texel. Every lane stays active until the walk ends (lanes outside
  // the tile have nothing to find), so the subgroup operations see them all.
  const uint all_samples = (1u << SAMPLES) - 1u;
  uint remaining = in_tile ? all_samples : 0u;
  int owner[SAMPLES];
  for (int q = 0; q < SAMPLES; ++q) owner[q] = KILN_RASTER_NO_OWNER;
  // A compute subgroup need not be full: step by the lanes that exist, each taking the item of its rank
  // (ranks grow with lane ids, so lane order below is list order).
  uvec4 lanes = subgroupBallot(true);
  int lane_count = int(subgroupBallotBitCount(lanes));
  int rank = int(subgroupBallotExclusiveBitCount(lanes));
  for (int first = 0; first < list.y; first += lane_count) {
    if (!subgroupAny(remaining != 0u)) break;
    int mine = first + rank;
    ivec4 item = ivec4(-1, 0, 0, 0);
    bool near = false;
    if (mine < list.y) {
      item = imageLoad(records, p.list_offset + list.x + mine);
      near = (item.y & 0xffff) <= block_hi.x && (item.y >> 16) <= block_hi.y && (item.z & 0xffff) >= block_lo.x &&
             (item.z >> 16) >= block_lo.y;
    }
    uvec4 near_lanes = subgroupBallot(near);
    for (int word = 0; word < 4; ++word) {
      for (uint bits = near_lanes[word]; bits != 0u; bits &= bits - 1u) {
        ivec4 near_item = subgroupShuffle(item, uint(32 * word + findLSB(bits)));
        int tri = near_item.x;
        // Inclusive texel bounds of the snapped triangle.
        if (remaining == 0u || texel.x < (near_item.y & 0xffff) || texel.y < (near_item.y >> 16) ||
            texel.x > (near_item.z & 0xffff) || texel.y > (near_item.z >> 16))
          continue;
        int setup = p.setup_offset + KILN_RASTER_SETUP_TEXELS * tri;
        InsideTest t = inside_test(unpack_setup(imageLoad(records, setup), imageLoad(records, setup + 1)));
        for (int q = 0; q < SAMPLES; ++q) {
          if ((remaining & (1u << q)) == 0u) continue;
          if (covers(t, sample_point(texel, q))) {
            owner[q] = tri;
            remaining &= ~(1u << q);
          }
        }
      }
    }
  }
  if (!in_tile) return;
  int index = SAMPLES * ((texel.y - p.band_y0) * p.width + texel.x);
  for (int q = 0; q < SAMPLES; ++q) imageStore(owners, index + q, ivec4(owner[q]));
}
