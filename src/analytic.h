// analytic: built-in analytic height fields (docs/conventions.md, "Analytic heights"), for
// `--height analytic:NAME`. Each is defined for every (u, v), periodic with period 1 along both where it
// can be (all but `ramp`), so the texture's wrap agrees with it, and has exact first derivatives: the
// truth that bakes, tests and benchmarks measure their error against.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace kiln {

enum class AnalyticField { sines, sines_hf, bumps, ramp };

// h, dh/du and dh/dv (per unit of u and of v, v down as in glTF UVs), before --height-scale.
struct HeightSample {
  double h = 0, h_u = 0, h_v = 0;
};

// "sines", "sines-hf", "bumps", "ramp"; nullopt for any other name.
std::optional<AnalyticField> parse_analytic_field(std::string_view name);
std::string_view analytic_field_name(AnalyticField field);
std::span<const AnalyticField> analytic_fields();

HeightSample evaluate_analytic(AnalyticField field, double u, double v);

}  // namespace kiln
