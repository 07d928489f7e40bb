// The CLI as a user meets `run` and `validate`: the example configuration is
// equivalent to `reproduce serial` (same iterations.csv, byte for byte), exit
// codes, a missing bus (exit 4), profile resume, Ctrl-C, and the JSON lines of `run`.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "aslpd/profile/profile.hpp"

namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Result {
  int code;
  std::string out;
  std::string err;
};

fs::path scratch() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  fs::path d = fs::path(::testing::TempDir()) / (std::string("aslpd_example_") + info->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

Result cli(const std::string& args, const fs::path& dir) {
  const std::string cmd = std::string(ASLPD_CLI) + " " + args + " >" + (dir / "stdout").string() +
                          " 2>" + (dir / "stderr").string();
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(dir / "stdout"), slurp(dir / "stderr")};
}

const std::string kExample = std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial.yaml";

TEST(ExampleConfig, RunEqualsReproduceSerial) {
  const fs::path d = scratch();
  const Result run = cli("run " + kExample + " --out " + (d / "run").string(), d);
  ASSERT_EQ(run.code, 0) << run.err;
  const Result rep = cli("reproduce serial --out " + (d / "rep").string(), d);
  ASSERT_EQ(rep.code, 0) << rep.err;
  const std::string a = slurp(d / "run" / "iterations.csv");
  const std::string b = slurp(d / "rep" / "iterations.csv");
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 9 * 2);  // header + 9 iterations x 2 joints
  EXPECT_EQ(a, b);
  EXPECT_TRUE(fs::exists(d / "run" / "trace_iter8.csv"));
  EXPECT_NE(run.out.find("summary"), std::string::npos);
}

TEST(ExampleConfig, FiveBarRunEqualsReproduceParallel) {
  // The rate is given explicitly: the example says 8 kHz, whatever the
  // command's default is.
  const fs::path d = scratch();
  const std::string example = std::string(ASLPD_SOURCE_DIR) + "/examples/paper-fivebar.yaml";
  const Result run = cli("run " + example + " --out " + (d / "run").string(), d);
  ASSERT_EQ(run.code, 0) << run.err;
  const Result rep = cli("reproduce parallel --rate-hz 8000 --out " + (d / "rep").string(), d);
  ASSERT_EQ(rep.code, 0) << rep.err;
  const std::string a = slurp(d / "run" / "iterations.csv");
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 9 * 2);
  EXPECT_EQ(a, slurp(d / "rep" / "iterations.csv"));
}

TEST(ExampleConfig, ValidateExitCodes) {
  const fs::path d = scratch();
  EXPECT_EQ(cli("validate " + kExample, d).code, 0);
  std::string bad = slurp(kExample);
  bad.replace(bad.find("rate_hz: 4000"), 13, "rate_hz: -1");
  std::ofstream(d / "bad.yaml") << bad;
  const Result r = cli("validate " + (d / "bad.yaml").string(), d);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("task.rate_hz"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bad.yaml:"), std::string::npos) << r.err;
  EXPECT_EQ(cli("run " + (d / "bad.yaml").string(), d).code, 2);
  EXPECT_EQ(cli("validate " + (d / "missing.yaml").string(), d).code, 1);
}

TEST(ExampleConfig, DrivesOnAMissingBusExit4) {
  const fs::path d = scratch();
  std::ofstream(d / "drives.yaml")
      << "format_version: 1\nbackend:\n  kind: cia402\n  bus: {interface: can0}\n"
         "joints:\n  - {node_id: 1, encoder_counts_per_rev: 4096, motor_rated_torque_Nm: 1, "
         "max_torque_Nm: 50}\n"
         "  - {node_id: 2, encoder_counts_per_rev: 4096, motor_rated_torque_Nm: 1, max_torque_Nm: "
         "50}\n"
         "controller: {kp0_Nm_per_rad: [20, 10], kd0_Nm_s_per_rad: [20, 10], schedule: {kind: "
         "paper, cap: 7}}\n"  // a real arm's beta is bounded (issue 14)
         "task: {reference: {kind: paper-serial}, rate_hz: 500, iterations: 2, run_up_s: 1,\n"
         "  gravity_model: serial-arm-paper,\n"
         "  between_iterations: {mode: return-move, max_torque_Nm: [50, 50]}}\n";
  EXPECT_EQ(cli("validate " + (d / "drives.yaml").string(), d).code, 0);
  // can0 does not exist here (no CAN at all on the build host, vcan only in the VM).
  const Result r = cli("run " + (d / "drives.yaml").string(), d);
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("can0"), std::string::npos) << r.err;
}

std::string with_profile(const fs::path& d, int iterations) {
  std::string cfg = slurp(kExample);
  cfg.replace(cfg.find("iterations: 9"), 13, "iterations: " + std::to_string(iterations));
  cfg.replace(cfg.find("trace_iterations: [0, 6, 8]"), 27, "trace_iterations: []");
  cfg += "profile:\n  path: " + (d / "learned.profile").string() + "\n  ramp_in_s: 0.5\n";
  return cfg;
}

TEST(ExampleConfig, ProfileResumesWhereTheRunLeftOff) {
  const fs::path d = scratch();
  std::ofstream(d / "p.yaml") << with_profile(d, 4);
  ASSERT_EQ(cli("run " + (d / "p.yaml").string() + " --out " + (d / "a").string(), d).code, 0);
  aslpd::profile::ProfileHeader h;
  std::vector<double> s;
  std::string why;
  ASSERT_EQ(aslpd::profile::read_profile_file((d / "learned.profile").string(), h, s, why),
            aslpd::profile::ReadStatus::kOk)
      << why;
  EXPECT_EQ(h.iteration, 3);
  EXPECT_EQ(h.samples, 20000u);
  const Result r = cli("run " + (d / "p.yaml").string() + " --out " + (d / "b").string(), d);
  ASSERT_EQ(r.code, 0) << r.err;
  // The file the first run left is kept as .prev by the second run's first save. (After the
  // first run alone a .prev exists only if the writer saved twice: on a loaded machine its
  // thread may wake once, after all four hand-overs, and save only the newest: not a fault.)
  {
    aslpd::profile::ProfileHeader p;
    ASSERT_EQ(aslpd::profile::read_profile_file((d / "learned.profile.prev").string(), p, s, why),
              aslpd::profile::ReadStatus::kOk)
        << why;
    EXPECT_GE(p.iteration, 3);
    EXPECT_LE(p.iteration, 6);
    ASSERT_EQ(aslpd::profile::read_profile_file((d / "learned.profile").string(), p, s, why),
              aslpd::profile::ReadStatus::kOk)
        << why;
    EXPECT_EQ(p.iteration, 7);
  }
  EXPECT_NE(r.err.find("loaded profile"), std::string::npos) << r.err;
  const std::string csv = slurp(d / "b" / "iterations.csv");
  EXPECT_EQ(csv.substr(csv.find('\n') + 1, 2), "4,") << csv;  // continues at iteration 4
  // The learned feedforward is used: iteration 4 is far better than iteration 0's 1.68 rad.
  const double e1 = std::stod(csv.substr(csv.find('\n') + 5));
  EXPECT_LT(e1, 0.2) << csv;
  // Another rate: the profile is refused, naming the field.
  std::string other = with_profile(d, 1);
  other.replace(other.find("rate_hz: 4000"), 13, "rate_hz: 2000");
  std::ofstream(d / "q.yaml") << other;
  const Result q = cli("run " + (d / "q.yaml").string() + " --out " + (d / "c").string(), d);
  EXPECT_EQ(q.code, 2);
  EXPECT_NE(q.err.find("rate_hz differs"), std::string::npos) << q.err;
}

// The signal may land inside an iteration or between two (the window between is the
// save hand-over and one printed row, but a loaded machine stretches it): both must end
// in a safe stop, exit 130 and the last complete iteration saved; the message says which.
TEST(ExampleConfig, SigintEndsTheIterationSavesAndExits130) {
  const fs::path d = scratch();
  std::ofstream(d / "long.yaml") << with_profile(d, 100000);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::freopen((d / "stdout").c_str(), "w", stdout);
    std::freopen((d / "stderr").c_str(), "w", stderr);
    execl(ASLPD_CLI, ASLPD_CLI, "run", (d / "long.yaml").c_str(), "--out", (d / "o").c_str(),
          nullptr);
    _exit(127);
  }
  // Wait for the event: the row of iteration 2 on stdout (the run flushes each row after
  // handing its profile to the writer), so at least three iterations are complete.
  bool reached = false;
  for (int i = 0; i < 6000 && !reached; ++i) {
    reached = slurp(d / "stdout").find("\n   2 ") != std::string::npos;
    if (!reached) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGINT);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(reached) << "iteration 2 never printed in 60 s: " << slurp(d / "stdout");
  ASSERT_TRUE(WIFEXITED(st));
  const std::string err = slurp(d / "stderr");
  EXPECT_EQ(WEXITSTATUS(st), 130) << err;
  EXPECT_NE(err.find("safe stop"), std::string::npos) << err;
  // Which iteration the signal stopped, and where: inside it (the loop checks the flag per
  // tick: a tick of the 20000) or before it started.
  long long stopped = -1;
  const auto in = err.find("SIGINT: iteration ");
  const auto between = err.find("SIGINT: between iterations, iteration ");
  if (in != std::string::npos) {
    stopped = std::stoll(err.substr(in + 18));
    const auto at = err.find("ended at tick ", in);
    ASSERT_NE(at, std::string::npos) << err;
    const long long tick = std::stoll(err.substr(at + 14));
    EXPECT_GE(tick, 0) << err;
    EXPECT_LT(tick, 20000) << err;
  } else {
    ASSERT_NE(between, std::string::npos) << "neither inside nor between iterations: " << err;
    stopped = std::stoll(err.substr(between + 38));
    EXPECT_NE(err.find("not started", between), std::string::npos) << err;
  }
  EXPECT_GE(stopped, 3) << err;
  // The saved profile is the last complete iteration, the one before the stopped one and
  // the last line of the CSV.
  aslpd::profile::ProfileHeader h;
  std::vector<double> s;
  std::string why;
  ASSERT_EQ(aslpd::profile::read_profile_file((d / "learned.profile").string(), h, s, why),
            aslpd::profile::ReadStatus::kOk)
      << why;
  std::string csv = slurp(d / "o" / "iterations.csv");
  ASSERT_FALSE(csv.empty());
  csv.pop_back();
  const std::string last = csv.substr(csv.rfind('\n') + 1);
  EXPECT_EQ(std::stoll(last.substr(0, last.find(','))), h.iteration) << last;
  EXPECT_EQ(h.iteration, stopped - 1) << err;
}

}  // namespace
