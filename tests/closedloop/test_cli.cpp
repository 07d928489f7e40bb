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

}  // namespace
