// solid_params: the pattern and its parameters, specialization constants (compute/solid_layout.h), and
// their doubles. Declares no binding: it precedes a user pattern too.
#ifndef KILN_SOLID_PARAMS_GLSL
#define KILN_SOLID_PARAMS_GLSL

layout(constant_id = KILN_SOLID_SPEC_PATTERN) const int kiln_pattern_id = KILN_PATTERN_NOISE;
layout(constant_id = KILN_SOLID_SPEC_OCTAVES) const int kiln_octaves = 6;
layout(constant_id = KILN_SOLID_SPEC_ABS) const int kiln_abs = 0;
layout(constant_id = KILN_SOLID_SPEC_COLORS) const int kiln_colors = 0;
layout(constant_id = KILN_SOLID_SPEC_SIGNED) const int kiln_signed = 0;
layout(constant_id = KILN_SOLID_SPEC_RGBA) const int kiln_rgba = 0;
layout(constant_id = 20) const uint kiln_f_lo = 0u;
layout(constant_id = 21) const uint kiln_f_hi = 0x3ff00000u;
layout(constant_id = 22) const uint kiln_g_lo = 0u;
layout(constant_id = 23) const uint kiln_g_hi = 0x3ff00000u;
layout(constant_id = 24) const uint kiln_a_lo = 0u;
layout(constant_id = 25) const uint kiln_a_hi = 0x3ff00000u;
layout(constant_id = 26) const uint kiln_phx_lo = 0u;
layout(constant_id = 27) const uint kiln_phx_hi = 0u;
layout(constant_id = 28) const uint kiln_phy_lo = 0u;
layout(constant_id = 29) const uint kiln_phy_hi = 0u;
layout(constant_id = 30) const uint kiln_phz_lo = 0u;
layout(constant_id = 31) const uint kiln_phz_hi = 0u;

double kiln_frequency_d() { return packDouble2x32(uvec2(kiln_f_lo, kiln_f_hi)); }
double kiln_noise_frequency_d() { return packDouble2x32(uvec2(kiln_g_lo, kiln_g_hi)); }
double kiln_amplitude_d() { return packDouble2x32(uvec2(kiln_a_lo, kiln_a_hi)); }
dvec3 kiln_phase_d() {
  return dvec3(packDouble2x32(uvec2(kiln_phx_lo, kiln_phx_hi)), packDouble2x32(uvec2(kiln_phy_lo, kiln_phy_hi)),
               packDouble2x32(uvec2(kiln_phz_lo, kiln_phz_hi)));
}

#endif
