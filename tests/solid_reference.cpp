// solid_reference: see solid_reference.h. Perlin's ImprovedNoise (2002) transcribed in double.
#include "solid_reference.h"

#include <cmath>

namespace kiln::test {
namespace {

const int kPermutation[256] = {151,160,137,91,90,15,131,13,201,95,96,53,194,233,7,225,140,36,103,30,69,142,8,99,37,240,21,10,23,190,6,148,247,120,234,75,0,26,197,62,94,252,219,203,117,35,11,32,57,177,33,88,237,149,56,87,174,20,125,136,171,168,68,175,74,165,71,134,139,48,27,166,77,146,158,231,83,111,229,122,60,211,133,230,220,105,92,41,55,46,245,40,244,102,143,54,65,25,63,161,1,216,80,73,209,76,132,187,208,89,18,169,200,196,135,130,116,188,159,86,164,100,109,198,173,186,3,64,52,217,226,250,124,123,5,202,38,147,118,126,255,82,85,212,207,206,59,227,47,16,58,17,182,189,28,42,223,183,170,213,119,248,152,2,44,154,163,70,221,153,101,155,167,43,172,9,129,22,39,253,19,98,108,110,79,113,224,232,178,185,112,104,218,246,97,228,251,34,242,193,238,210,144,12,191,179,162,241,81,51,145,235,249,14,239,107,49,192,214,31,181,199,106,157,184,84,204,176,115,121,50,45,127,4,150,254,138,236,205,93,222,114,67,29,24,72,243,141,128,195,78,66,215,61,156,180};

struct Table {
  int p[512];
  Table() {
    for (int i = 0; i < 256; ++i) p[i] = p[256 + i] = kPermutation[i];
  }
};
const Table table;

double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
double lerp(double t, double a, double b) { return a + t * (b - a); }
double grad(int hash, double x, double y, double z) {
  int h = hash & 15;
  double u = h < 8 ? x : y, v = h < 4 ? y : h == 12 || h == 14 ? x : z;
  return ((h & 1) == 0 ? u : -u) + ((h & 2) == 0 ? v : -v);
}
// floor(x) mod 256 for any double below 2^53 (std::fmod is exact).
int wrap(double fl) {
  double m = std::fmod(fl, 256.0);
  if (m < 0) m += 256.0;
  return int(m);
}

}  // namespace

double ref_noise(double x, double y, double z) {
  const int* p = table.p;
  double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  int X = wrap(fx), Y = wrap(fy), Z = wrap(fz);
  x -= fx, y -= fy, z -= fz;
  double u = fade(x), v = fade(y), w = fade(z);
  int A = p[X] + Y, AA = p[A] + Z, AB = p[A + 1] + Z, B = p[X + 1] + Y, BA = p[B] + Z, BB = p[B + 1] + Z;
  return lerp(w, lerp(v, lerp(u, grad(p[AA], x, y, z), grad(p[BA], x - 1, y, z)),
                      lerp(u, grad(p[AB], x, y - 1, z), grad(p[BB], x - 1, y - 1, z))),
              lerp(v, lerp(u, grad(p[AA + 1], x, y, z - 1), grad(p[BA + 1], x - 1, y, z - 1)),
                   lerp(u, grad(p[AB + 1], x, y - 1, z - 1), grad(p[BB + 1], x - 1, y - 1, z - 1))));
}

double ref_turbulence(const PatternParams& k, double x, double y, double z, double g) {
  double sum = 0;
  for (int i = 1; i <= k.octaves; ++i) {
    double s = std::ldexp(g, i);
    double n = ref_noise(s * x + k.phase[0], s * y + k.phase[1], s * z + k.phase[2]);
    sum += std::ldexp(k.abs ? std::fabs(n) : n, -i);
  }
  return sum;
}

double ref_pattern(const std::string& name, const PatternParams& k, double x, double y, double z) {
  auto odd = [](double v) { return std::fmod(std::fabs(std::floor(v)), 2.0) == 1.0 ? 1.0 : 0.0; };
  auto fract = [](double v) { return v - std::floor(v); };
  if (name == "noise") return ref_noise(k.f * x + k.phase[0], k.f * y + k.phase[1], k.f * z + k.phase[2]);
  if (name == "turbulence") return ref_turbulence(k, x, y, z, k.f);
  if (name == "marble") return std::sin(k.f * x + k.A * ref_turbulence(k, x, y, z, k.g));
  if (name == "wood")
    return fract(k.f * (x * x + y * y) + k.A * ref_noise(k.g * x + k.phase[0], k.g * y + k.phase[1], k.g * z + k.phase[2]));
  if (name == "stripes") return odd(k.f * z);
  if (name == "rings") return odd(k.f * std::sqrt(x * x + y * y));
  if (name == "ramp") return fract(k.f * x);
  return NAN;
}

bool ref_signed(const std::string& name, const PatternParams& k) {
  return name == "noise" || name == "marble" || (name == "turbulence" && !k.abs);
}

std::array<double, 4> ref_lookup(const std::vector<RefColor>& t, double v) {
  if (v <= t.front().t) return t.front().rgba;
  if (v >= t.back().t) return t.back().rgba;
  std::size_t k = 1;
  while (t[k].t < v) ++k;
  double w = (v - t[k - 1].t) / (t[k].t - t[k - 1].t);
  std::array<double, 4> out{};
  for (int c = 0; c < 4; ++c) out[c] = (1 - w) * t[k - 1].rgba[c] + w * t[k].rgba[c];
  return out;
}

}  // namespace kiln::test
