// solid_pattern: the built-in solid patterns and the colour table (docs/conventions.md, "Solid
// textures"), evaluated at a double-precision point. Include after solid_params.glsl and noise.glsl.
// The pattern and its parameters are specialization constants: the driver compiles one pattern.
#ifndef KILN_SOLID_PATTERN_GLSL
#define KILN_SOLID_PATTERN_GLSL

// Octave i of turbulence (1-based, scale 2^i; the split of kiln_turbulence_d): noise or |noise|.
float kiln_turbulence_octave(int i, float scale, ivec3 s_cell, ivec3 phase_cell, vec3 r, vec3 rho) {
  vec3 t = scale * r + rho;
  vec3 t_floor = floor(t);
  ivec3 c = ((s_cell << i) + phase_cell + ivec3(t_floor)) & 255;
  float n = kiln_noise_cell(c, t - t_floor);
  return kiln_abs != 0 ? abs(n) : n;
}

// turbulence(p) = sum_{i=1..octaves} 2^-i noise(2^i g p + phi); |noise| with --abs.
// The double work is done once, not per octave: g p = S + r and phi = Phi + rho with S, Phi integers
// (taken modulo 256, the noise's period) and r, rho in [0, 1); then octave i's coordinate is
// 2^i S + Phi + (2^i r + rho), whose first two terms are integers (exact in int arithmetic modulo 256)
// and whose last is small enough for float: its rounding, 2^(i - 24), is weighted by 2^-i.
// The octave loop is unrolled where the host says so (KILN_SOLID_SPEC_UNROLL_OCTAVES: octaves x samples
// small enough, src/solid.h solid_unrolls_octaves): each octave's table loads depend only on the point,
// so the core can start the next octave's loads while this one's arithmetic runs, where in a loop an
// octave's ~500 instructions keep them out of the reach of out-of-order execution (docs/benchmarks.md,
// "Octaves unrolled"). The same operations either way.
layout(constant_id = KILN_SOLID_SPEC_UNROLL_OCTAVES) const int kiln_unroll_octaves = 0;

float kiln_turbulence_d(dvec3 p, double g) {
  vec3 r, rho;
  ivec3 s_cell = kiln_lattice(g * p, r), phase_cell = kiln_phase_lattice(rho);
  float sum = 0.0, scale = 1.0, weight = 1.0;
  if (kiln_unroll_octaves != 0) {
    [[unroll]] for (int i = 1; i <= kiln_octaves; ++i) {
      scale *= 2.0;
      weight *= 0.5;
      sum += weight * kiln_turbulence_octave(i, scale, s_cell, phase_cell, r, rho);
    }
  } else {
    for (int i = 1; i <= kiln_octaves; ++i) {
      scale *= 2.0;
      weight *= 0.5;
      sum += weight * kiln_turbulence_octave(i, scale, s_cell, phase_cell, r, rho);
    }
  }
  return sum;
}

// x - 2 pi k for the nearest integer k, in double, so that sin() of a large argument keeps its phase.
float kiln_reduce_angle(double x) {
  const double two_pi = 6.283185307179586LF;
  return float(x - two_pi * floor(x * (1.0LF / two_pi) + 0.5LF));
}

// Parity of floor(x): 0 even, 1 odd (exact in double).
float kiln_parity(double x) {
  double k = floor(x);
  return float(k - 2.0LF * floor(k * 0.5LF));
}

// The built-in pattern's raw value at p (docs/conventions.md). A module built with KILN_ONLY_PATTERN
// (cmake: one per pattern, src/shaders.cpp solid_shader_code) holds that pattern's code alone: lavapipe
// translates a module's SPIR-V at every pipeline creation, cache or not, and the other patterns' code
// doubled it (docs/benchmarks.md, "A third session on the Zen 5 VM"). The host picks the module of the
// pattern it specializes kiln_pattern_id to.
#ifdef KILN_ONLY_PATTERN
#define KILN_HAS_PATTERN(id) (KILN_ONLY_PATTERN == (id))
#else
#define KILN_HAS_PATTERN(id) 1
#endif
float kiln_builtin_pattern(dvec3 p) {
  double f = kiln_frequency_d();
#if KILN_HAS_PATTERN(KILN_PATTERN_NOISE)
  if (kiln_pattern_id == KILN_PATTERN_NOISE) return kiln_noise_d(f * p + kiln_phase_d());
#endif
#if KILN_HAS_PATTERN(KILN_PATTERN_TURBULENCE)
  if (kiln_pattern_id == KILN_PATTERN_TURBULENCE) return kiln_turbulence_d(p, f);
#endif
#if KILN_HAS_PATTERN(KILN_PATTERN_MARBLE)
  if (kiln_pattern_id == KILN_PATTERN_MARBLE)
    return sin(kiln_reduce_angle(f * p.x) + float(kiln_amplitude_d()) * kiln_turbulence_d(p, kiln_noise_frequency_d()));
#endif
#if KILN_HAS_PATTERN(KILN_PATTERN_WOOD)
  if (kiln_pattern_id == KILN_PATTERN_WOOD) {
    double r = f * (p.x * p.x + p.y * p.y);
    float n = kiln_noise_d(kiln_noise_frequency_d() * p + kiln_phase_d());
    return fract(float(r - floor(r)) + float(kiln_amplitude_d()) * n);
  }
#endif
#if KILN_HAS_PATTERN(KILN_PATTERN_STRIPES)
  if (kiln_pattern_id == KILN_PATTERN_STRIPES) return kiln_parity(f * p.z);
#endif
#if KILN_HAS_PATTERN(KILN_PATTERN_RINGS)
  if (kiln_pattern_id == KILN_PATTERN_RINGS) return kiln_parity(f * sqrt(p.x * p.x + p.y * p.y));
#endif
#if KILN_HAS_PATTERN(KILN_PATTERN_RAMP)
  // KILN_PATTERN_RAMP: mod(f x, 1)
  double s = f * p.x;
  return float(s - floor(s));
#else
  return 0.0;  // not reached: the host specializes kiln_pattern_id to the module's pattern
#endif
}

#ifdef KILN_VOLUME_COLUMNS
// Turbulence (or marble) down a column of points (x, y, z_k) with the same x and y (the host asks for
// columns only when the volume's z step moves neither): the double split of kiln_turbulence_d, x and y
// once, z per point. Each octave's lattice column is the same for every point, so its quad load and
// x-y fades are done once; a cell's two z-layers (kiln_column_layers: four pair loads and the x-y
// blends) are what a point of the cell needs.
//
// On lavapipe both sides of an `if` run (masked), so "blend the layers anew only when the point
// enters another cell" costs the blend at every point and octave; a loop's trip count is what skips
// work. So the points go in blocks: the first point alone, then blocks of KILN_SOLID_COLUMN_BLOCK. An
// octave whose bit is set in kiln_block_octaves (by the host: it moves less than one cell over a
// block, 2^I g |step z| KILN_SOLID_COLUMN_BLOCK < 1) blends once a block, the layers of the cell of the
// block's last point; the points of the block lie in that cell or in the previous block's last point's
// (the cells, computed alike for every point, are monotonic along the column), so each picks one of
// the two. An octave whose bit is set in kiln_window_octaves instead (it moves at most one cell a point,
// 2^I g |step z| <= 1) blends at every point but loads once a block: the window words of the block's
// lowest cell c (kiln_window: the gradient indices of layers c .. c + KILN_SOLID_WINDOW_LAYERS - 1, for
// each of the column's four hashes) hold both layers of every cell the block's points reach (at most
// KILN_SOLID_COLUMN_BLOCK cells above c; the float rounding of a point's z shifts a cell boundary by far
// less than a cell). The other octaves blend and load at every point. The values are those of the
// blend at every point.
//
// The per-octave state lives in arrays that the unrolled octave loops index by constants. (Writing
// each octave out by a macro made the shader ~10x larger; lavapipe translates the whole SPIR-V at every
// pipeline creation, cache or not, which then took 0.1-0.4 s.)
void kiln_column_store(int slice, float value);  // the including shader's: the value of point `slice`

const int KILN_MAX_OCTAVES = 16;  // --octaves' range
layout(constant_id = KILN_SOLID_SPEC_BLOCK_OCTAVES) const uint kiln_block_octaves = 0u;
layout(constant_id = KILN_SOLID_SPEC_WINDOW_OCTAVES) const uint kiln_window_octaves = 0u;

// The window word of pair texel i: G(p[i + k]) in bits 4 k .. 4 k + 3, k < KILN_SOLID_WINDOW_LAYERS.
int kiln_window(int i) { return int(imageLoad(KILN_NOISE_TABLE, KILN_NOISE_PAIRS + i).y); }

// The built-in pattern (turbulence or marble: the host asks for no other) at the points
// (xy, base_z + (z_offset + k + 0.5) step_z) for k in [first, end), each handed to kiln_column_store(k).
// The same operations, in the same order, as kiln_turbulence_d and kiln_builtin_pattern, but for
// float rounding of the z fraction's path (docs/conventions.md, "Solid textures").
void kiln_builtin_column(dvec2 xy, double base_z, double step_z, int z_offset, int first, int end) {
  bool marble = kiln_pattern_id == KILN_PATTERN_MARBLE;
  double g = marble ? kiln_noise_frequency_d() : kiln_frequency_d();
  float angle = marble ? kiln_reduce_angle(kiln_frequency_d() * xy.x) : 0.0;
  vec2 r_xy;
  vec3 rho;
  ivec2 s_xy_cell = kiln_lattice(g * xy, r_xy);
  ivec3 phase_cell = kiln_phase_lattice(rho);
  KilnColumn column[KILN_MAX_OCTAVES];
  int current[KILN_MAX_OCTAVES];  // the z cell whose layers `layers` holds (-1: none yet)
  vec4 layers[KILN_MAX_OCTAVES], previous[KILN_MAX_OCTAVES];
  ivec4 windows[KILN_MAX_OCTAVES];  // window octaves: the block's window words at AA AB BA BB
  int window_base[KILN_MAX_OCTAVES];  //   and the z cell of their first layer
  float scale = 1.0;
  [[unroll]] for (int i = 1; i <= kiln_octaves; ++i) {
    scale *= 2.0;
    vec2 t_xy = scale * r_xy + rho.xy;
    vec2 t_xy_floor = floor(t_xy);
    ivec2 c_xy = ((s_xy_cell << i) + phase_cell.xy + ivec2(t_xy_floor)) & 255;
    column[i - 1] = kiln_column(c_xy, t_xy - t_xy_floor);
    current[i - 1] = -1;
    layers[i - 1] = previous[i - 1] = vec4(0.0);
  }
  for (int block = first; block < end; block = block == first ? first + 1 : block + KILN_SOLID_COLUMN_BLOCK) {
    int block_end = block == first ? first + 1 : min(block + KILN_SOLID_COLUMN_BLOCK, end);
    float r_last;
    int s_last = kiln_lattice(g * (base_z + (double(z_offset + block_end - 1) + 0.5LF) * step_z), r_last);
    // A window octave's cells over the block lie in [c, c + KILN_SOLID_COLUMN_BLOCK] for the lowest, c:
    // the first point's cell going up z, the last one's going down, computed by the same expressions as
    // each point's cell below (so the same value).
    float r_base = r_last;
    int s_base = s_last;
    if (kiln_window_octaves != 0u && step_z > 0.0LF)
      s_base = kiln_lattice(g * (base_z + (double(z_offset + block) + 0.5LF) * step_z), r_base);
    scale = 1.0;
    [[unroll]] for (int i = 1; i <= kiln_octaves; ++i) {
      scale *= 2.0;
      if ((kiln_block_octaves & (1u << (i - 1))) != 0u) {
        float t_z = scale * r_last + rho.z;
        int c_z = ((s_last << i) + phase_cell.z + int(floor(t_z))) & 255;
        previous[i - 1] = layers[i - 1];
        layers[i - 1] = kiln_column_layers(column[i - 1], c_z);
        current[i - 1] = c_z;
      } else if ((kiln_window_octaves & (1u << (i - 1))) != 0u) {
        float t_z = scale * r_base + rho.z;
        int c_z = ((s_base << i) + phase_cell.z + int(floor(t_z))) & 255;
        ivec4 h = column[i - 1].hashes + c_z;
        windows[i - 1] = ivec4(kiln_window(h.x), kiln_window(h.y), kiln_window(h.z), kiln_window(h.w));
        window_base[i - 1] = c_z;
      }
    }
    for (int slice = block; slice < block_end; ++slice) {
      float r_z;
      int s_z_cell = kiln_lattice(g * (base_z + (double(z_offset + slice) + 0.5LF) * step_z), r_z);
      float sum = 0.0, weight = 1.0;
      scale = 1.0;
      [[unroll]] for (int i = 1; i <= kiln_octaves; ++i) {
        scale *= 2.0;
        weight *= 0.5;
        float t_z = scale * r_z + rho.z;
        float t_z_floor = floor(t_z);
        int c_z = ((s_z_cell << i) + phase_cell.z + int(t_z_floor)) & 255;
        float f = t_z - t_z_floor;
        vec4 l;
        if ((kiln_block_octaves & (1u << (i - 1))) != 0u) {
          l = c_z == current[i - 1] ? layers[i - 1] : previous[i - 1];
        } else if ((kiln_window_octaves & (1u << (i - 1))) != 0u) {
          // Layers c_z and c_z + 1 are the window's k and k + 1, counted modulo 256 (the cells wrap;
          // lavapipe takes a shift count modulo 32, which would hide a missing modulo, a GPU need not).
          int k = 4 * ((c_z - window_base[i - 1]) & 255);
          ivec4 w = windows[i - 1];
          l = vec4(kiln_column_layer(column[i - 1], (w >> k) & 15), kiln_column_layer(column[i - 1], (w >> (k + 4)) & 15));
        } else {
          if (c_z != current[i - 1]) {
            layers[i - 1] = kiln_column_layers(column[i - 1], c_z);
            current[i - 1] = c_z;
          }
          l = layers[i - 1];
        }
        float n = mix(l.x + f * l.y, l.z + (f - 1.0) * l.w, kiln_fade(f));
        sum += weight * (kiln_abs != 0 ? abs(n) : n);
      }
      kiln_column_store(slice, marble ? sin(angle + float(kiln_amplitude_d()) * sum) : sum);
    }
  }
}
#endif

#endif
