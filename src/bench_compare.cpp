// bench_compare: Pareto dominance and run-to-run regressions over `kiln bench` rows.
#include "bench_compare.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <tuple>

#include <nlohmann/json.hpp>

#include "failure.h"

namespace kiln {

std::vector<ParetoVerdict> pareto_verdicts(const std::vector<BenchRow>& rows) {
  std::map<std::string, std::vector<const BenchRow*>> planes;
  for (const BenchRow& r : rows)
    if (!r.plane.empty() && r.seconds > 0 && r.error.count > 0) planes[r.plane].push_back(&r);
  std::vector<ParetoVerdict> verdicts;
  for (const auto& [plane, points] : planes) {
    std::map<std::string, ParetoVerdict> by_tool;
    for (const BenchRow* o : points) {
      if (o->tool == "kiln") continue;
      ParetoVerdict& v = by_tool[o->tool];
      v.plane = plane;
      v.other = o->tool;
      ++v.other_points;
      // The fastest kiln point that beats it: the cheapest answer to "is there one".
      const BenchRow* best = nullptr;
      for (const BenchRow* k : points)
        if (k->tool == "kiln" && k->seconds < o->seconds && k->error.mean_deg < o->error.mean_deg &&
            k->error.p99_deg < o->error.p99_deg && (!best || k->seconds < best->seconds))
          best = k;
      if (!v.detail.empty()) v.detail += "; ";
      v.detail += o->config + ": ";
      if (best) {
        ++v.dominated;
        char factor[32];
        std::snprintf(factor, sizeof factor, " (%.1fx faster)", o->seconds / best->seconds);
        v.detail += "beaten by " + best->config + factor;
      } else {
        v.detail += "not beaten";
      }
    }
    for (auto& [tool, v] : by_tool) {
      v.kiln_dominates = v.dominated == v.other_points;
      verdicts.push_back(std::move(v));
    }
  }
  return verdicts;
}

int BenchComparison::regressions() const {
  return int(std::count_if(changes.begin(), changes.end(),
                           [](const BenchChange& c) { return c.slower || c.less_accurate; }));
}

namespace {

bool worse(double now, double before) { return now > before * 1.01 && now - before > 1e-6; }

}  // namespace

BenchComparison compare_bench_rows(const std::vector<BenchRow>& old_rows, const std::vector<BenchRow>& rows) {
  using Key = std::tuple<std::string, std::string, std::string>;
  std::map<Key, const BenchRow*> before;
  for (const BenchRow& r : old_rows) before[{r.name, r.config, r.tool}] = &r;
  BenchComparison result;
  std::size_t matched = 0;
  for (const BenchRow& r : rows) {
    auto it = before.find({r.name, r.config, r.tool});
    if (it == before.end()) {
      ++result.unmatched_new;
      continue;
    }
    ++matched;
    const BenchRow& o = *it->second;
    BenchChange c;
    c.name = r.name;
    c.config = r.config;
    c.tool = r.tool;
    c.old_seconds = o.seconds;
    c.new_seconds = r.seconds;
    c.noise = std::max(kMinNoise, 2.0 * std::max(o.spread, r.spread));
    c.old_mean = o.error.mean_deg;
    c.new_mean = r.error.mean_deg;
    c.old_p99 = o.error.p99_deg;
    c.new_p99 = r.error.p99_deg;
    c.slower = o.seconds > 0 && r.seconds > o.seconds * (1.0 + c.noise);
    c.less_accurate = o.error.count > 0 && r.error.count > 0 &&
                      (worse(r.error.mean_deg, o.error.mean_deg) || worse(r.error.p99_deg, o.error.p99_deg));
    result.changes.push_back(std::move(c));
  }
  result.unmatched_old = int(before.size() - std::min(before.size(), matched));
  return result;
}

std::vector<BenchRow> read_bench_rows(const std::filesystem::path& json_path) {
  std::ifstream in(json_path);
  if (!in) fail(ErrorCode::input, json_path.string(), "cannot be opened");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("rows") || !j["rows"].is_array())
    fail(ErrorCode::input, json_path.string(), "is not a kiln bench result (expected an object with \"rows\")");
  std::vector<BenchRow> rows;
  try {
    for (const nlohmann::json& r : j["rows"]) {
      BenchRow b;
      b.name = r.at("name");
      b.config = r.at("config");
      b.tool = r.value("tool", "kiln");
      b.plane = r.value("plane", "");
      b.seconds = r.at("seconds");
      b.cpu_seconds = r.value("cpu_seconds", -1.0);
      b.compute_seconds = r.value("compute_seconds", -1.0);
      b.runs = r.value("runs", 1);
      b.spread = r.value("spread", 0.0);
      const nlohmann::json& e = r.at("error");
      b.error.mean_deg = e.at("mean_deg");
      b.error.p99_deg = e.at("p99_deg");
      b.error.max_deg = e.at("max_deg");
      b.error.count = e.at("texels");
      b.note = r.value("note", "");
      rows.push_back(std::move(b));
    }
  } catch (const nlohmann::json::exception& e) {
    fail(ErrorCode::input, json_path.string(), std::string("a row is not as kiln bench writes it: ") + e.what());
  }
  return rows;
}

BenchComparison compare_bench(const std::filesystem::path& old_json, const std::vector<BenchRow>& rows) {
  return compare_bench_rows(read_bench_rows(old_json), rows);
}

}  // namespace kiln
