// `aslpd run` as scripts meet it: --json lines (checked by a reader written apart from
// the emitter, against iterations.csv of the same run), the summary of a failed run, and
// the robust-learning keys, which must give exactly what `reproduce serial --robust` gives.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../closedloop/cli_runner.hpp"
#include "../closedloop/json_lines_check.hpp"

namespace {

namespace fs = std::filesystem;
using aslpd::testing_support::Json;
using aslpd::testing_support::json_lines;
using aslpd::testing_support::slurp;

using Result = aslpd::testing_support::CliRun;

fs::path scratch() { return aslpd::testing_support::scratch_dir("aslpd_run_cli_"); }

Result cli(const std::string& args, const fs::path& dir) {
  return aslpd::testing_support::run_cli_in(args, dir.string());
}

const std::string kExample = std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial.yaml";

// The example with some of its lines replaced.
std::string edited(std::initializer_list<std::pair<const char*, const char*>> edits) {
  std::string s = slurp(kExample);
  for (const auto& [from, to] : edits) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, std::string(from).size(), to);
  }
  return s;
}

TEST(RunJson, OneObjectPerIterationEqualToTheCsvThenTheSummary) {
  const fs::path d = scratch();
  const Result r = cli("run " + kExample + " --json --out " + (d / "o").string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<Json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 10u) << r.out;  // 9 iterations, the summary; no table, no progress
  for (int j = 0; j < 9; ++j) {
    EXPECT_EQ(lines[static_cast<std::size_t>(j)].at("type").str, "iteration");
    EXPECT_EQ(lines[static_cast<std::size_t>(j)].at("iteration").num, j);
  }
  aslpd::testing_support::expect_iterations_match_csv(
      lines, slurp((d / "o" / "iterations.csv").string()), 2);
  const Json& s = lines.back();
  EXPECT_EQ(s.at("type").str, "summary");
  EXPECT_EQ(s.at("exit_code").num, 0);
  EXPECT_EQ(s.at("status").str, "ok");
  EXPECT_EQ(s.at("iterations").num, 9);
  EXPECT_GT(s.at("wall_s").num, 0.0);
}

TEST(RunJson, AFaultEndsTheStreamWithExit3AndItsCause) {
  const fs::path d = scratch();
  // An error guard the first iteration's 1.68 rad cannot stay within.
  std::ofstream(d / "tight.yaml") << edited(
      {{"- { max_abs_error_rad: 3.0,", "- { max_abs_error_rad: 0.5,"}});
  const Result r =
      cli("run " + (d / "tight.yaml").string() + " --json --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 3) << r.err;
  const std::vector<Json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 1u) << r.out;
  EXPECT_EQ(lines[0].at("type").str, "summary");
  EXPECT_EQ(lines[0].at("exit_code").num, 3);
  EXPECT_EQ(lines[0].at("status").str, "fault");
  EXPECT_NE(lines[0].at("cause").str.find("iteration 0 aborted"), std::string::npos)
      << lines[0].at("cause").str;
  EXPECT_EQ(lines[0].at("iterations").num, 0);
}

TEST(RunJson, AConfigErrorIsTheSummarysCauseWithItsLocation) {
  const fs::path d = scratch();
  std::ofstream(d / "bad.yaml") << edited({{"rate_hz: 4000", "rate_hz: fast"}});
  const Result r = cli("run " + (d / "bad.yaml").string() + " --json", d);
  EXPECT_EQ(r.code, 2);
  const std::vector<Json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 1u) << r.out;
  EXPECT_EQ(lines[0].at("status").str, "config-error");
  const std::string cause = lines[0].at("cause").str;
  EXPECT_NE(cause.find("bad.yaml:"), std::string::npos) << cause;
  EXPECT_NE(cause.find("task.rate_hz"), std::string::npos) << cause;
  EXPECT_NE(r.err.find("task.rate_hz"), std::string::npos);  // and on stderr for people
}

// 1 kHz with the one-tick delay of synchronous CANopen: where the robust variant matters.
std::string delayed(const char* robust_section) {
  std::string s = edited({{"actuation_delay_ticks: 0", "actuation_delay_ticks: 1"},
                          {"rate_hz: 4000", "rate_hz: 1000"},
                          {"trace_iterations: [0, 6, 8]", "trace_iterations: []"},
                          {"  feedforward: true\n", robust_section}});
  return s;
}

TEST(RunRobust, TheRobustKeysGiveWhatReproduceSerialRobustGives) {
  const fs::path d = scratch();
  std::ofstream(d / "robust.yaml") << delayed(
      "  feedforward: true\n  robust:\n    gain_bound: cap\n    bound_safety: 0.3\n"
      "    q_filter_cutoff_hz: 10\n    q_filter_order: 4\n");
  const Result run =
      cli("run " + (d / "robust.yaml").string() + " --out " + (d / "run").string(), d);
  ASSERT_EQ(run.code, 0) << run.err;
  const Result rep =
      cli("reproduce serial --rate-hz 1000 --delay-ticks 1 --robust --bound-safety 0.3 "
          "--q-filter-hz 10 --q-filter-order 4 --out " +
              (d / "rep").string(),
          d);
  ASSERT_EQ(rep.code, 0) << rep.err;
  const std::string a = slurp((d / "run" / "iterations.csv").string());
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 9 * 2);
  EXPECT_EQ(a, slurp((d / "rep" / "iterations.csv").string()));
  // The section did something: without it (the paper's law) the numbers differ, and
  // another filter gives others again.
  std::ofstream(d / "paper.yaml") << delayed("  feedforward: true\n");
  ASSERT_EQ(cli("run " + (d / "paper.yaml").string() + " --out " + (d / "paper").string(), d).code,
            0);
  EXPECT_NE(a, slurp((d / "paper" / "iterations.csv").string()));
  std::ofstream(d / "other.yaml") << delayed(
      "  feedforward: true\n  robust:\n    bound_safety: 0.3\n    q_filter_cutoff_hz: 20\n"
      "    q_filter_order: 4\n");
  ASSERT_EQ(cli("run " + (d / "other.yaml").string() + " --out " + (d / "other").string(), d).code,
            0);
  EXPECT_NE(a, slurp((d / "other" / "iterations.csv").string()));
}

TEST(RunRobust, RefuseWhenTheScheduleCrossesTheBound) {
  const fs::path d = scratch();
  // beta(8) = 16 > 0.3 x 29.3 = 8.8 at 1 kHz with one tick of delay.
  std::ofstream(d / "refuse.yaml")
      << delayed("  feedforward: true\n  robust:\n    gain_bound: refuse\n    bound_safety: 0.3\n");
  const Result r = cli("run " + (d / "refuse.yaml").string() + " --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("controller.robust.gain_bound"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "o" / "iterations.csv"));  // nothing ran
}

// A real arm between iterations (issue 5), rehearsed in-process: run-up, run-out and the
// return move from the file give what `reproduce serial --run-up 1 --run-out 1
// --return-move` gives, byte for byte, and print the same line per move.
std::string real_arm(const char* between_iterations) {
  return edited(
      {{"rate_hz: 4000", "rate_hz: 1000"},
       {"trace_iterations: [0, 6, 8]", "trace_iterations: []"},
       {"  iterations: 9              # 0 .. 8, the columns of Table 1\n", between_iterations}});
}

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

TEST(RunRealArm, TheReturnMoveKeysGiveWhatReproduceSerialReturnMoveGives) {
  const fs::path d = scratch();
  std::ofstream(d / "arm.yaml") << real_arm(
      "  iterations: 9\n  run_up_s: 1\n  run_out_s: 1\n  between_iterations:\n"
      "    mode: return-move\n");
  const Result run = cli("run " + (d / "arm.yaml").string() + " --out " + (d / "run").string(), d);
  ASSERT_EQ(run.code, 0) << run.err;
  const Result rep =
      cli("reproduce serial --rate-hz 1000 --run-up 1 --run-out 1 --return-move --out " +
              (d / "rep").string(),
          d);
  ASSERT_EQ(rep.code, 0) << rep.err;
  const std::string a = slurp((d / "run" / "iterations.csv").string());
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 9 * 2);
  EXPECT_EQ(a, slurp((d / "rep" / "iterations.csv").string()));
  // One return move before every iteration, reported as reproduce serial reports it.
  EXPECT_EQ(count(run.out, "     return move: "), 9) << run.out;
  const auto first = run.out.find("     return move: ");
  ASSERT_NE(first, std::string::npos);
  const std::string line = run.out.substr(first, run.out.find('\n', first) - first);
  EXPECT_NE(rep.out.find(line), std::string::npos) << line;
  // Iteration 0 from the plant's start (both links horizontal) to q_d(0) = (-1.275, 0.1):
  // T = sqrt(5.774 x 1.275 / 4) = 1.357 s by acceleration, 1.875 x 1.275 / 1 = 2.391 s by
  // velocity (docs/cia402.md).
  EXPECT_NE(line.find("move 2.391 s"), std::string::npos) << line;

  // The keys do something: the reset between iterations (same task), or other return
  // gains, give other numbers.
  std::ofstream(d / "reset.yaml") << real_arm("  iterations: 9\n  run_up_s: 1\n  run_out_s: 1\n");
  const Result reset =
      cli("run " + (d / "reset.yaml").string() + " --out " + (d / "reset").string(), d);
  ASSERT_EQ(reset.code, 0) << reset.err;
  EXPECT_EQ(count(reset.out, "return move:"), 0);
  EXPECT_NE(a, slurp((d / "reset" / "iterations.csv").string()));
  std::ofstream(d / "soft.yaml") << real_arm(
      "  iterations: 9\n  run_up_s: 1\n  run_out_s: 1\n  between_iterations:\n"
      "    mode: return-move\n    kp_Nm_per_rad: [300, 150]\n    kd_Nm_s_per_rad: [60, 30]\n");
  const Result soft =
      cli("run " + (d / "soft.yaml").string() + " --out " + (d / "soft").string(), d);
  ASSERT_EQ(soft.code, 0) << soft.err;
  EXPECT_NE(a, slurp((d / "soft" / "iterations.csv").string()));
}

std::string sagging(const char* gravity) {
  return real_arm(("  iterations: 2\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
                   "    gravity_compensation: " +
                   std::string(gravity) + "\n    timeout_s: 5\n")
                      .c_str());
}

TEST(RunRealArm, AMoveThatCannotSettleFaultsWithExit3) {
  const fs::path d = scratch();
  // With the gravity model the first move settles in 3.3 s, well within the timeout.
  std::ofstream(d / "held.yaml") << sagging("true");
  EXPECT_EQ(cli("run " + (d / "held.yaml").string() + " --out " + (d / "h").string(), d).code, 0);
  // No gravity model and nothing learned before iteration 0: PD alone sags by G / Kp
  // (110 N m / 400 N m/rad = 0.28 rad) and never reaches the tolerance (docs/cia402.md),
  // so the timeout fires.
  std::ofstream(d / "sag.yaml") << sagging("false");
  const Result r =
      cli("run " + (d / "sag.yaml").string() + " --json --out " + (d / "o").string(), d);
  EXPECT_EQ(r.code, 3) << r.err;
  const std::vector<Json> lines = json_lines(r.out);
  ASSERT_EQ(lines.size(), 1u) << r.out;
  EXPECT_EQ(lines[0].at("status").str, "fault");
  EXPECT_NE(lines[0].at("cause").str.find("iteration 0 aborted"), std::string::npos)
      << lines[0].at("cause").str;
  EXPECT_NE(lines[0].at("cause").str.find("return move did not settle"), std::string::npos)
      << lines[0].at("cause").str;
}

// task.gravity_model (issue 14): the model named is the one the run uses. Naming the
// default changes no number; `none` with the return move's gravity compensation is a
// configuration error (zero everywhere cannot compensate anything), not a silent zero.
TEST(RunRealArm, TheGravityModelIsTheOneTheFileNames) {
  const fs::path d = scratch();
  const char* task = "  iterations: 2\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n";
  std::ofstream(d / "default.yaml") << real_arm(task);
  std::ofstream(d / "named.yaml")
      << real_arm((std::string(task) + "  gravity_model: serial-arm-paper\n").c_str());
  ASSERT_EQ(cli("run " + (d / "default.yaml").string() + " --out " + (d / "a").string(), d).code, 0);
  ASSERT_EQ(cli("run " + (d / "named.yaml").string() + " --out " + (d / "b").string(), d).code, 0);
  EXPECT_EQ(slurp((d / "a" / "iterations.csv").string()),
            slurp((d / "b" / "iterations.csv").string()));
  std::ofstream(d / "none.yaml") << real_arm((std::string(task) + "  gravity_model: none\n").c_str());
  const Result r = cli("run " + (d / "none.yaml").string() + " --out " + (d / "c").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("task.between_iterations.gravity_compensation"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "c" / "iterations.csv"));
}

}  // namespace
