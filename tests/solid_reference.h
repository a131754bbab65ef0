// solid_reference: the tests' own CPU reference of the solid patterns, in double precision, written from
// docs/conventions.md ("Solid textures") alone: Perlin's improved noise (2002) with his reference
// permutation table, turbulence, marble, wood, stripes, rings, ramp, colour tables.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace kiln::test {

struct PatternParams {
  double f = 1.0, g = 1.0, A = 1.0;
  std::array<double, 3> phase = {0, 0, 0};
  int octaves = 6;
  bool abs = false;
};

double ref_noise(double x, double y, double z);
double ref_turbulence(const PatternParams& k, double x, double y, double z, double g);
// The pattern's raw value at p: "noise", "turbulence", "marble", "wood", "stripes", "rings", "ramp".
double ref_pattern(const std::string& name, const PatternParams& k, double x, double y, double z);
// Whether the pattern's values are in [-1, 1] (the colour table reads 0.5 (v + 1)).
bool ref_signed(const std::string& name, const PatternParams& k);

struct RefColor {
  double t;
  std::array<double, 4> rgba;
};
std::array<double, 4> ref_lookup(const std::vector<RefColor>& table, double t);

}  // namespace kiln::test
