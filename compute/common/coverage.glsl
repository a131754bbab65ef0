// coverage: the owners of a texel's sample points, shared by the coverage pass (uv_raster.comp) and by a
// shading pass that finds them itself (KILN_SPEC_FUSED_COVERAGE, shading_pass.glsl). Include after
// raster_setup.glsl and after declaring `records` (the band's rgba32i input) and the UvRasterPush `p`.
//
// Each invocation walks its tile's list in order, each item holding the triangle's oriented corners and
// tie bits (two loads), until all its samples have owners: the first triangle that covers a sample owns
// it (lists hold triangles in increasing index: the lowest index wins).
#ifndef KILN_COVERAGE_GLSL
#define KILN_COVERAGE_GLSL

// owner[q]: the band-local triangle owning sample q of `texel` in tile entry `entry`, or
// KILN_RASTER_NO_OWNER. An invocation outside its tile (!inside) loads nothing but the list's header.
// With `want_edges` (every triangle small), edges[q] gets the owner's three edge functions at sample q in
// the order and sign of its own corners' barycentrics (E_k / 2A = edges[q][k] / |2A|, raster_setup.glsl):
// the walk computed them for its test, so a shading pass needs no setup for its barycentrics.
void tile_owners(int entry, ivec2 texel, bool inside, bool want_edges, out int owner[SAMPLES], out ivec3 edges[SAMPLES]) {
  ivec4 list = imageLoad(records, p.entry_offset + KILN_RASTER_ENTRY_TEXELS * entry + 1);  // first count
  const uint all_samples = (1u << SAMPLES) - 1u;
  uint remaining = inside ? all_samples : 0u;
  for (int q = 0; q < SAMPLES; ++q) owner[q] = KILN_RASTER_NO_OWNER;
  // The full tile's shortcut skips the tests whose edge functions `want_edges` keeps (its first triangle
  // then owns every sample after one turn of the walk: the same owners).
  if (!want_edges && list.z != 0 && inside) {  // the first triangle covers the whole tile (src/uv_raster.cpp, gather)
    int first = imageLoad(records, p.list_offset + KILN_RASTER_LIST_TEXELS * list.x + 1).w;
    for (int q = 0; q < SAMPLES; ++q) owner[q] = first;
    return;
  }
  for (int k = 0; k < list.y && remaining != 0u; ++k) {
    int item = p.list_offset + KILN_RASTER_LIST_TEXELS * (list.x + k);
    ivec4 c01 = imageLoad(records, item);
    ivec4 c2f = imageLoad(records, item + 1);
    InsideTest t;
    t.c0 = c01.xy;
    t.c1 = c01.zw;
    t.c2 = c2f.xy;
    t.small = (c2f.z & KILN_RASTER_SMALL) != 0;
    t.tie0 = (c2f.z & 1) != 0;
    t.tie1 = (c2f.z & 2) != 0;
    t.tie2 = (c2f.z & 4) != 0;
    bool flipped = (c2f.z & KILN_RASTER_FLIPPED) != 0;
    for (int q = 0; q < SAMPLES; ++q) {
      if ((remaining & (1u << q)) == 0u) continue;
      bool covered;
      if (want_edges) {
        // A clockwise triangle's test runs (c0, c2, c1): its edges 1 and 2 are the corners' 2 and 1,
        // negated, and so is its area: the quotients are the same.
        ivec3 e;
        covered = covers_small(t, sample_point(texel, q), e);
        if (covered) edges[q] = flipped ? e.xzy : e;
      } else {
        covered = covers(t, sample_point(texel, q));
      }
      if (covered) {
        owner[q] = c2f.w;
        remaining &= ~(1u << q);
      }
    }
  }
}

#endif
