// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh):
// `aslpd run examples/paper-serial-cia402.yaml` against the virtual drives (`aslpd plant
// --protocol cia402 --nodes 1,2`, its own process) writes the same iterations.csv, byte for
// byte, as `aslpd reproduce serial --backend cia402` with the same settings: the
// configuration file reaches the drives exactly as the built-in drive configuration does.
// The same for a sim-can configuration against `aslpd plant` (sim protocol).
// Both programs run as a user runs them; a fresh plant process for each.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;

const char* iface() {
  const char* e = std::getenv("ASLPD_VCAN_IFACE");
  return e != nullptr ? e : "vcan0";
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs args with stdout and stderr into files (empty name: inherited).
pid_t spawn(const std::vector<std::string>& args, const std::string& out = {},
            const std::string& err = {}) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!out.empty())
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (!err.empty())
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Two virtual CiA 402 drives with the default resolutions (200 N m rated, 2^20
// increments, 0x606C in increments/s): the drives of the example and of
// `reproduce serial --backend cia402`; or any other `aslpd plant` (e.g. {"--robot",
// "serial"}: the sim protocol).
class Drives {
 public:
  explicit Drives(std::vector<std::string> options = {"--protocol", "cia402", "--nodes", "1,2"}) {
    std::vector<std::string> a = {ASLPD_CLI, "plant", "--iface", iface()};
    a.insert(a.end(), options.begin(), options.end());
    // Wait for the plant's start-up line (printed once its socket is bound), not a fixed
    // sleep: the sim protocol does not retransmit, so a first frame sent before the plant
    // listens is lost and costs the whole reply timeout (seen in a loaded VM).
    log_ = "/tmp/aslpd_hil_run_plant_" + std::to_string(getpid()) + "_" + std::to_string(++count_) +
           ".log";
    pid_ = spawn(a, {}, log_);
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < until) {
      const std::string l = slurp(log_);
      if (l.find("aslpd plant: serving on") != std::string::npos ||
          l.find("virtual CiA 402 drive(s) on") != std::string::npos) {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ~Drives() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      wait_exit(pid_);
    }
    std::fprintf(stderr, "%s", slurp(log_).c_str());
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  std::string log_;
  static inline int count_ = 0;
};

struct Outcome {
  int code;
  std::string out;
  std::string err;
};

Outcome run(const std::vector<std::string>& args, const fs::path& dir, const char* name) {
  const std::string out = (dir / (std::string(name) + ".stdout")).string();
  const std::string err = (dir / (std::string(name) + ".stderr")).string();
  const pid_t pid = spawn(args, out, err);
  if (pid <= 0) return {-1, "", "spawn failed"};
  const int code = wait_exit(pid);
  return {code, slurp(out), slurp(err)};
}

TEST(HilRunConfig, DrivesExampleEqualsReproduceSerialOverCia402) {
  const fs::path d = "/tmp/aslpd_hil_run_cia402";
  fs::remove_all(d);
  fs::create_directories(d);
  // The example names vcan0; the runner may hand us another interface.
  std::string example = slurp(std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial-cia402.yaml");
  ASSERT_NE(example.find("interface: vcan0"), std::string::npos);
  example.replace(example.find("interface: vcan0"), 16, std::string("interface: ") + iface());
  std::ofstream(d / "paper-serial-cia402.yaml") << example;

  const auto t0 = std::chrono::steady_clock::now();
  Outcome rep{};
  {
    Drives drives;
    ASSERT_GT(drives.pid(), 0);
    rep = run({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
               "--rate-hz", "1000", "--iterations", "9", "--out", (d / "rep").string()},
              d, "reproduce");
  }
  ASSERT_EQ(rep.code, 0) << rep.err;
  const auto t1 = std::chrono::steady_clock::now();
  Outcome cfg{};
  {
    Drives drives;
    ASSERT_GT(drives.pid(), 0);
    cfg = run({ASLPD_CLI, "run", (d / "paper-serial-cia402.yaml").string(), "--out",
               (d / "run").string()},
              d, "run");
  }
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_EQ(cfg.code, 0) << cfg.err;
  const std::string a = slurp(d / "run" / "iterations.csv");
  const std::string b = slurp(d / "rep" / "iterations.csv");
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 9 * 2);  // header + 9 iterations x 2 joints
  EXPECT_EQ(a, b);
  // The run went over the drives (bring-up, SYNC lockstep), not some other backend.
  EXPECT_NE(cfg.out.find("cia402: bus load 515 bits per cycle"), std::string::npos) << cfg.out;
  std::printf("reproduce serial --backend cia402: %.1f s; run %s: %.1f s\n%s",
              std::chrono::duration<double>(t1 - t0).count(), "examples/paper-serial-cia402.yaml",
              std::chrono::duration<double>(t2 - t1).count(), a.c_str());
}

TEST(HilRunConfig, SimCanConfigEqualsReproduceSerialOverTheVirtualPlant) {
  const fs::path d = "/tmp/aslpd_hil_run_sim_can";
  fs::remove_all(d);
  fs::create_directories(d);
  // The in-process example moved onto the bus (the sim protocol has no delay option).
  std::string cfg_text = slurp(std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial.yaml");
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"kind: in-process", "kind: sim-can"},
        // A generous reply timeout: the software-emulated VM under load stalls for
        // over 0.5 s at times (it does not change the numbers, only when to give up).
        {"  actuation_delay_ticks: 0",
         std::string("  bus: { interface: ") + iface() + ", reply_timeout_s: 10 }"},
        {"rate_hz: 4000", "rate_hz: 1000"},
        {"iterations: 9", "iterations: 3"},
        {"trace_iterations: [0, 6, 8]", "trace_iterations: []"}}) {
    const auto at = cfg_text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    cfg_text.replace(at, from.size(), to);
  }
  std::ofstream(d / "sim-can.yaml") << cfg_text;
  Outcome rep{};
  {
    Drives plant(std::vector<std::string>{"--robot", "serial"});
    ASSERT_GT(plant.pid(), 0);
    rep = run({ASLPD_CLI, "reproduce", "serial", "--backend", "sim-can", "--iface", iface(),
               "--rate-hz", "1000", "--iterations", "3", "--reply-timeout-s", "10", "--out",
               (d / "rep").string()},
              d, "reproduce");
  }
  ASSERT_EQ(rep.code, 0) << rep.err;
  Outcome cfg{};
  {
    Drives plant(std::vector<std::string>{"--robot", "serial"});
    ASSERT_GT(plant.pid(), 0);
    cfg = run({ASLPD_CLI, "run", (d / "sim-can.yaml").string(), "--out", (d / "run").string()}, d,
              "run");
  }
  ASSERT_EQ(cfg.code, 0) << cfg.err;
  const std::string a = slurp(d / "run" / "iterations.csv");
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 3 * 2);
  EXPECT_EQ(a, slurp(d / "rep" / "iterations.csv"));
  EXPECT_NE(cfg.out.find("sim-can: "), std::string::npos) << cfg.out;  // over the bus
}

}  // namespace
