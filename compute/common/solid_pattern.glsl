// solid_pattern: the built-in solid patterns and the colour table (docs/conventions.md, "Solid
// textures"), evaluated at a double-precision point. Include after solid_params.glsl and noise.glsl.
// The pattern and its parameters are specialization constants: the driver compiles one pattern.
#ifndef KILN_SOLID_PATTERN_GLSL
#define KILN_SOLID_PATTERN_GLSL

// turbulence(p) = sum_{i=1..octaves} 2^-i noise(2^i g p + phi); |noise| with --abs.
// The double work is done once, not per octave: g p = S + r and phi = Phi + rho with S, Phi integers
// (taken modulo 256, the noise's period) and r, rho in [0, 1); then octave i's coordinate is
// 2^i S + Phi + (2^i r + rho), whose first two terms are integers (exact in int arithmetic modulo 256)
// and whose last is small enough for float: its rounding, 2^(i - 24), is weighted by 2^-i.
float kiln_turbulence_d(dvec3 p, double g) {
  vec3 r, rho;
  ivec3 s_cell = kiln_lattice(g * p, r), phase_cell = kiln_lattice(kiln_phase_d(), rho);
  float sum = 0.0, scale = 1.0, weight = 1.0;
  for (int i = 1; i <= kiln_octaves; ++i) {
    scale *= 2.0;
    weight *= 0.5;
    vec3 t = scale * r + rho;
    vec3 t_floor = floor(t);
    ivec3 c = ((s_cell << i) + phase_cell + ivec3(t_floor)) & 255;
    float n = kiln_noise_cell(c, t - t_floor);
    sum += weight * (kiln_abs != 0 ? abs(n) : n);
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

// The built-in pattern's raw value at p (docs/conventions.md).
float kiln_builtin_pattern(dvec3 p) {
  double f = kiln_frequency_d();
  if (kiln_pattern_id == KILN_PATTERN_NOISE) return kiln_noise_d(f * p + kiln_phase_d());
  if (kiln_pattern_id == KILN_PATTERN_TURBULENCE) return kiln_turbulence_d(p, f);
  if (kiln_pattern_id == KILN_PATTERN_MARBLE)
    return sin(kiln_reduce_angle(f * p.x) + float(kiln_amplitude_d()) * kiln_turbulence_d(p, kiln_noise_frequency_d()));
  if (kiln_pattern_id == KILN_PATTERN_WOOD) {
    double r = f * (p.x * p.x + p.y * p.y);
    float n = kiln_noise_d(kiln_noise_frequency_d() * p + kiln_phase_d());
    return fract(float(r - floor(r)) + float(kiln_amplitude_d()) * n);
  }
  if (kiln_pattern_id == KILN_PATTERN_STRIPES) return kiln_parity(f * p.z);
  if (kiln_pattern_id == KILN_PATTERN_RINGS) return kiln_parity(f * sqrt(p.x * p.x + p.y * p.y));
  // KILN_PATTERN_RAMP: mod(f x, 1)
  double s = f * p.x;
  return float(s - floor(s));
}

#ifdef KILN_VOLUME_COLUMNS
// Turbulence down a column of points (x, y, z_k) with the same x and y (the host asks for columns only when
// the volume's z step moves neither): the double split of kiln_turbulence_d, x and y once, z per point.
// Each octave's lattice column is the same for every point, so its quad load and x-y fades are done once
// (kiln_turbulence_column_begin), and a cell's layers are blended anew only when a point enters another
// cell along z (at the finest octaves that is every point: docs/benchmarks.md, "Fresh files, faster
// reads, columns of voxels", has what further sharing was tried). The per-octave state
// lives in arrays that the unrolled octave loops index by constants (registers); the loop over points
// is not unrolled, which keeps the shader small (LLVM compiles it in well under a second).
const int KILN_MAX_OCTAVES = 16;  // --octaves' range
struct KilnColumnState {
  double g;
  ivec3 phase_cell;
  vec3 rho;
  KilnColumn column[KILN_MAX_OCTAVES];
  int current[KILN_MAX_OCTAVES];  // the z cell whose layers `layers` holds, -1: none yet
  vec4 layers[KILN_MAX_OCTAVES];
};

KilnColumnState kiln_turbulence_column_begin(dvec2 xy, double g) {
  KilnColumnState state;
  state.g = g;
  vec2 r_xy;
  ivec2 s_xy_cell = kiln_lattice(g * xy, r_xy);
  state.phase_cell = kiln_lattice(kiln_phase_d(), state.rho);
  float scale = 1.0;
  [[unroll]] for (int i = 1; i <= kiln_octaves; ++i) {
    scale *= 2.0;
    vec2 t_xy = scale * r_xy + state.rho.xy;
    vec2 t_xy_floor = floor(t_xy);
    ivec2 c_xy = ((s_xy_cell << i) + state.phase_cell.xy + ivec2(t_xy_floor)) & 255;
    state.column[i - 1] = kiln_column(c_xy, t_xy - t_xy_floor);
    state.current[i - 1] = -1;
    state.layers[i - 1] = vec4(0.0);
  }
  return state;
}

// turbulence at (x, y, z) of the column.
float kiln_turbulence_column_at(inout KilnColumnState state, double z) {
  float r_z;
  int s_z_cell = kiln_lattice(state.g * z, r_z);
  float sum = 0.0, scale = 1.0, weight = 1.0;
  [[unroll]] for (int i = 1; i <= kiln_octaves; ++i) {
    scale *= 2.0;
    weight *= 0.5;
    float t_z = scale * r_z + state.rho.z;
    float t_z_floor = floor(t_z);
    int c_z = ((s_z_cell << i) + state.phase_cell.z + int(t_z_floor)) & 255;
    float f = t_z - t_z_floor;
    if (c_z != state.current[i - 1]) {
      state.layers[i - 1] = kiln_column_layers(state.column[i - 1], c_z);
      state.current[i - 1] = c_z;
    }
    vec4 l = state.layers[i - 1];
    float n = mix(l.x + f * l.y, l.z + (f - 1.0) * l.w, kiln_fade(f));
    sum += weight * (kiln_abs != 0 ? abs(n) : n);
  }
  return sum;
}

// kiln_builtin_pattern down a column: turbulence and marble (the host asks for no other).
struct KilnPatternColumn {
  KilnColumnState turbulence;
  float angle;  // marble: f x reduced
};

KilnPatternColumn kiln_builtin_column_begin(dvec2 xy) {
  KilnPatternColumn c;
  bool marble = kiln_pattern_id == KILN_PATTERN_MARBLE;
  c.turbulence = kiln_turbulence_column_begin(xy, marble ? kiln_noise_frequency_d() : kiln_frequency_d());
  c.angle = marble ? kiln_reduce_angle(kiln_frequency_d() * xy.x) : 0.0;
  return c;
}

float kiln_builtin_column_at(inout KilnPatternColumn c, double z) {
  float t = kiln_turbulence_column_at(c.turbulence, z);
  return kiln_pattern_id == KILN_PATTERN_MARBLE ? sin(c.angle + float(kiln_amplitude_d()) * t) : t;
}
#endif

#endif
