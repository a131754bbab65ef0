// validators: CLI11 checks kiln's options share.
#pragma once

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <string>

namespace kiln::cli {

// A finite number. CLI::Range lets NaN through (every comparison with it is false), so a number option
// with a range takes this check too: `--time-limit nan` was no limit at all.
inline CLI::Validator finite_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0' || !std::isfinite(v)) return "must be finite, not '" + text + "'";
        return {};
      },
      "");
}

}  // namespace kiln::cli
