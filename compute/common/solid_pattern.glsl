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
  dvec3 s = g * p;
  dvec3 s_floor = floor(s);
  ivec3 s_cell = ivec3(s_floor - 256.0LF * floor(s_floor * (1.0LF / 256.0LF)));
  vec3 r = vec3(s - s_floor);
  dvec3 phase = kiln_phase_d();
  dvec3 phase_floor = floor(phase);
  ivec3 phase_cell = ivec3(phase_floor - 256.0LF * floor(phase_floor * (1.0LF / 256.0LF)));
  vec3 rho = vec3(phase - phase_floor);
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

#endif
