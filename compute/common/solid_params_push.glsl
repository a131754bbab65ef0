// solid_params_push: the pattern's parameters from the push constants (compute/solid_layout.h
// SolidParams), the definitions of solid_params.glsl's prototypes for the atlas pass and the volume. The
// including file declares its push block with a member `SolidParams kiln_params` first.
#ifndef KILN_SOLID_PARAMS_PUSH_GLSL
#define KILN_SOLID_PARAMS_PUSH_GLSL

// Whether the phase is zero (--phase's default): then the driver folds it away, as it did when the
// parameters were all specialization constants (pushed, turbulence's phase adds in six octaves cost 4 %
// more shader instructions than constants: docs/benchmarks.md, "Parameters pushed").
layout(constant_id = KILN_SOLID_SPEC_PHASE_ZERO) const int kiln_phase_zero = 0;
double kiln_frequency_d() { return kiln_params.frequency; }
double kiln_noise_frequency_d() { return kiln_params.noise_frequency; }
double kiln_amplitude_d() { return kiln_params.amplitude; }
dvec3 kiln_phase_d() {
  return kiln_phase_zero != 0 ? dvec3(0.0LF) : dvec3(kiln_params.phase_x, kiln_params.phase_y, kiln_params.phase_z);
}
// The phase's lattice split phi = Phi + rho (kiln_turbulence_d), the host's (solid_params in src/solid.cpp).
ivec3 kiln_phase_lattice(out vec3 rho) {
  if (kiln_phase_zero != 0) {
    rho = vec3(0.0);
    return ivec3(0);
  }
  rho = vec3(kiln_params.phase_fraction_x, kiln_params.phase_fraction_y, kiln_params.phase_fraction_z);
  return ivec3(kiln_params.phase_cell_x, kiln_params.phase_cell_y, kiln_params.phase_cell_z);
}

#endif
