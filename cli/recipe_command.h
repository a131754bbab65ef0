// `kiln bake --recipe FILE`: many bakes in one process (src/kiln/recipe.h, docs/pipeline.md).
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "kiln/kiln.h"

struct RecipeCommand {
  std::filesystem::path recipe;
  int jobs = 1;
  bool keep_going = false;
  bool force = false;
  bool quiet = false;
  bool validate = false;
  std::string device;
  std::string report_path;  // "" none, "-" stdout
  std::filesystem::path depfile;
  std::function<bool()> keep_running;  // false once the user cancels (SIGINT, SIGTERM)
};

// Runs the recipe, prints progress (on a TTY), one line per failure and the summary table; returns the
// exit code: 0 when every bake succeeded, else `exit_code` of the first failure.
int run_recipe_command(const RecipeCommand& command, int (*exit_code)(kiln::ErrorCode));
