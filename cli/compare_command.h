// kiln compare: the command-line front end of src/compare.h (docs/cli.md, "kiln compare").
#pragma once

#include <CLI/CLI.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "compare.h"

namespace kiln::cli {

class CompareCommand {
 public:
  // Adds the `compare` subcommand and its options to `app`.
  explicit CompareCommand(CLI::App& app);
  bool selected() const { return app_->parsed(); }
  // Runs the comparison; returns the exit code (0 match, 1 warning, 2 failure, 3 different sizes,
  // 4 could not read; 2 for a bad option, 5 when the difference picture or report cannot be written).
  int run();

 private:
  CLI::App* app_ = nullptr;
  CompareRequest request_;
  bool angle_ = false;
  bool quiet_ = false;
  std::string report_path_;
  std::string encoding_text_, normal_y_text_;
};

}  // namespace kiln::cli
