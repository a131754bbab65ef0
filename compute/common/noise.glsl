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

// The permutation, doubled to 512 entries as in Perlin's code (p[i + 256] = p[i]), is read from texels
// 0..511 (.x) of the image buffer KILN_NOISE_TABLE, which the including shader declares: a constant
// array indexed at run time became a compare-and-select ladder that LLVM took minutes to compile.
int kiln_p(int i) { return int(imageLoad(KILN_NOISE_TABLE, i).x); }

float kiln_fade(float t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

// The low 4 bits of the hash pick one of 12 gradient directions (16 with 4 repeated), as in Perlin's grad().
float kiln_grad(int hash, float x, float y, float z) {
  int h = hash & 15;
  float u = h < 8 ? x : y;
  float v = h < 4 ? y : ((h == 12 || h == 14) ? x : z);
  return ((h & 1) == 0 ? u : -u) + ((h & 2) == 0 ? v : -v);
}

// Noise of the lattice cell c (each in 0..255) at fraction f (each in [0, 1)).
float kiln_noise_cell(ivec3 c, vec3 f) {
  vec3 w = vec3(kiln_fade(f.x), kiln_fade(f.y), kiln_fade(f.z));
  int A = kiln_p(c.x) + c.y, AA = kiln_p(A) + c.z, AB = kiln_p(A + 1) + c.z;
  int B = kiln_p(c.x + 1) + c.y, BA = kiln_p(B) + c.z, BB = kiln_p(B + 1) + c.z;
  float x = f.x, y = f.y, z = f.z;
  return mix(mix(mix(kiln_grad(kiln_p(AA), x, y, z), kiln_grad(kiln_p(BA), x - 1.0, y, z), w.x),
                 mix(kiln_grad(kiln_p(AB), x, y - 1.0, z), kiln_grad(kiln_p(BB), x - 1.0, y - 1.0, z), w.x), w.y),
             mix(mix(kiln_grad(kiln_p(AA + 1), x, y, z - 1.0), kiln_grad(kiln_p(BA + 1), x - 1.0, y, z - 1.0), w.x),
                 mix(kiln_grad(kiln_p(AB + 1), x, y - 1.0, z - 1.0),
                     kiln_grad(kiln_p(BB + 1), x - 1.0, y - 1.0, z - 1.0), w.x),
                 w.y),
             w.z);
}

// noise(q) with the lattice split in double: exact cell modulo 256 for |q| < 2^53.
float kiln_noise_d(dvec3 q) {
  dvec3 fl = floor(q);
  dvec3 cell = fl - 256.0LF * floor(fl * (1.0LF / 256.0LF));  // exact: a power of two
  return kiln_noise_cell(ivec3(cell), vec3(q - fl));
}

// noise(p) of a float point, for user patterns: exact only as far as p itself is.
float noise(vec3 p) {
  vec3 fl = floor(p);
  return kiln_noise_cell(ivec3(fl - 256.0 * floor(fl * (1.0 / 256.0))), p - fl);
}

#endif
