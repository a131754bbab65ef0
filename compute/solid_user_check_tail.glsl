// solid_user_check_tail: what follows a user pattern in the check compile (src/solid_user.cpp
// prove_user_pattern): the user API and the parameters as stubs, and a main() that calls pattern(), with
// no binding and no built-in variable, so that every variable and instruction of the module that is not
// a stub's is the user's own.
float noise(vec3 p) { return p.x; }
float turbulence(vec3 p) { return p.x; }
double kiln_frequency_d() { return 1.0lf; }
double kiln_noise_frequency_d() { return 1.0lf; }
double kiln_amplitude_d() { return 1.0lf; }
dvec3 kiln_phase_d() { return dvec3(0.0lf); }
float kiln_frequency() { return 1.0; }
float kiln_noise_frequency() { return 1.0; }
float kiln_amplitude() { return 1.0; }
vec3 kiln_phase() { return vec3(0.0); }
int kiln_octave_count() { return 1; }
vec4 kiln_user_value(float v) { return vec4(v); }
vec4 kiln_user_value(vec4 v) { return v; }
void main() { vec4 kiln_check_value = kiln_user_value(pattern(vec3(0.0))); }
