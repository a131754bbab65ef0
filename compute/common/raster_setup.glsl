// raster_setup: the exact integer geometry of UV rasterization shared by the coverage pass and every
// shading pass (docs/conventions.md, "UV rasterization and frames"; layouts.h for the records): sample
// points in 1/768 texel, a triangle's setup record, exact edge tests with the top-left rule, and
// barycentrics from the exact edge functions, each rounded to float (edge_value). Include after layouts.h.
#ifndef KILN_RASTER_SETUP_GLSL
#define KILN_RASTER_SETUP_GLSL

layout(constant_id = KILN_SPEC_SAMPLES_PER_AXIS) const int S = 1;
// 1: every triangle of the bake is small (layouts.h, KILN_SPEC_ALL_SMALL): the 64-bit path is dropped.
layout(constant_id = KILN_SPEC_ALL_SMALL) const int ALL_SMALL = 0;
const int SAMPLES = S * S;
// Sample a of an axis sits at (a + 0.5) / S texel: FIRST + a * STEP in 1/768 texel, exactly for S <= 4.
const int STEP = KILN_RASTER_SUBPIXELS / S;
const int FIRST = STEP / 2;

// Sample q of texel `texel`, in 1/768 texel.
ivec2 sample_point(ivec2 texel, int q) {
  return texel * KILN_RASTER_SUBPIXELS + ivec2(FIRST + (q % S) * STEP, FIRST + (q / S) * STEP);
}

// A triangle's setup record (two rgba32i texels), unpacked.
struct RasterSetup {
  ivec2 c0, c1, c2;           // snapped corners, 1/768 texel, as the mesh has them
  int flags;                  // tie bits of edges 0..2, KILN_RASTER_FLIPPED, KILN_RASTER_SMALL
  bool small;                 // every edge function over the triangle's box fits int32
  float inverse_double_area;  // 1 / 2A, with the sign of the area
};

RasterSetup unpack_setup(ivec4 c01, ivec4 c2f) {
  RasterSetup s;
  s.c0 = c01.xy;
  s.c1 = c01.zw;
  s.c2 = c2f.xy;
  s.flags = c2f.z;
  s.small = (c2f.z & KILN_RASTER_SMALL) != 0;
  s.inverse_double_area = intBitsToFloat(c2f.w);
  return s;
}

// Whether cross(to - from, point - from) > 0, or == 0 where `tie`. Every factor is a difference of
// coordinates in [-2^30, 2^30), so it fits int32, and the products fit int64.
bool edge_inside(ivec2 from, ivec2 to, ivec2 point, bool small, bool tie) {
  if (ALL_SMALL != 0 || small) {
    int e = (to.x - from.x) * (point.y - from.y) - (to.y - from.y) * (point.x - from.x);
    return e > 0 || (e == 0 && tie);
  }
  int hi1, lo1, hi2, lo2;
  imulExtended(to.x - from.x, point.y - from.y, hi1, lo1);
  imulExtended(to.y - from.y, point.x - from.x, hi2, lo2);
  if (hi1 != hi2) return hi1 > hi2;
  return uint(lo1) > uint(lo2) || (lo1 == lo2 && tie);
}

// The corners and tie flags of `s` in the order that puts the inside on the positive side of every
// edge: a clockwise triangle as (c0, c2, c1), whose edges are the original ones reversed; edge 0 stays
// edge 0, edges 1 and 2 trade places (the tie bits are the reversed edges').
struct InsideTest {
  ivec2 c0, c1, c2;
  bool small, tie0, tie1, tie2;
};

InsideTest inside_test(RasterSetup s) {
  InsideTest t;
  bool flipped = (s.flags & KILN_RASTER_FLIPPED) != 0;
  t.c0 = s.c0;
  t.c1 = flipped ? s.c2 : s.c1;
  t.c2 = flipped ? s.c1 : s.c2;
  t.small = s.small;
  t.tie0 = (s.flags & 1) != 0;
  t.tie1 = (s.flags & (flipped ? 4 : 2)) != 0;
  t.tie2 = (s.flags & (flipped ? 2 : 4)) != 0;
  return t;
}

// Whether `point` is inside (every edge function > 0, or == 0 on an edge that includes its samples).
bool covers(InsideTest t, ivec2 point) {
  return edge_inside(t.c1, t.c2, point, t.small, t.tie0) && edge_inside(t.c2, t.c0, point, t.small, t.tie1) &&
         edge_inside(t.c0, t.c1, point, t.small, t.tie2);
}

// covers() for a small triangle (every edge function fits int32), also giving the three edge functions
// at `point` in the test's order (meaningful where it covers).
bool covers_small(InsideTest t, ivec2 point, out ivec3 e) {
  e = ivec3((t.c2.x - t.c1.x) * (point.y - t.c1.y) - (t.c2.y - t.c1.y) * (point.x - t.c1.x),
            (t.c0.x - t.c2.x) * (point.y - t.c2.y) - (t.c0.y - t.c2.y) * (point.x - t.c2.x),
            (t.c1.x - t.c0.x) * (point.y - t.c0.y) - (t.c1.y - t.c0.y) * (point.x - t.c0.x));
  return (e.x > 0 || (e.x == 0 && t.tie0)) && (e.y > 0 || (e.y == 0 && t.tie1)) && (e.z > 0 || (e.z == 0 && t.tie2));
}

// The same edge function as a float (for barycentrics): rounded once from its exact value where |E| < 2^32
// (every triangle below ~3600 texels of area), and beyond that from its high and low words in two
// roundings (within one float ulp of the exact value's rounding).
float edge_value(ivec2 from, ivec2 to, ivec2 point, bool small) {
  if (ALL_SMALL != 0 || small) return float((to.x - from.x) * (point.y - from.y) - (to.y - from.y) * (point.x - from.x));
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

// Barycentrics (b0, b1, b2) = E_k / 2A of `point` in the snapped triangle: >= 0 inside, either way round.
vec3 barycentrics(RasterSetup s, ivec2 point) {
  return vec3(edge_value(s.c1, s.c2, point, s.small), edge_value(s.c2, s.c0, point, s.small),
              edge_value(s.c0, s.c1, point, s.small)) *
         s.inverse_double_area;
}

#endif
