// `aslpd run` with the production loop's keys (issue 20) on the in-process five-bar (0.5 s
// task, paced at 1 kHz): the realtime section's lines, the timing columns and summary, and
// overruns / max_wake_late_ns / stale_ticks / committed in the JSON lines; `validate` shows
// the loop and realtime lines.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "../closedloop/cli_runner.hpp"
#include "../closedloop/json_lines_check.hpp"

namespace {

namespace fs = std::filesystem;
using aslpd::testing_support::Json;
using aslpd::testing_support::json_lines;
using aslpd::testing_support::slurp;

using Result = aslpd::testing_support::CliRun;

fs::path scratch() { return aslpd::testing_support::scratch_dir("aslpd_run_prod_"); }

Result cli(const std::string& args, const fs::path& dir) {
  return aslpd::testing_support::run_cli_in(args, dir.string());
}

// The five-bar example, paced at 1 kHz for two iterations, with a realtime section that
// asks for nothing a user without privileges is refused (the CPU the test runs on).
fs::path write_config(const fs::path& d) {
  std::string s = slurp(std::string(ASLPD_SOURCE_DIR) + "/examples/paper-fivebar.yaml");
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"rate_hz: 8000", "rate_hz: 1000\n  pacing: paced\n  "
                                                              "stale_policy: hold"},
        {"iterations: 9", "iterations: 2"},
        {"trace_iterations: [2, 5, 8]", "trace_iterations: [1]"}}) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
  }
  s += "realtime: { cpu: 0, strict: true }\n";
  const fs::path p = d / "paced.yaml";
  std::ofstream(p) << s;
  return p;
}

TEST(RunProduction, RealtimeLinesTimingColumnsAndSummary) {
  const fs::path d = scratch();
  const fs::path cfg = write_config(d);
  const Result v = cli("validate " + cfg.string(), d);
  ASSERT_EQ(v.code, 0) << v.err;
  EXPECT_NE(v.out.find("  loop       paced, max_overruns no limit, stale samples held (at most 3 "
                       "in a row)"),
            std::string::npos)
      << v.out;
  EXPECT_NE(v.out.find("  realtime   CPU 0; strict (applies on real drives only"),
            std::string::npos)
      << v.out;
  const Result r = cli("run " + cfg.string() + " --out " + (d / "o").string(), d);
  ASSERT_EQ(r.code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("realtime: CPU affinity applied: pinned to CPU 0"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("overruns   late us  stale"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(max_overruns: no limit), 0 stale ticks held"), std::string::npos)
      << r.out;
}

TEST(RunProduction, JsonLinesCarryOverrunsLateWakeStaleAndCommitted) {
  const fs::path d = scratch();
  const fs::path cfg = write_config(d);
  const Result r = cli("run " + cfg.string() + " --json --out " + (d / "o").string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("realtime: CPU affinity applied"), std::string::npos) << r.err;
  const std::vector<Json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 3u) << r.out;
  for (std::size_t j = 0; j < 2; ++j) {
    const Json& it = lines[j];
    EXPECT_EQ(it.at("type").str, "iteration");
    EXPECT_EQ(it.at("overruns").kind, Json::Kind::kNumber);
    EXPECT_GE(it.at("overruns").num, 0.0);
    EXPECT_EQ(it.at("max_wake_late_ns").kind, Json::Kind::kNumber);
    EXPECT_GE(it.at("max_wake_late_ns").num, 0.0);  // paced: measured
    EXPECT_EQ(it.at("stale_ticks").num, 0.0);
    EXPECT_EQ(it.at("committed").kind, Json::Kind::kBool);
    EXPECT_TRUE(it.at("committed").b);  // no limit: every complete iteration commits
  }
  aslpd::testing_support::expect_iterations_match_csv(
      lines, slurp((d / "o" / "iterations.csv").string()), 2);
}

}  // namespace
