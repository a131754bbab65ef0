// analytic: the built-in height fields, in double precision (docs/conventions.md, "Analytic heights").
#include "analytic.h"

#include <array>
#include <cmath>
#include <numbers>

#include "analytic_fields.h"

namespace kiln {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// h = 0.5 + sum a sin(2 pi (f u + g v) + phase)
struct Wave {
  double amplitude, f, g, phase;
};
#define KILN_WAVE(a, f, g, phase) Wave{a, f, g, phase},
constexpr std::array kSines{KILN_SINES_WAVES(KILN_WAVE)};
constexpr std::array kSinesHf{KILN_SINES_HF_WAVES(KILN_WAVE)};
#undef KILN_WAVE

// h = sum a exp(-(du^2 + dv^2) / (2 sigma^2)), du and dv the periodic differences to the centre, in
// [-0.5, 0.5). The kink where the difference wraps is below exp(-0.125 / sigma^2) <= 2e-7.
struct Bump {
  double u, v, sigma, amplitude;
};
#define KILN_BUMP(u, v, sigma, a) Bump{u, v, sigma, a},
constexpr std::array kBumps{KILN_BUMPS(KILN_BUMP)};
#undef KILN_BUMP

constexpr std::array<AnalyticField, 4> kFields{AnalyticField::sines, AnalyticField::sines_hf, AnalyticField::bumps,
                                               AnalyticField::ramp};

template <std::size_t N>
HeightSample waves(const std::array<Wave, N>& list, double u, double v) {
  HeightSample s{0.5, 0.0, 0.0};
  for (const Wave& w : list) {
    // The phase of an integer frequency is reduced exactly enough: f u is at most a few hundred.
    const double x = kTwoPi * (w.f * u + w.g * v) + w.phase;
    const double c = w.amplitude * kTwoPi * std::cos(x);
    s.h += w.amplitude * std::sin(x);
    s.h_u += c * w.f;
    s.h_v += c * w.g;
  }
  return s;
}

double periodic_difference(double a, double b) {
  const double d = a - b;
  return d - std::floor(d + 0.5);
}

}  // namespace

std::optional<AnalyticField> parse_analytic_field(std::string_view name) {
  for (AnalyticField f : kFields)
    if (analytic_field_name(f) == name) return f;
  return std::nullopt;
}

std::string_view analytic_field_name(AnalyticField field) {
  switch (field) {
    case AnalyticField::sines: return "sines";
    case AnalyticField::sines_hf: return "sines-hf";
    case AnalyticField::bumps: return "bumps";
    case AnalyticField::ramp: return "ramp";
  }
  return "?";
}

std::span<const AnalyticField> analytic_fields() { return kFields; }

HeightSample evaluate_analytic(AnalyticField field, double u, double v) {
  switch (field) {
    case AnalyticField::sines: return waves(kSines, u, v);
    case AnalyticField::sines_hf: return waves(kSinesHf, u, v);
    case AnalyticField::bumps: {
      HeightSample s;
      for (const Bump& b : kBumps) {
        const double du = periodic_difference(u, b.u), dv = periodic_difference(v, b.v);
        const double e = b.amplitude * std::exp(-(du * du + dv * dv) / (2.0 * b.sigma * b.sigma));
        s.h += e;
        s.h_u -= e * du / (b.sigma * b.sigma);
        s.h_v -= e * dv / (b.sigma * b.sigma);
      }
      return s;
    }
    case AnalyticField::ramp: return {u, 1.0, 0.0};
  }
  return {};
}

}  // namespace kiln
