// solid_user_api: what a user pattern (`float pattern(vec3 p)` or `vec4 pattern(vec3 p)`) may call
// besides GLSL's built-in functions: noise(p) (noise.glsl), turbulence(p) with the bake's octaves,
// noise frequency, phase and --abs, and the bake's parameters. All in float: a user pattern is exact
// only as far as its float argument is (docs/conventions.md, "User patterns"). Prototypes only: the
// definitions follow the user's code (solid_user_api_impl.glsl), after the noise table's binding.
#ifndef KILN_SOLID_USER_API_GLSL
#define KILN_SOLID_USER_API_GLSL

float noise(vec3 p);       // Perlin's improved noise, about [-1, 1]
float turbulence(vec3 p);  // sum_{i=1..octaves} 2^-i noise(2^i g p + phi) (|noise| with --abs)
float kiln_frequency();    // f (--frequency)
float kiln_noise_frequency();  // g
float kiln_amplitude();    // A
vec3 kiln_phase();         // phi
int kiln_octave_count();   // --octaves

#endif
