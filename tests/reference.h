// CPU reference of the height-to-normal bake, written from docs/conventions.md alone, in double
// precision, sharing no code with the device path (STYLE.md 6), so that the two can disagree.
#pragma once

#include <vector>

#include "kiln/kiln.h"

namespace kiln::reference {

struct NormalOptions {
  double height_scale = 0.05;
  Filter filter = Filter::central;
  Wrap wrap = Wrap::repeat;
  NormalY normal_y = NormalY::up;
  Encoding encoding = Encoding::unorm;
  bool invert_height = false;
  int output_width = 0;   // 0: the height map's size
  int output_height = 0;
};

struct NormalTexel {
  double t[3];    // unit tangent-space normal
  double rgb[3];  // the values the file should hold
};

// Height texel (i, j) of the height map extended beyond its borders by the wrap mode.
double height_at(const HeightField& h, int i, int j, Wrap wrap, bool invert);

// (h_u, h_v): the filter's derivatives of height_scale * h per unit of u and v at integer texel
// position (i, j) of the extended height map.
void derivatives_at(const HeightField& h, int i, int j, const NormalOptions& o, double& hu, double& hv);

// Every output texel, row-major.
std::vector<NormalTexel> bake_normals(const HeightField& h, const NormalOptions& o);

// Encodes a unit tangent-space normal as the file stores it.
void encode(const double t[3], const NormalOptions& o, double rgb[3]);

// Angle between two vectors in degrees (any lengths).
double angle_degrees(const double a[3], const double b[3]);

// The engine's decode of stored rgb into a (not normalized) tangent-space normal.
void decode(const float rgb[3], const NormalOptions& o, double t[3]);

}  // namespace kiln::reference
