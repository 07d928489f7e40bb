// Shared by the HIL tests (tests/hil): the CAN interface they run on, spawning the `aslpd`
// CLI and other programs with their output in files, waiting for them, and the virtual plant
// process (`aslpd plant`) started and waited for until it says it is serving: never a fixed
// sleep, because the sim protocol does not retransmit (a first frame sent before the plant
// listens is lost and costs the whole reply timeout; seen in a loaded VM).
// Test code only: allocates, blocks, polls files.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "aslpd/socketcan/socket.hpp"

extern char** environ;

namespace aslpd::hil {

// The interface under test: $ASLPD_VCAN_IFACE, else vcan0.
inline const char* iface() {
  const char* e = std::getenv("ASLPD_VCAN_IFACE");
  return e != nullptr ? e : "vcan0";
}

// Steady clock, seconds.
inline double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Calls done() every period_ms until it holds (true) or timeout_s has passed (false).
template <class Done>
bool poll_until(Done done, double timeout_s, int period_ms = 10) {
  const double until = now_s() + timeout_s;
  while (now_s() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(period_ms));
  }
  return false;
}

// The whole file ("" when it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

#ifdef ASLPD_SOURCE_DIR
// examples/paper-serial-cia402-real-arm.yaml as written, but on the runner's interface and
// with `iterations` iterations, into `path`. "" when written, else the line of the example
// that was not found (the example changed: the caller's assertion names the line).
inline std::string write_real_arm_example(const std::string& path, int iterations) {
  std::string example =
      slurp(std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial-cia402-real-arm.yaml");
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"interface: vcan0",
                                            std::string("interface: ") + iface()},
        {"  iterations: 9", "  iterations: " + std::to_string(iterations)}}) {
    const auto at = example.find(from);
    if (at == std::string::npos) return from;
    example.replace(at, from.size(), to);
  }
  std::ofstream(path) << example;
  return "";
}
#endif

// Starts args[0] (searched on PATH) with args; stdout into out_file and stderr into err_file
// (empty: inherited; the same name for both: one file with both). -1 when it cannot start.
inline pid_t spawn(const std::vector<std::string>& args, const std::string& out_file = {},
                   const std::string& err_file = {}) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  constexpr int kFlags = O_WRONLY | O_CREAT | O_TRUNC;
  if (!out_file.empty()) posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), kFlags, 0644);
  if (!err_file.empty()) {
    if (err_file == out_file) {
      posix_spawn_file_actions_adddup2(&fa, 1, 2);
    } else {
      posix_spawn_file_actions_addopen(&fa, 2, err_file.c_str(), kFlags, 0644);
    }
  }
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

// Waits for pid to end: its exit code, 128 + signal when killed.
inline int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// The same within timeout_s; -1 when it did not end by then (it is SIGKILLed and reaped).
inline int wait_exit(pid_t pid, double timeout_s) {
  const double until = now_s() + timeout_s;
  for (;;) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    if (now_s() > until) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// Polls path until it holds one of lines (true), or timeout_s passed, or pid (when > 0) ended
// (false).
inline bool wait_for_line(const std::string& path, std::initializer_list<const char*> lines,
                          double timeout_s, pid_t pid = -1) {
  const double until = now_s() + timeout_s;
  for (;;) {
    const std::string text = slurp(path);
    for (const char* l : lines) {
      if (text.find(l) != std::string::npos) return true;
    }
    if (now_s() > until) return false;
    if (pid > 0) {  // ended (a zombie, not reaped: WNOWAIT leaves that to wait_exit)?
      siginfo_t info{};
      if (waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) != 0 ||
          info.si_pid != 0) {
        return false;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// Records every frame on the bus with its arrival time (steady clock, s) on a thread of its
// own, from construction to destruction.
class Monitor {
 public:
  struct Rec {
    double t_s;
    hal::CanFrame f;
  };
  Monitor() {
    socketcan::Options o{};
    o.receive_buffer_bytes = 4 << 20;
    ok_ = sock_.open(iface(), o) == socketcan::Status::kOk;
    th_ = std::thread([this] {
      hal::CanFrame f{};
      while (!stop_) {
        const socketcan::Status st = sock_.receive(f, sock_.ops().monotonic_ns() + 20'000'000);
        if (st == socketcan::Status::kTimeout) idle_.fetch_add(1);
        if (st != socketcan::Status::kOk) continue;
        const double t = now_s();
        std::lock_guard<std::mutex> l(m_);
        recs_.push_back({t, f});
      }
    });
  }
  ~Monitor() {
    stop_ = true;
    th_.join();
  }
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;
  bool ok() const { return ok_; }
  std::vector<Rec> snapshot() {
    std::lock_guard<std::mutex> l(m_);
    return recs_;
  }
  // Waits until pred(frame) holds for some frame, up to timeout_s.
  template <class P>
  bool wait_for(P pred, double timeout_s) {
    return poll_until(
        [&] {
          std::lock_guard<std::mutex> l(m_);
          for (const Rec& r : recs_) {
            if (pred(r.f)) return true;
          }
          return false;
        },
        timeout_s);
  }
  // Waits until every frame sent before the call is recorded: the reader found its socket
  // empty after the call (a frame on vcan is in every receiver's queue when send returns).
  // The second empty read counts: the first may have begun before the call.
  bool drain(double timeout_s = 30.0) {
    const std::uint64_t c0 = idle_.load();
    return poll_until([&] { return idle_.load() >= c0 + 2; }, timeout_s, 2);
  }

 private:
  socketcan::Socket sock_;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> idle_{0};  // receives that timed out on an empty socket
  std::mutex m_;
  std::vector<Rec> recs_;
  std::thread th_;
};

#ifdef ASLPD_CLI
// A virtual plant process: `aslpd plant --iface <iface> <options...>` with its stderr (where
// it logs) in log_file, started and waited for until its start-up line ("aslpd plant: serving
// on", sim protocol; "virtual CiA 402 drive(s) on", cia402: each printed once its socket is
// bound, tools/aslpd/cmd_plant.cpp, so no frame sent after it is lost). Stopped with
// SIGTERM by stop() or the destructor; its log then goes to this process's stderr.
class Plant {
 public:
  static constexpr double kStartTimeoutS = 30.0;  // a loaded VM takes seconds to exec

  explicit Plant(std::vector<std::string> options = {"--protocol", "cia402", "--nodes", "1,2"},
                 std::string log_file = {})
      : log_(std::move(log_file)) {
    if (log_.empty()) {
      log_ = "/tmp/aslpd_hil_plant_" + std::to_string(getpid()) + "_" + std::to_string(++count_) +
             ".log";
    }
    std::vector<std::string> a = {ASLPD_CLI, "plant", "--iface", iface()};
    a.insert(a.end(), options.begin(), options.end());
    pid_ = spawn(a, {}, log_);
    if (pid_ <= 0) return;
    ready_ = wait_for_line(log_, {"aslpd plant: serving on", "virtual CiA 402 drive(s) on"},
                           kStartTimeoutS, pid_);
  }
  ~Plant() { stop(); }
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  // -1 when it could not start.
  pid_t pid() const { return pid_; }
  // It printed its start-up line within kStartTimeoutS.
  bool ready() const { return ready_; }
  const std::string& log() const { return log_; }

  // SIGTERM, then its exit code (128 + signal; -1: SIGKILLed after timeout_s). Once.
  int stop(double timeout_s = 30.0) {
    if (pid_ <= 0) return exit_code_;
    kill(pid_, SIGTERM);
    exit_code_ = wait_exit(pid_, timeout_s);
    pid_ = -1;
    std::fprintf(stderr, "%s", slurp(log_).c_str());
    return exit_code_;
  }

 private:
  pid_t pid_ = -1;
  bool ready_ = false;
  int exit_code_ = -1;
  std::string log_;
  static inline int count_ = 0;
};
#endif

}  // namespace aslpd::hil
