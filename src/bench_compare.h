// bench_compare: the judgements `kiln bench` makes over its rows (docs/benchmarks.md): whether kiln's
// Pareto front dominates another tool's on each time-vs-error plane, and, with `--compare OLD.json`,
// which configurations got slower (beyond the noise measured) or less accurate than a former run.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "kiln/kiln.h"

namespace kiln {

// One plane (rows with the same BenchRow::plane): does every point of `other` have a kiln point both
// faster (fewer whole-process seconds) and more accurate (lower mean and lower p99 angle)?
struct ParetoVerdict {
  std::string plane;
  std::string other;          // the other tool ("blender")
  int other_points = 0;
  int dominated = 0;          // of other_points, how many a kiln point beats in time and error
  bool kiln_dominates = false;
  std::string detail;         // per point of the other tool: its config and the kiln config that beats it
};
std::vector<ParetoVerdict> pareto_verdicts(const std::vector<BenchRow>& rows);

// One configuration present in both runs (matched on name, config and tool).
struct BenchChange {
  std::string name, config, tool;
  double old_seconds = 0, new_seconds = 0;
  double noise = 0;            // the relative slow-down taken as noise for this row
  double old_mean = 0, new_mean = 0, old_p99 = 0, new_p99 = 0;
  bool slower = false;
  bool less_accurate = false;
};
struct BenchComparison {
  std::vector<BenchChange> changes;  // every matched row, in the new run's order
  int unmatched_new = 0, unmatched_old = 0;
  int regressions() const;
};
// Noise: a row timed more than once carries its relative spread (max - min) / min; the threshold is twice
// the larger spread of the two runs, and never below kMinNoise. Error: worse by more than 1 % (and by
// more than 1e-6 degrees) in mean or p99.
inline constexpr double kMinNoise = 0.10;
BenchComparison compare_bench(const std::filesystem::path& old_json, const std::vector<BenchRow>& rows);
// The same, from rows already read (tests).
BenchComparison compare_bench_rows(const std::vector<BenchRow>& old_rows, const std::vector<BenchRow>& rows);

// Rows as `kiln bench` writes them into bench.json, and back.
std::vector<BenchRow> read_bench_rows(const std::filesystem::path& json_path);

}  // namespace kiln
