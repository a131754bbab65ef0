#version 460
// uv_raster: one invocation per texel of a raster tile finds, for each of its sample points, the first
// triangle of the tile's list that covers it, and writes the texel's frame: the mean world position,
// the normalized mean shading normal and tangent, and the covered fraction of its samples
// (docs/conventions.md, "UV rasterization and frames").
//
// Coverage is exact: corners and sample points are integers in 1/768 texel (KILN_RASTER_SUBPIXELS), and
// each edge function is an exact integer (int32 when the host found that it fits, otherwise 64-bit from
// imulExtended), so a sample on an edge shared by two triangles is decided by the same tie rule (the
// flags the host derived from the edge's direction: the top-left rule) in both, and is covered exactly
// once. Lists hold triangles in increasing index, and a sample keeps the first triangle that covers it:
// the lowest index wins.
//
// Two phases: the list walk only finds each sample's owner (a box test per triangle, shared by the
// subgroup, then edge signs for the few whose box holds the texel); then attributes are loaded and
// interpolated once per owner. On lavapipe a subgroup runs in lockstep and cost is per executed
// instruction and access (NOTES.md), so the walk tests gl_SubgroupSize boxes per step, one per lane,
// instead of every lane loading every box.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_shuffle : require

#include "layouts.h"

layout(local_size_x = KILN_RASTER_GROUP, local_size_y = KILN_RASTER_GROUP, local_size_z = 1) in;

layout(constant_id = KILN_SPEC_SAMPLES_PER_AXIS) const int S = 1;
const int SAMPLES = S * S;
// Sample a of an axis sits at (a + 0.5) / S texel: FIRST + a * STEP in 1/768 texel, exactly for S <= 4.
const int STEP = KILN_RASTER_SUBPIXELS / S;
const int FIRST = STEP / 2;

// The band's input: dispatch entries, triangle setup and packed tile lists through the integer view,
// triangle attributes through the float view of the same memory.
layout(set = 0, binding = 0, rgba32i) uniform readonly iimageBuffer records;
layout(set = 0, binding = 1, rgba32f) uniform readonly imageBuffer attributes;
// A storage buffer: at 4096^2 on lavapipe its vec4 stores took 0.45 s less than rgba32f texel-buffer
// stores (the frames are 48 bytes a texel; storing them is a third of the stage's cost). The input
// stays in texel buffers, whose loads measured faster than storage-buffer loads (NOTES.md too).
layout(set = 0, binding = 2, std430) writeonly buffer Frames { vec4 frames[]; };

layout(push_constant) uniform Push { UvRasterPush p; };

// Whether cross(to - from, point - from) > 0, or == 0 where `tie`. Every factor is a difference of
// coordinates in [-2^30, 2^30), so it fits int32, and the products fit int64.
bool edge_inside(ivec2 from, ivec2 to, ivec2 point, bool small, bool tie) {
  if (small) {
    int e = (to.x - from.x) * (point.y - from.y) - (to.y - from.y) * (point.x - from.x);
    return e > 0 || (e == 0 && tie);
  }
  int hi1, lo1, hi2, lo2;
  imulExtended(to.x - from.x, point.y - from.y, hi1, lo1);
  imulExtended(to.y - from.y, point.x - from.x, hi2, lo2);
  if (hi1 != hi2) return hi1 > hi2;
  return uint(lo1) > uint(lo2) || (lo1 == lo2 && tie);
}

// The same edge function as a float (for barycentrics), rounded once from its exact value.
float edge_value(ivec2 from, ivec2 to, ivec2 point, bool small) {
  if (small) return float((to.x - from.x) * (point.y - from.y) - (to.y - from.y) * (point.x - from.x));
  int hi1, lo1, hi2, lo2;
  imulExtended(to.x - from.x, point.y - from.y, hi1, lo1);
  imulExtended(to.y - from.y, point.x - from.x, hi2, lo2);
  uint borrow;
  uint lo = usubBorrow(uint(lo1), uint(lo2), borrow);
  int hi = hi1 - hi2 - int(borrow);
  if (hi >= 0) return float(uint(hi)) * 4294967296.0 + float(lo);
  // Convert the magnitude: hi * 2^32 + lo of a small negative value would cancel in float.
  uint nborrow;
  uint nlo = usubBorrow(0u, lo, nborrow);
  return -(float(uint(-hi) - nborrow) * 4294967296.0 + float(nlo));
}

// normalize(v), or `fallback` when v has (almost) no length: NaN never reaches the output.
vec3 normalize_or(vec3 v, vec3 fallback) {
  float l2 = dot(v, v);
  return l2 > 1e-24 ? v * inversesqrt(l2) : fallback;
}

ivec2 sample_point(ivec2 base, int q) { return base + ivec2(FIRST + (q % S) * STEP, FIRST + (q / S) * STEP); }

void main() {
  int entry = p.first_entry + int(gl_WorkGroupID.z);
  ivec4 rect = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry);  // x0 y0 w h
  ivec4 list = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry + 1);  // first count
  ivec2 local_texel = ivec2(gl_GlobalInvocationID.xy);
  bool in_tile = local_texel.x < rect.z && local_texel.y < rect.w;
  ivec2 texel = rect.xy + local_texel;
  ivec2 base = texel * KILN_RASTER_SUBPIXELS;
  // The subgroup's texels (those in the tile), for its coarse test.
  ivec2 block_lo = subgroupMin(in_tile ? texel : ivec2(0x7fffffff));
  ivec2 block_hi = subgroupMax(in_tile ? texel : ivec2(-1));

  // Phase 1: the owner of every sample. The subgroup walks the list one item per lane at a time,
  // each lane loading one and testing its box against the subgroup's texels; then only the triangles
  // whose box meets them are tried, in list order, by every lane for its own texel. Every lane stays
  // active until the walk ends (lanes outside the tile have nothing to find), so the subgroup
  // operations see them all.
  const uint all_samples = (1u << SAMPLES) - 1u;
  uint remaining = in_tile ? all_samples : 0u;
  int owner[SAMPLES];
  for (int q = 0; q < SAMPLES; ++q) owner[q] = -1;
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
        ivec4 c01 = imageLoad(records, setup);
        ivec4 c2f = imageLoad(records, setup + 1);
        ivec2 c0 = c01.xy, c1 = c01.zw, c2 = c2f.xy;
        int flags = c2f.z;
        bool small = (flags & KILN_RASTER_SMALL) != 0;
        bool tie0 = (flags & 1) != 0, tie1 = (flags & 2) != 0, tie2 = (flags & 4) != 0;
        if ((flags & KILN_RASTER_FLIPPED) != 0) {
          // A clockwise triangle: as (c0, c2, c1) its edges are the original ones reversed, with the
          // inside positive; edge 0 stays edge 0, edges 1 and 2 trade places (the tie bits are the
          // reversed edges').
          ivec2 t = c1;
          c1 = c2;
          c2 = t;
          bool u = tie1;
          tie1 = tie2;
          tie2 = u;
        }
        for (int q = 0; q < SAMPLES; ++q) {
          if ((remaining & (1u << q)) == 0u) continue;
          ivec2 point = sample_point(base, q);
          if (edge_inside(c1, c2, point, small, tie0) && edge_inside(c2, c0, point, small, tie1) &&
              edge_inside(c0, c1, point, small, tie2)) {
            owner[q] = tri;
            remaining &= ~(1u << q);
          }
        }
      }
    }
  }
  if (!in_tile) return;

  int index = KILN_FRAME_TEXELS * ((texel.y - p.band_y0) * p.width + texel.x);
  if (remaining == all_samples) {
    frames[index] = vec4(0.0);
    frames[index + 1] = vec4(0.0);
    frames[index + 2] = vec4(0.0);
    return;
  }

  // Phase 2: per covered sample, in sample order, the interpolated surface; a triangle's data is loaded
  // again only when the owner changes.
  vec3 position_sum = vec3(0.0), normal_sum = vec3(0.0), tangent_sum = vec3(0.0);
  vec3 first_normal = vec3(0.0), first_tangent = vec3(0.0);
  int covered = 0, negative_w = 0;
  int loaded = -1;
  ivec2 c0, c1, c2;
  bool small = true;
  float inverse_double_area = 0.0;
  vec3 P0, P1, P2, N0, N1, N2;
  vec4 T0, T1, T2;
  for (int q = 0; q < SAMPLES; ++q) {
    int tri = owner[q];
    if (tri < 0) continue;
    if (tri != loaded) {
      int setup = p.setup_offset + KILN_RASTER_SETUP_TEXELS * tri;
      ivec4 c01 = imageLoad(records, setup);
      ivec4 c2f = imageLoad(records, setup + 1);
      c0 = c01.xy, c1 = c01.zw, c2 = c2f.xy;
      small = (c2f.z & KILN_RASTER_SMALL) != 0;
      // 1 / 2A with the sign of the area, so that barycentrics inside are >= 0 either way round.
      inverse_double_area = intBitsToFloat(c2f.w);
      int a = p.attribute_offset + KILN_RASTER_ATTRIBUTE_TEXELS * tri;
      P0 = imageLoad(attributes, a).xyz, P1 = imageLoad(attributes, a + 1).xyz, P2 = imageLoad(attributes, a + 2).xyz;
      N0 = imageLoad(attributes, a + 3).xyz, N1 = imageLoad(attributes, a + 4).xyz,
      N2 = imageLoad(attributes, a + 5).xyz;
      T0 = imageLoad(attributes, a + 6), T1 = imageLoad(attributes, a + 7), T2 = imageLoad(attributes, a + 8);
      loaded = tri;
    }
    ivec2 point = sample_point(base, q);
    vec3 b = vec3(edge_value(c1, c2, point, small), edge_value(c2, c0, point, small), edge_value(c0, c1, point, small)) *
             inverse_double_area;
    // The corner with the largest barycentric (the lowest on ties) gives the fallbacks and, where the
    // corners' w disagree, the sample's w.
    int major = (b.x >= b.y && b.x >= b.z) ? 0 : (b.y >= b.z ? 1 : 2);
    vec3 major_normal = major == 0 ? N0 : (major == 1 ? N1 : N2);
    vec4 major_tangent = major == 0 ? T0 : (major == 1 ? T1 : T2);
    vec3 n = normalize_or(b.x * N0 + b.y * N1 + b.z * N2, major_normal);
    vec3 t = normalize_or(b.x * T0.xyz + b.y * T1.xyz + b.z * T2.xyz, major_tangent.xyz);
    if (covered == 0) {
      first_normal = n;
      first_tangent = t;
    }
    position_sum += b.x * P0 + b.y * P1 + b.z * P2;
    normal_sum += n;
    tangent_sum += t;
    negative_w += major_tangent.w < 0.0 ? 1 : 0;
    ++covered;
  }

  vec3 position = position_sum / float(covered);
  vec3 normal = normalize_or(normal_sum, first_normal);
  vec3 tangent = normalize_or(tangent_sum, first_tangent);
  float w = 2 * negative_w > covered ? -1.0 : 1.0;  // the majority of the samples; +1 on a tie
  float mask = float(covered) / float(SAMPLES);
  frames[index] = vec4(position, normal.x);
  frames[index + 1] = vec4(normal.yz, tangent.xy);
  frames[index + 2] = vec4(tangent.z, w, mask, 0.0);
}
