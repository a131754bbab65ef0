// The constants of the analytic height fields (docs/conventions.md, "Analytic heights"), shared by
// src/analytic.cpp and compute/common/analytic.glsl as X-macro lists: one truth for host and device.
#ifndef KILN_ANALYTIC_FIELDS_H
#define KILN_ANALYTIC_FIELDS_H

// Field ids (a specialization constant of the shading passes); KILN_ANALYTIC_NONE: a height map.
#define KILN_ANALYTIC_NONE 0
#define KILN_ANALYTIC_SINES 1
#define KILN_ANALYTIC_SINES_HF 2
#define KILN_ANALYTIC_BUMPS 3
#define KILN_ANALYTIC_RAMP 4

// h = 0.5 + sum amplitude sin(2 pi (f u + g v) + phase); f and g are integers (so the phase can be
// reduced exactly, in integers, on the device).
// X(amplitude, f, g, phase)
#define KILN_SINES_WAVES(X) X(0.20, 2, 1, 0.3) X(0.10, -3, 5, 1.1) X(0.05, 7, 3, 2.0)
#define KILN_SINES_HF_WAVES(X) X(0.20, 61, 37, 0.3) X(0.10, -113, 149, 1.1) X(0.05, 197, 53, 2.0)

// h = sum amplitude exp(-(du^2 + dv^2) / (2 sigma^2)), du, dv periodic differences to the centre.
// X(u, v, sigma, amplitude)
#define KILN_BUMPS(X) X(0.25, 0.30, 0.06, 0.8) X(0.70, 0.60, 0.09, 0.6) X(0.45, 0.80, 0.04, 1.0) X(0.85, 0.15, 0.05, 0.7)

#endif
