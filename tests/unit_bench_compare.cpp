// kiln bench's judgements (src/bench_compare.h): Pareto dominance per plane and --compare regressions.
#include <fstream>

#include <gtest/gtest.h>

#include "bench_compare.h"
#include "failure.h"
#include "test_support.h"

namespace kiln {
namespace {

BenchRow point(std::string tool, std::string config, double seconds, double mean, double p99,
               std::string plane = "plane A") {
  BenchRow r;
  r.name = "pareto: " + plane;
  r.plane = std::move(plane);
  r.tool = std::move(tool);
  r.config = std::move(config);
  r.seconds = seconds;
  r.error.mean_deg = mean;
  r.error.p99_deg = p99;
  r.error.max_deg = p99 * 2;
  r.error.count = 1000;
  return r;
}

TEST(ParetoVerdict, EveryBlenderPointBeatenInTimeMeanAndP99) {
  const std::vector<BenchRow> rows = {point("kiln", "central s1", 0.8, 0.20, 0.9),
                                      point("kiln", "central6 s1", 0.9, 0.001, 0.005),
                                      point("blender", "cycles s1", 4.0, 1.5, 9.0),
                                      point("blender", "cycles s16", 24.0, 1.2, 8.5)};
  const std::vector<ParetoVerdict> v = pareto_verdicts(rows);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].plane, "plane A");
  EXPECT_EQ(v[0].other, "blender");
  EXPECT_EQ(v[0].other_points, 2);
  EXPECT_EQ(v[0].dominated, 2);
  EXPECT_TRUE(v[0].kiln_dominates);
  // The fastest kiln point that beats each Blender point is named, with how much faster it is.
  EXPECT_NE(v[0].detail.find("cycles s1: beaten by central s1 (5.0x faster)"), std::string::npos) << v[0].detail;
  EXPECT_NE(v[0].detail.find("cycles s16: beaten by central s1 (30.0x faster)"), std::string::npos) << v[0].detail;
}

TEST(ParetoVerdict, FasterButLessAccurateDoesNotDominate) {
  // kiln faster everywhere, but its only point has a worse p99 than Blender's 16-sample point.
  const std::vector<BenchRow> rows = {point("kiln", "central s1", 0.8, 0.10, 2.0),
                                      point("blender", "cycles s1", 4.0, 1.5, 9.0),
                                      point("blender", "cycles s16", 24.0, 0.05, 1.0),
                                      point("blender", "other plane", 1.0, 0.01, 0.1, "plane B")};
  const std::vector<ParetoVerdict> v = pareto_verdicts(rows);
  ASSERT_EQ(v.size(), 2u);
  const ParetoVerdict& a = v[0].plane == "plane A" ? v[0] : v[1];
  const ParetoVerdict& b = v[0].plane == "plane A" ? v[1] : v[0];
  EXPECT_EQ(a.dominated, 1);
  EXPECT_FALSE(a.kiln_dominates);
  EXPECT_NE(a.detail.find("cycles s16: not beaten"), std::string::npos) << a.detail;
  // A plane with no kiln point at all: nothing beaten.
  EXPECT_EQ(b.other_points, 1);
  EXPECT_EQ(b.dominated, 0);
  EXPECT_FALSE(b.kiln_dominates);
}

TEST(ParetoVerdict, RowsOffAnyPlaneOrNotRunAreIgnored) {
  BenchRow off = point("blender", "x", 1.0, 1.0, 1.0);
  off.plane.clear();
  BenchRow failed = point("blender", "y", -1.0, 0.0, 0.0);
  EXPECT_TRUE(pareto_verdicts({off, failed}).empty());
}

TEST(BenchCompare, SlowerOnlyBeyondTheMeasuredNoise) {
  BenchRow before = point("kiln", "central s1", 1.00, 0.1, 0.5);
  BenchRow within = before, beyond = before;
  within.seconds = 1.09;  // +9 %: inside the 10 % floor
  beyond.seconds = 1.11;  // +11 %
  EXPECT_FALSE(compare_bench_rows({before}, {within}).changes.at(0).slower);
  EXPECT_TRUE(compare_bench_rows({before}, {beyond}).changes.at(0).slower);
  // A row that measured 20 % spread between its runs gets twice that as its noise.
  BenchRow noisy = before;
  noisy.spread = 0.20;
  noisy.runs = 2;
  BenchRow later = noisy;
  later.seconds = 1.35;
  const BenchComparison c = compare_bench_rows({noisy}, {later});
  EXPECT_DOUBLE_EQ(c.changes.at(0).noise, 0.40);
  EXPECT_FALSE(c.changes.at(0).slower);
  later.seconds = 1.45;
  EXPECT_TRUE(compare_bench_rows({noisy}, {later}).changes.at(0).slower);
}

TEST(BenchCompare, LessAccurateInMeanOrP99) {
  const BenchRow before = point("kiln", "central6 s4", 1.0, 0.0100, 0.0500);
  BenchRow same = before, mean_worse = before, p99_worse = before, better = before;
  same.error.mean_deg = 0.01005;  // +0.5 %: rounding between runs, not a regression
  mean_worse.error.mean_deg = 0.0102;
  p99_worse.error.p99_deg = 0.0600;
  better.error.mean_deg = 0.001;
  EXPECT_FALSE(compare_bench_rows({before}, {same}).changes.at(0).less_accurate);
  EXPECT_TRUE(compare_bench_rows({before}, {mean_worse}).changes.at(0).less_accurate);
  EXPECT_TRUE(compare_bench_rows({before}, {p99_worse}).changes.at(0).less_accurate);
  EXPECT_FALSE(compare_bench_rows({before}, {better}).changes.at(0).less_accurate);
  EXPECT_EQ(compare_bench_rows({before}, {mean_worse, p99_worse}).regressions(), 2);
}

TEST(BenchCompare, MatchesOnNameConfigAndTool) {
  const BenchRow kiln_row = point("kiln", "s1", 1.0, 0.1, 0.2);
  const BenchRow blender_row = point("blender", "s1", 5.0, 1.0, 2.0);
  BenchRow renamed = kiln_row;
  renamed.config = "s2";
  const BenchComparison c = compare_bench_rows({kiln_row, blender_row}, {blender_row, renamed});
  ASSERT_EQ(c.changes.size(), 1u);
  EXPECT_EQ(c.changes[0].tool, "blender");
  EXPECT_EQ(c.unmatched_new, 1);
  EXPECT_EQ(c.unmatched_old, 1);
}

TEST(BenchCompare, ReadsWhatBenchWritesAndRefusesOtherFiles) {
  const test::TempDir tmp;
  const std::filesystem::path& dir = tmp.path();
  const std::filesystem::path good = dir / "bench.json", bad = dir / "bad.json", wrong = dir / "wrong.json";
  std::ofstream(good) << R"({"machine": "m", "rows": [{"name": "pareto: p", "config": "central s1", "tool": "kiln",
    "plane": "p", "seconds": 0.5, "cpu_seconds": 0.7, "compute_seconds": 0.2, "runs": 2, "spread": 0.05,
    "mtexel_per_s": 1, "peak_rss_mib": 10, "error": {"mean_deg": 0.1, "p99_deg": 0.2, "max_deg": 0.3,
    "texels": 99}, "note": ""}]})";
  std::ofstream(bad) << "{not json";
  std::ofstream(wrong) << R"({"rows": [{"name": "x"}]})";
  const std::vector<BenchRow> rows = read_bench_rows(good);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].plane, "p");
  EXPECT_EQ(rows[0].runs, 2);
  EXPECT_DOUBLE_EQ(rows[0].spread, 0.05);
  EXPECT_DOUBLE_EQ(rows[0].cpu_seconds, 0.7);
  EXPECT_EQ(rows[0].error.count, 99u);
  try {
    read_bench_rows(bad);
    FAIL() << "a file that is not JSON was read";
  } catch (const Failure& f) {
    EXPECT_EQ(f.error().file, bad.string());
    EXPECT_NE(f.error().message.find("not a kiln bench result"), std::string::npos);
  }
  try {
    read_bench_rows(wrong);
    FAIL() << "a row without its fields was read";
  } catch (const Failure& f) {
    EXPECT_NE(f.error().message.find("not as kiln bench writes it"), std::string::npos);
  }
  EXPECT_THROW(read_bench_rows(dir / "missing.json"), Failure);
}

}  // namespace
}  // namespace kiln
