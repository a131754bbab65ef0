// solid_user_api_impl: the definitions of solid_user_api.glsl's prototypes (noise() is noise.glsl's).
#ifndef KILN_SOLID_USER_API_IMPL_GLSL
#define KILN_SOLID_USER_API_IMPL_GLSL

float kiln_frequency() { return float(kiln_frequency_d()); }
float kiln_noise_frequency() { return float(kiln_noise_frequency_d()); }
float kiln_amplitude() { return float(kiln_amplitude_d()); }
vec3 kiln_phase() { return vec3(kiln_phase_d()); }
int kiln_octave_count() { return kiln_octaves; }

// sum_{i=1..octaves} 2^-i noise(2^i g p + phi)
float turbulence(vec3 p) {
  float sum = 0.0, scale = kiln_noise_frequency(), weight = 1.0;
  vec3 phase = kiln_phase();
  for (int i = 1; i <= kiln_octaves; ++i) {
    scale *= 2.0;
    weight *= 0.5;
    float n = noise(scale * p + phase);
    sum += weight * (kiln_abs != 0 ? abs(n) : n);
  }
  return sum;
}

#endif
