// solid_params_spec: the pattern's parameters as specialization constants (compute/solid_layout.h,
// KILN_SOLID_SPEC_FREQUENCY...), each double as its low and high word, for the volume shader, whose
// column plan is specialized on the frequency and the voxel steps anyway. Include after solid_params.glsl.
#ifndef KILN_SOLID_PARAMS_SPEC_GLSL
#define KILN_SOLID_PARAMS_SPEC_GLSL

layout(constant_id = KILN_SOLID_SPEC_FREQUENCY) const uint kiln_f_lo = 0u;
layout(constant_id = KILN_SOLID_SPEC_FREQUENCY + 1) const uint kiln_f_hi = 0x3ff00000u;
layout(constant_id = KILN_SOLID_SPEC_NOISE_FREQ) const uint kiln_g_lo = 0u;
layout(constant_id = KILN_SOLID_SPEC_NOISE_FREQ + 1) const uint kiln_g_hi = 0x3ff00000u;
layout(constant_id = KILN_SOLID_SPEC_AMPLITUDE) const uint kiln_a_lo = 0u;
layout(constant_id = KILN_SOLID_SPEC_AMPLITUDE + 1) const uint kiln_a_hi = 0x3ff00000u;
layout(constant_id = KILN_SOLID_SPEC_PHASE) const uint kiln_phx_lo = 0u;
layout(constant_id = KILN_SOLID_SPEC_PHASE + 1) const uint kiln_phx_hi = 0u;
layout(constant_id = KILN_SOLID_SPEC_PHASE + 2) const uint kiln_phy_lo = 0u;
layout(constant_id = KILN_SOLID_SPEC_PHASE + 3) const uint kiln_phy_hi = 0u;
layout(constant_id = KILN_SOLID_SPEC_PHASE + 4) const uint kiln_phz_lo = 0u;
layout(constant_id = KILN_SOLID_SPEC_PHASE + 5) const uint kiln_phz_hi = 0u;

double kiln_frequency_d() { return packDouble2x32(uvec2(kiln_f_lo, kiln_f_hi)); }
double kiln_noise_frequency_d() { return packDouble2x32(uvec2(kiln_g_lo, kiln_g_hi)); }
double kiln_amplitude_d() { return packDouble2x32(uvec2(kiln_a_lo, kiln_a_hi)); }
dvec3 kiln_phase_d() {
  return dvec3(packDouble2x32(uvec2(kiln_phx_lo, kiln_phx_hi)), packDouble2x32(uvec2(kiln_phy_lo, kiln_phy_hi)),
               packDouble2x32(uvec2(kiln_phz_lo, kiln_phz_hi)));
}

#endif
