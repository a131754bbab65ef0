// The analytic height fields of docs/conventions.md ("Analytic heights") on the device: the exact
// derivatives (h_u, h_v) per unit of u and v at a sample point, before the height scale. Constants from
// analytic_fields.h, shared with src/analytic.cpp.
//
// A sample point's coordinates are exact rationals u = nu / du, v = nv / dv (integers from the texel
// index and the sample grid); the phase f u + g v of a wave is reduced modulo 1 in integers, so that a
// wave of 200 cycles loses nothing to float rounding of its argument.
#ifndef KILN_ANALYTIC_GLSL
#define KILN_ANALYTIC_GLSL

#include "analytic_fields.h"

const float KILN_TWO_PI = 6.28318530717958647692;

// fract(f * n / d) for integers, |f * n| < 2^31.
float exact_fract(int f, int n, int d) {
  int r = (f * n) % d;
  if (r < 0) r += d;
  return float(r) / float(d);
}

#define KILN_WAVE_TERM(a, f, g, phase)                                                      \
  {                                                                                         \
    float x = KILN_TWO_PI * fract(exact_fract(f, nu, du) + exact_fract(g, nv, dv)) + phase; \
    float c = a * KILN_TWO_PI * cos(x);                                                     \
    d += vec2(c * f, c * g);                                                                \
  }

#define KILN_BUMP_TERM(cu, cv, sigma, a)                              \
  {                                                                   \
    vec2 q = vec2(u - cu, v - cv);                                    \
    q -= floor(q + 0.5);                                              \
    float e = a * exp(-dot(q, q) / (2.0 * sigma * sigma));            \
    d -= e * q / (sigma * sigma);                                     \
  }

// (dh/du, dh/dv) of field `id` at u = nu / du, v = nv / dv.
vec2 analytic_derivatives(int id, int nu, int du, int nv, int dv) {
  vec2 d = vec2(0.0);
  if (id == KILN_ANALYTIC_SINES) {
    KILN_SINES_WAVES(KILN_WAVE_TERM)
  } else if (id == KILN_ANALYTIC_SINES_HF) {
    KILN_SINES_HF_WAVES(KILN_WAVE_TERM)
  } else if (id == KILN_ANALYTIC_BUMPS) {
    float u = float(nu) / float(du), v = float(nv) / float(dv);
    KILN_BUMPS(KILN_BUMP_TERM)
  } else if (id == KILN_ANALYTIC_RAMP) {
    d = vec2(1.0, 0.0);
  }
  return d;
}

#endif
