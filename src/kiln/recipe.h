// kiln recipes: many bakes in one process on one Vulkan device (`kiln bake --recipe FILE.toml`,
// docs/pipeline.md). A recipe is TOML: `[defaults]` for every bake, `[group.NAME]` for the bakes that
// name the group, and one `[[bake]]` table per bake, with the option names of `kiln bake` (without the
// dashes) and paths relative to the recipe's folder.
#pragma once

#include <cstddef>
#include <expected>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

struct RecipeBake {
  std::string name;  // `name`, else the first output's file name
  int line = 0;      // of its [[bake]] header in the recipe
  BakeRequest request;
};

struct Recipe {
  std::filesystem::path file;
  std::vector<RecipeBake> bakes;
};

// Reads and checks a whole recipe before any work. Errors (ErrorCode::usage, or input when the file
// cannot be read) name the recipe, the line and the key: "assets.toml:12: filter: 'sobl' is not one of
// central, sobel, ...".
std::expected<Recipe, Error> load_recipe(const std::filesystem::path& file);

// Every option name a recipe accepts (the `kiln bake` options without their dashes).
const std::vector<std::string>& recipe_keys();

struct RecipeOptions {
  int jobs = 1;               // bakes in flight: loading and writing of one overlap the device work of another
  bool keep_going = false;    // after a failure, bake the rest (else stop starting new bakes)
  bool force = false;         // bake even when every output's record matches
  std::string device;         // as --device
  bool validate = false;
  std::filesystem::path depfile;  // one depfile for all the recipe's outputs; empty: none
  // Asked at every bake's progress reports and before each bake starts; false cancels: the running bakes
  // stop at their next report (failed, kind cancelled) and no other starts (not run). Unset: never.
  std::function<bool()> keep_running;
};

enum class RecipeBakeStatus { baked, up_to_date, failed, not_run };
std::string_view to_string(RecipeBakeStatus s);

struct RecipeBakeOutcome {
  std::size_t index = 0;  // into Recipe::bakes
  RecipeBakeStatus status = RecipeBakeStatus::not_run;
  BakeResult result;      // baked or up_to_date
  Error error;            // failed
  double seconds = 0.0;
};

struct RecipeResult {
  std::vector<RecipeBakeOutcome> bakes;  // in recipe order
  double seconds = 0.0;
  double device_seconds = 0.0;           // creating the one Vulkan device (0 when no bake needed it)
  std::string device;                    // its name ("" when none was created)
  std::size_t pipelines_compiled = 0;    // compute pipelines the driver created for all the bakes
  double pipeline_seconds = 0.0;         // host seconds the driver took to create them
  bool all_succeeded() const;
};

// Bakes every entry. `on_done` is called (one call at a time, from any thread) as each bake finishes.
// Fails only when the recipe-wide depfile cannot be written; each bake's failure is in its outcome.
std::expected<RecipeResult, Error> run_recipe(const Recipe& recipe, const RecipeOptions& options,
                                              const std::function<void(const RecipeBakeOutcome&)>& on_done = {});

// {"recipe", "status", "seconds", "device", "bakes": [{"name", "line", "status", "seconds", "error" |
// "report"}]} (docs/pipeline.md).
std::string recipe_report_json(const Recipe& recipe, const RecipeResult& result);

}  // namespace kiln
