// solid_params: the pattern, specialization constants (compute/solid_layout.h), and the prototypes of
// its parameters' doubles, which common/solid_params_push.glsl defines from the push constants of the
// atlas pass and of the volume.
// Declares no binding: it precedes a user pattern too.
#ifndef KILN_SOLID_PARAMS_GLSL
#define KILN_SOLID_PARAMS_GLSL

layout(constant_id = KILN_SOLID_SPEC_PATTERN) const int kiln_pattern_id = KILN_PATTERN_NOISE;
layout(constant_id = KILN_SOLID_SPEC_OCTAVES) const int kiln_octaves = 6;
layout(constant_id = KILN_SOLID_SPEC_ABS) const int kiln_abs = 0;
layout(constant_id = KILN_SOLID_SPEC_COLORS) const int kiln_colors = 0;
layout(constant_id = KILN_SOLID_SPEC_SIGNED) const int kiln_signed = 0;
layout(constant_id = KILN_SOLID_SPEC_RGBA) const int kiln_rgba = 0;
double kiln_frequency_d();        // f (--frequency)
double kiln_noise_frequency_d();  // g (--noise-frequency)
double kiln_amplitude_d();        // A (--amplitude)
dvec3 kiln_phase_d();             // phi (--phase)

#endif
