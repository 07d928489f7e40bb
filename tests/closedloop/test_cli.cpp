// The command-line program as a user meets it: exit codes, one-line errors,
// and the files it writes.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>

#include "cli_runner.hpp"
#include "json_lines_check.hpp"
#include "serial_study.hpp"

namespace {

using aslpd::testing_support::lines;
using aslpd::testing_support::run_cli;
using Result = aslpd::testing_support::CliResult;

class BadArgument : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(BadArgument, OneLineErrorNamingTheArgumentAndExitTwo) {
  const auto [args, name] = GetParam();
  const Result r = run_cli(std::string("reproduce serial --out ") + ::testing::TempDir() +
                           "cli_bad " + args);
  EXPECT_EQ(r.exit_code, 2) << args << " -> " << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(name), std::string::npos) << "error does not name " << name << ": " << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Cli, BadArgument,
    ::testing::Values(std::make_pair("--bogus 3", "--bogus"),
                      std::make_pair("--rate-hz 0", "--rate-hz"),
                      std::make_pair("--rate-hz -5", "--rate-hz"),
                      std::make_pair("--rate-hz abc", "--rate-hz"),
                      std::make_pair("--rate-hz inf", "--rate-hz"),
                      std::make_pair("--iterations 0", "--iterations"),
                      std::make_pair("--iterations -3", "--iterations"),
                      std::make_pair("--iterations 2.5", "--iterations"),
                      std::make_pair("--iterations many", "--iterations"),
                      std::make_pair("--disturbance x", "--disturbance"),
                      std::make_pair("--disturbance nan", "--disturbance")));

TEST(Cli, WritesIterationsCsvMatchingTheStudyAndTraces) {
  const std::string dir = ::testing::TempDir() + "cli_ok";
  std::filesystem::remove_all(dir);
  const Result r = run_cli("reproduce serial --iterations 3 --rate-hz 1000 --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(dir + "/iterations.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "iteration,joint,max_abs_e_rad,max_abs_edot_rad_s,rms_e_rad");

  aslpd::tools::SerialStudy study;
  aslpd::tools::SerialStudyConfig cfg{};
  cfg.iterations = 3;
  cfg.rate_hz = 1000.0;
  ASSERT_EQ(study.configure(cfg), "");
  int rows = 0;
  for (int j = 0; j < 3; ++j) {
    const auto rep = study.run_iteration(j);
    for (int i = 0; i < 2; ++i) {
      std::string line;
      ASSERT_TRUE(std::getline(in, line));
      int it = -1, joint = -1;
      double e = 0, ed = 0, rms = 0;
      ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%lf,%lf,%lf", &it, &joint, &e, &ed, &rms), 5);
      EXPECT_EQ(it, j);
      EXPECT_EQ(joint, i + 1);
      EXPECT_NEAR(e, rep.metrics.max_abs_e_rad[i], 1e-8 * e);
      EXPECT_NEAR(ed, rep.metrics.max_abs_edot_rad_s[i], 1e-8 * ed);
      EXPECT_NEAR(rms, rep.metrics.rms_e_rad(i), 1e-8 * rms);
      ++rows;
    }
  }
  EXPECT_EQ(rows, 6);
  std::string extra;
  EXPECT_FALSE(std::getline(in, extra)) << "unexpected row: " << extra;
  // Traces for the requested iterations that ran (0 of {0, 6, 8}): 5 s at 1 kHz.
  std::ifstream trace(dir + "/trace_iter0.csv");
  ASSERT_TRUE(trace.good());
  int trace_lines = 0;
  std::string line;
  while (std::getline(trace, line)) ++trace_lines;
  EXPECT_EQ(trace_lines, 1 + 5000);
  EXPECT_FALSE(std::filesystem::exists(dir + "/trace_iter6.csv"));
}

TEST(Cli, HelpExitsZero) { EXPECT_EQ(run_cli("reproduce serial --help").exit_code, 0); }

// --json: stdout only, one object per line; stderr kept apart.
struct JsonRun {
  int exit_code;
  std::string out;
  std::string err;
};

JsonRun run_json(const std::string& args, const std::string& dir) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string cmd = std::string(ASLPD_CLI) + " " + args + " >" + dir + "/stdout 2>" + dir + "/stderr";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, aslpd::testing_support::slurp(dir + "/stdout"),
          aslpd::testing_support::slurp(dir + "/stderr")};
}

using aslpd::testing_support::Json;

const Json& summary_of(const std::vector<Json>& lines) {
  static const Json none{};
  if (lines.empty()) return none;
  const Json& last = lines.back();
  const Json* t = last.get("type");
  return t != nullptr && t->str == "summary" ? last : none;  // NOLINT
}

TEST(CliJson, ReproduceSerialIterationsEqualTheCsvAndASummaryEndsTheStream) {
  const std::string dir = ::testing::TempDir() + "cli_json_serial";
  const JsonRun r = run_json("reproduce serial --iterations 3 --rate-hz 1000 --json --out " + dir + "/out", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<Json> lines = aslpd::testing_support::json_lines(r.out);
  ASSERT_EQ(lines.size(), 4u) << r.out;  // 3 iterations + the summary; no table, no progress
  for (int j = 0; j < 3; ++j) {
    const Json& o = lines[static_cast<std::size_t>(j)];
    EXPECT_EQ(o.at("type").str, "iteration");
    EXPECT_EQ(o.at("iteration").num, j);
    EXPECT_EQ(o.at("variant").str, "paper-law");
    EXPECT_EQ(o.at("beta").num, j == 0 ? 1.0 : 2.0 * j);  // the paper's schedule
  }
  aslpd::testing_support::expect_iterations_match_csv(lines, aslpd::testing_support::slurp(dir + "/out/iterations.csv"), 2);
  // %.17g round-trips: the numbers read back are the very doubles of the same study run here
  // (the same library code; the CSV's 9 digits could not tell 15 digits from 17).
  aslpd::tools::SerialStudy study;
  aslpd::tools::SerialStudyConfig cfg{};
  cfg.iterations = 3;
  cfg.rate_hz = 1000.0;
  cfg.trace_iterations.clear();
  ASSERT_EQ(study.configure(cfg), "");
  for (int j = 0; j < 3; ++j) {
    const aslpd::IterationReport rep = study.run_iteration(j);
    const Json& o = lines[static_cast<std::size_t>(j)];
    for (int i = 0; i < 2; ++i) {
      const auto u = static_cast<std::size_t>(i);
      EXPECT_EQ(o.at("max_abs_e_rad").arr.at(u).num, rep.metrics.max_abs_e_rad[i]) << j;
      EXPECT_EQ(o.at("max_abs_edot_rad_s").arr.at(u).num, rep.metrics.max_abs_edot_rad_s[i]) << j;
      EXPECT_EQ(o.at("rms_e_rad").arr.at(u).num, rep.metrics.rms_e_rad(i)) << j;
    }
  }
  const Json& s = summary_of(lines);
  ASSERT_EQ(s.kind, Json::Kind::kObject) << "no summary last: " << r.out;
  EXPECT_EQ(s.at("exit_code").num, 0);
  EXPECT_EQ(s.at("status").str, "ok");
  EXPECT_EQ(s.at("cause").str, "");
  EXPECT_EQ(s.at("iterations").num, 3);
}

TEST(CliJson, ReproduceParallelIterationsEqualTheCsv) {
  const std::string dir = ::testing::TempDir() + "cli_json_parallel";
  const JsonRun r = run_json("reproduce parallel --iterations 2 --rate-hz 2000 --json --out " + dir + "/out", dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<Json> lines = aslpd::testing_support::json_lines(r.out);
  ASSERT_EQ(lines.size(), 3u) << r.out;
  aslpd::testing_support::expect_iterations_match_csv(lines, aslpd::testing_support::slurp(dir + "/out/iterations.csv"), 2);
  EXPECT_EQ(summary_of(lines).at("status").str, "ok");
}

TEST(CliJson, ABackendThatIsNotThereEndsWithASummaryNamingTheCause) {
  // No CAN on the build host, and no such interface in the VM: exit 4 either way.
  const std::string dir = ::testing::TempDir() + "cli_json_nobus";
  const JsonRun r = run_json("reproduce serial --backend cia402 --iface aslpdnone0 --json --out " + dir + "/out", dir);
  EXPECT_EQ(r.exit_code, 4) << r.err;
  const std::vector<Json> lines = aslpd::testing_support::json_lines(r.out);
  ASSERT_EQ(lines.size(), 1u) << r.out;
  const Json& s = summary_of(lines);
  ASSERT_EQ(s.kind, Json::Kind::kObject);
  EXPECT_EQ(s.at("exit_code").num, 4);
  EXPECT_EQ(s.at("status").str, "bus-unavailable");
  EXPECT_NE(s.at("cause").str.find("aslpdnone0"), std::string::npos) << s.at("cause").str;
  EXPECT_EQ(s.at("iterations").num, 0);
  EXPECT_NE(r.err.find("aslpdnone0"), std::string::npos);  // the human message stays on stderr
}

}  // namespace
