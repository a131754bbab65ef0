// `kiln bake --recipe FILE`: the recipe read and checked, every bake run on one device, progress on a
// TTY, the failures as `error:` lines, a summary table on stdout, the JSON report (docs/pipeline.md).
#include "recipe_command.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "kiln/recipe.h"

namespace {

// The worst angle figure of a bake's outputs, for the table: p99 of the file loss.
double worst_file_loss_p99(const kiln::BakeResult& r) {
  double worst = -1.0;
  for (const kiln::OutputReport& o : r.outputs)
    if (o.file_loss.count) worst = std::max(worst, o.file_loss.p99_deg);
  return worst;
}

double worst_discretization_mean(const kiln::BakeResult& r) {
  double worst = -1.0;
  for (const kiln::OutputReport& o : r.outputs)
    if (o.discretization) worst = std::max(worst, o.discretization->mean_deg);
  return worst;
}

}  // namespace

int run_recipe_command(const RecipeCommand& c, int (*exit_code)(kiln::ErrorCode)) {
  auto recipe = kiln::load_recipe(c.recipe);
  if (!recipe) {
    std::fprintf(stderr, "error: %s\n", recipe.error().describe().c_str());
    return exit_code(recipe.error().code);
  }
  kiln::RecipeOptions options;
  options.jobs = c.jobs;
  options.keep_going = c.keep_going;
  options.force = c.force;
  options.device = c.device;
  options.validate = c.validate;
  options.depfile = c.depfile;
  options.keep_running = c.keep_running;
  const bool tty = !c.quiet && isatty(STDERR_FILENO);
  std::size_t done = 0;
  const std::size_t total = recipe->bakes.size();
  auto result = kiln::run_recipe(*recipe, options, [&](const kiln::RecipeBakeOutcome& o) {
    ++done;
    const kiln::RecipeBake& b = recipe->bakes[o.index];
    if (tty) std::fprintf(stderr, "\r\033[K");
    if (o.status == kiln::RecipeBakeStatus::failed)
      std::fprintf(stderr, "error: %s:%d (bake '%s'): %s\n", c.recipe.c_str(), b.line, b.name.c_str(),
                   o.error.describe().c_str());
    if (tty) std::fprintf(stderr, "kiln: [%zu/%zu] %s %s", done, total, b.name.c_str(), std::string(kiln::to_string(o.status)).c_str());
    std::fflush(stderr);
  });
  if (tty) std::fprintf(stderr, "\r\033[K");
  if (!result) {
    std::fprintf(stderr, "error: %s\n", result.error().describe().c_str());
    return exit_code(result.error().code);
  }

  if (!c.quiet && c.report_path != "-") {
    std::printf("%-24s %-10s %8s %12s %14s  %s\n", "bake", "status", "seconds", "loss p99 deg", "discr mean deg",
                "outputs");
    std::size_t counts[4] = {0, 0, 0, 0};
    for (const kiln::RecipeBakeOutcome& o : result->bakes) {
      ++counts[int(o.status)];
      const kiln::RecipeBake& b = recipe->bakes[o.index];
      std::string outputs;
      if (o.status == kiln::RecipeBakeStatus::baked) {
        for (const kiln::OutputReport& out : o.result.outputs) outputs += (outputs.empty() ? "" : " ") + out.path;
      } else if (o.status == kiln::RecipeBakeStatus::failed) {
        outputs = o.error.describe();
      }
      const double loss = worst_file_loss_p99(o.result), discr = worst_discretization_mean(o.result);
      char loss_text[32] = "-", discr_text[32] = "-";
      if (o.status == kiln::RecipeBakeStatus::baked && loss >= 0) std::snprintf(loss_text, sizeof loss_text, "%.4f", loss);
      if (o.status == kiln::RecipeBakeStatus::baked && discr >= 0) std::snprintf(discr_text, sizeof discr_text, "%.4f", discr);
      std::printf("%-24s %-10s %8.3f %12s %14s  %s\n", b.name.c_str(), std::string(kiln::to_string(o.status)).c_str(),
                  o.seconds, loss_text, discr_text, outputs.c_str());
    }
    if (counts[int(kiln::RecipeBakeStatus::baked)] == 0 && counts[int(kiln::RecipeBakeStatus::failed)] == 0 &&
        counts[int(kiln::RecipeBakeStatus::not_run)] == 0)
      std::printf("kiln: nothing to do: all %zu bakes are up to date (%.3f s)\n", total, result->seconds);
    else
      std::printf("kiln: %zu bakes: %zu baked, %zu up to date, %zu failed, %zu not run in %.2f s%s%s (device set-up "
                  "%.3f s, %zu pipelines compiled in %.3f s)\n",
                  total, counts[0], counts[1], counts[2], counts[3], result->seconds,
                  result->device.empty() ? "" : " on ", result->device.c_str(), result->device_seconds,
                  result->pipelines_compiled, result->pipeline_seconds);
  }
  const std::string json = kiln::recipe_report_json(*recipe, *result);
  if (c.report_path == "-") {
    std::printf("%s", json.c_str());
  } else if (!c.report_path.empty()) {
    auto written = kiln::write_file_atomically(c.report_path, json);
    if (!written) {
      std::fprintf(stderr, "error: %s\n", written.error().describe().c_str());
      return exit_code(written.error().code);
    }
  }
  // Cancelled: a bake stopped (failed, kind cancelled) or never started; a signal after the last bake
  // finished cancels nothing.
  bool cancelled = false;
  for (const kiln::RecipeBakeOutcome& o : result->bakes)
    cancelled = cancelled || o.status == kiln::RecipeBakeStatus::not_run ||
                (o.status == kiln::RecipeBakeStatus::failed && o.error.code == kiln::ErrorCode::cancelled);
  if (cancelled && c.keep_running && !c.keep_running()) {
    std::fprintf(stderr, "error: cancelled; the bakes that finished wrote their files, the others nothing\n");
    return exit_code(kiln::ErrorCode::cancelled);
  }
  for (const kiln::RecipeBakeOutcome& o : result->bakes)
    if (o.status == kiln::RecipeBakeStatus::failed) return exit_code(o.error.code);
  return 0;
}
