// noise: Perlin's improved noise (Perlin 2002, "Improving Noise", SIGGRAPH; his reference Java
// implementation's permutation table, fade 6t^5 - 15t^4 + 10t^3 and 12 gradient directions) and
// turbulence (docs/conventions.md, "Solid textures").
//
// Precision: a float coordinate near 1e7 has an ulp of 1, so its lattice cell and its fraction are
// gone before noise starts. The double-precision entry kiln_noise_d() splits the coordinate into the
// lattice cell (modulo 256, exactly) and the fraction in double; only the fraction, in [0, 1), goes on in
// float, where it keeps 2^-24. So noise at 1e7 from the origin is as exact as at the origin.
#ifndef KILN_NOISE_GLSL
#define KILN_NOISE_GLSL

// The permutation comes from the image buffer KILN_NOISE_TABLE, which the including shader declares
// (compute/solid_layout.h, "table input"), precomposed so that one cell costs 5 loads instead of
// Perlin's 14 (loads dominate on lavapipe; a constant array indexed at run time became a compare-and-
// select ladder that LLVM took minutes to compile):
//   texel KILN_NOISE_QUADS + 256 x + y = (AA + 256 AB, BA + 256 BB) - z of cell (x, y, z), i.e. p[p[x] + y],
//     p[p[x] + y + 1], p[p[x + 1] + y], p[p[x + 1] + y + 1] with p doubled to 512 entries as in Perlin's code,
//     each in 0..255, two to a channel (exact integers in float);
//   texel KILN_NOISE_PAIRS + i = G(p[i]) + 16 G(p[i + 1]) for i < 512: the gradient indices of z and z + 1.
// A load costs on lavapipe by the channels it gathers, so the table is packed: 6 channels a cell, not 12.
//     G(h) is the hash's low 4 bits (all that Perlin's grad() reads) with 12..15, which repeat gradients,
//     renamed to the indices below 12 that give the same sum: 12 (y + x) -> 0 (x + y), 13 (-y + z) -> 9,
//     14 (y - x) -> 1 (-x + y), 15 (-y - z) -> 11. Float addition is commutative, so the value is exactly
//     Perlin's, and grad() needs no test for 12 and 14.
ivec2 kiln_pair(int i) {
  int packed = int(imageLoad(KILN_NOISE_TABLE, KILN_NOISE_PAIRS + i).x);
  return ivec2(packed & 15, packed >> 4);
}

float kiln_fade(float t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

// The gradient index h (0..11, the table's G(hash)) picks one of Perlin's 12 gradient directions, as his
// grad() does.
float kiln_grad(int h, float x, float y, float z) {
  float u = h < 8 ? x : y;
  float v = h < 4 ? y : z;
  // The signs by flipping the sign bit (exactly the negation, without a compare and select).
  return uintBitsToFloat(floatBitsToUint(u) ^ (uint(h & 1) << 31)) + uintBitsToFloat(floatBitsToUint(v) ^ (uint(h & 2) << 30));
}

// Noise of the lattice cell c (each in 0..255) at fraction f (each in [0, 1)).
float kiln_noise_cell(ivec3 c, vec3 f) {
  vec3 w = vec3(kiln_fade(f.x), kiln_fade(f.y), kiln_fade(f.z));
  ivec2 quad = ivec2(imageLoad(KILN_NOISE_TABLE, KILN_NOISE_QUADS + 256 * c.x + c.y).xy);
  ivec4 h = ivec4(quad.x & 255, quad.x >> 8, quad.y & 255, quad.y >> 8) + c.z;  // AA AB BA BB
  ivec2 aa = kiln_pair(h.x), ab = kiln_pair(h.y), ba = kiln_pair(h.z), bb = kiln_pair(h.w);
  float x = f.x, y = f.y, z = f.z;
  return mix(mix(mix(kiln_grad(int(aa.x), x, y, z), kiln_grad(int(ba.x), x - 1.0, y, z), w.x),
                 mix(kiln_grad(int(ab.x), x, y - 1.0, z), kiln_grad(int(bb.x), x - 1.0, y - 1.0, z), w.x), w.y),
             mix(mix(kiln_grad(int(aa.y), x, y, z - 1.0), kiln_grad(int(ba.y), x - 1.0, y, z - 1.0), w.x),
                 mix(kiln_grad(int(ab.y), x, y - 1.0, z - 1.0), kiln_grad(int(bb.y), x - 1.0, y - 1.0, z - 1.0), w.x),
                 w.y),
             w.z);
}

// Noise along a lattice column (cells (x, y, *)): grad(h, x, y, z) = xy + gz z with gz in {-1, 0, 1}, and
// the x and y interpolation is linear, so a z-layer of a cell reduces to A + z G, A and G the bilinear
// blends of the corners' xy parts and z coefficients. One quad load a column; four pair loads and the
// x-y work a cell; per point only z's fade and one blend (kiln_builtin_column in solid_pattern.glsl).
struct KilnColumn {
  ivec4 hashes;  // AA AB BA BB of the column (x, y)
  vec2 f, w;     // the point's x and y fractions and their fades
};

KilnColumn kiln_column(ivec2 c, vec2 f) {
  KilnColumn column;
  ivec2 quad = ivec2(imageLoad(KILN_NOISE_TABLE, KILN_NOISE_QUADS + 256 * c.x + c.y).xy);
  column.hashes = ivec4(quad.x & 255, quad.x >> 8, quad.y & 255, quad.y >> 8);
  column.f = f;
  column.w = vec2(kiln_fade(f.x), kiln_fade(f.y));
  return column;
}

// grad(h, x, y, z) of kiln_grad() as (its x-y part, its z coefficient).
vec2 kiln_grad_xy(int h, float x, float y) {
  float u = h < 8 ? x : y;
  float su = uintBitsToFloat(floatBitsToUint(u) ^ (uint(h & 1) << 31));
  float sign_v = (h & 2) != 0 ? -1.0 : 1.0;
  return h < 4 ? vec2(su + sign_v * y, 0.0) : vec2(su, sign_v);
}

// One z-layer of the column's cell: (A, G) blended from the corners' gradient indices (AA AB BA BB).
vec2 kiln_column_layer(KilnColumn column, ivec4 g) {
  float x = column.f.x, y = column.f.y;
  vec2 w = column.w;
  return mix(mix(kiln_grad_xy(g.x, x, y), kiln_grad_xy(g.z, x - 1.0, y), w.x),
             mix(kiln_grad_xy(g.y, x, y - 1.0), kiln_grad_xy(g.w, x - 1.0, y - 1.0), w.x), w.y);
}

// The z-layers cz and cz + 1 of the column's cell cz: (A0, G0, A1, G1); noise = mix(A0 + z G0, A1 + (z - 1) G1,
// fade(z)) for the fraction z. The pair texels at h + cz hold both layers' gradient indices.
vec4 kiln_column_layers(KilnColumn column, int cz) {
  ivec4 h = column.hashes + cz;
  ivec2 aa = kiln_pair(h.x), ab = kiln_pair(h.y), ba = kiln_pair(h.z), bb = kiln_pair(h.w);
  return vec4(kiln_column_layer(column, ivec4(aa.x, ab.x, ba.x, bb.x)), kiln_column_layer(column, ivec4(aa.y, ab.y, ba.y, bb.y)));
}

// The lattice split of x in double: floor(x) modulo 256 (exact: a power of two), and the fraction
// x - floor(x), in [0, 1), rounded to float.
int kiln_lattice(double x, out float fraction) {
  double fl = floor(x);
  fraction = float(x - fl);
  return int(fl - 256.0LF * floor(fl * (1.0LF / 256.0LF)));
}
ivec2 kiln_lattice(dvec2 x, out vec2 fraction) {
  dvec2 fl = floor(x);
  fraction = vec2(x - fl);
  return ivec2(fl - 256.0LF * floor(fl * (1.0LF / 256.0LF)));
}
ivec3 kiln_lattice(dvec3 x, out vec3 fraction) {
  dvec3 fl = floor(x);
  fraction = vec3(x - fl);
  return ivec3(fl - 256.0LF * floor(fl * (1.0LF / 256.0LF)));
}

// noise(q) with the lattice split in double: exact cell modulo 256 for |q| < 2^53.
float kiln_noise_d(dvec3 q) {
  vec3 fraction;
  ivec3 cell = kiln_lattice(q, fraction);
  return kiln_noise_cell(cell, fraction);
}

// noise(p) of a float point, for user patterns: exact only as far as p itself is.
float noise(vec3 p) {
  vec3 fl = floor(p);
  return kiln_noise_cell(ivec3(fl - 256.0 * floor(fl * (1.0 / 256.0))), p - fl);
}

#endif
