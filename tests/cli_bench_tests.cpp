// cli: `kiln bench` end to end on its cheapest section (--quick --only tangents): the files it writes,
// and --compare against a former run doctored to be faster and more accurate (a regression, exit 6),
// or slower and less accurate (none, exit 0), and a --compare file that is not a bench result (exit 3,
// before the suite runs). Times are never asserted, only what the judgement does with them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "test_support.h"

using namespace kiln::test;
namespace fs = std::filesystem;

namespace {

constexpr int kOk = 0, kInput = 3, kRegression = 6;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

CommandResult bench(const fs::path& out, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"bench", "--quick", "--only", "tangents", "--out", out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_kiln(args);
}

// bench.json with every row's seconds and error angles replaced.
fs::path doctored(const fs::path& json, const fs::path& out, double seconds, double angle) {
  std::ifstream in(json);
  nlohmann::json j = nlohmann::json::parse(in);
  for (nlohmann::json& r : j["rows"]) {
    r["seconds"] = seconds;
    r["error"]["mean_deg"] = angle;
    r["error"]["p99_deg"] = angle;
  }
  std::ofstream(out) << j.dump();
  return out;
}

TEST(CliBench, WritesItsResultsAndJudgesAgainstAFormerRun) {
  TempDir tmp;
  const CommandResult first = bench(tmp / "a");
  ASSERT_EQ(first.exit_code, kOk) << first.err;
  EXPECT_TRUE(contains(first.out, "tangents: MikkTSpace")) << first.out;
  ASSERT_TRUE(fs::exists(tmp / "a" / "bench.csv"));
  std::ifstream in(tmp / "a" / "bench.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["rows"].size(), 1u) << "--only tangents runs one section of one row";
  // The machine names the device and, where /proc/cpuinfo says, the CPU under it (lavapipe's speed).
  const std::string machine = j["machine"];
  EXPECT_TRUE(contains(machine, "CPU threads")) << machine;
  std::ifstream cpuinfo("/proc/cpuinfo");
  const std::string info((std::istreambuf_iterator<char>(cpuinfo)), std::istreambuf_iterator<char>());
  if (contains(info, "cpu family")) {
    EXPECT_TRUE(contains(machine, " (family ")) << machine;
  }
  const nlohmann::json& row = j["rows"][0];
  EXPECT_EQ(row["tool"], "kiln");
  EXPECT_GT(row["seconds"].get<double>(), 0.0);
  EXPECT_GT(row["error"]["texels"].get<std::uint64_t>(), 100'000u);  // corners measured
  EXPECT_LT(row["error"]["p99_deg"].get<double>(), 0.01);             // MikkTSpace against dP/du

  // A former run that was (impossibly) faster and exact: this run regressed in both ways.
  const fs::path fast = doctored(tmp / "a" / "bench.json", tmp / "fast.json", 1e-9, 0.0);
  const CommandResult worse = bench(tmp / "b", {"--compare", fast.string()});
  EXPECT_EQ(worse.exit_code, kRegression) << worse.out << worse.err;
  EXPECT_TRUE(contains(worse.out, "regression: tangents: MikkTSpace")) << worse.out;
  EXPECT_TRUE(contains(worse.out, "slower:")) << worse.out;
  EXPECT_TRUE(contains(worse.out, "less accurate:")) << worse.out;
  EXPECT_TRUE(contains(worse.out, "1 configurations matched, 1 slower or less accurate")) << worse.out;
  std::ifstream cin(tmp / "b" / "compare.json");
  const nlohmann::json c = nlohmann::json::parse(cin);
  EXPECT_EQ(c["regressions"], 1);
  EXPECT_TRUE(c["changes"][0]["slower"].get<bool>());
  EXPECT_TRUE(c["changes"][0]["less_accurate"].get<bool>());

  // A former run that was slower and less accurate: nothing regressed.
  const fs::path slow = doctored(tmp / "a" / "bench.json", tmp / "slow.json", 1e9, 90.0);
  const CommandResult better = bench(tmp / "c", {"--compare", slow.string()});
  EXPECT_EQ(better.exit_code, kOk) << better.out << better.err;
  EXPECT_FALSE(contains(better.out, "regression:")) << better.out;
  EXPECT_TRUE(contains(better.out, "1 configurations matched, 0 slower or less accurate")) << better.out;
}

TEST(CliBench, CompareFileThatIsNotABenchResultFailsFirst) {
  TempDir tmp;
  std::ofstream(tmp / "old.json") << "{\"machine\": \"m\"}";
  const CommandResult r = bench(tmp / "out", {"--compare", (tmp / "old.json").string()});
  EXPECT_EQ(r.exit_code, kInput) << r.err;
  EXPECT_TRUE(contains(r.err, (tmp / "old.json").string())) << r.err;
  EXPECT_TRUE(contains(r.err, "not a kiln bench result")) << r.err;
  EXPECT_FALSE(fs::exists(tmp / "out" / "bench.json")) << "the suite ran before the --compare file was read";
}

}  // namespace
