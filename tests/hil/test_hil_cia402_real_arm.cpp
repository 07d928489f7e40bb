// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh): the
// real-arm path of issue 5 over CiA 402. `aslpd reproduce serial --backend cia402
// --run-up 1 --run-out 1 --return-move` against two virtual drives (`aslpd plant --protocol
// cia402`, its own process) that are never reset: the master preloads the holding torque
// before "enable operation", and every iteration starts settled at the task's start after
// the return move. A monitor socket records the bus; its checks decode the frames by hand.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "aslpd/socketcan/socket.hpp"

extern char** environ;

namespace aslpd {
namespace {

const char* iface() {
  const char* e = std::getenv("ASLPD_VCAN_IFACE");
  return e != nullptr ? e : "vcan0";
}

// stdout and stderr of the child into out_file (when given).
pid_t spawn(const std::vector<std::string>& args, const char* out_file = nullptr) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (out_file != nullptr) {
    posix_spawn_file_actions_addopen(&fa, 1, out_file, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
  }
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

class Plant {
 public:
  Plant() {
    pid_ =
        spawn({ASLPD_CLI, "plant", "--iface", iface(), "--protocol", "cia402", "--nodes", "1,2"});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  ~Plant() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      wait_exit(pid_);
    }
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
};

// Records every frame on the bus.
class Monitor {
 public:
  Monitor() {
    socketcan::Options o{};
    o.receive_buffer_bytes = 4 << 20;
    ok_ = sock_.open(iface(), o) == socketcan::Status::kOk;
    th_ = std::thread([this] {
      socketcan::Frame f{};
      while (!stop_) {
        if (sock_.receive(f, sock_.ops().monotonic_ns() + 20'000'000) != socketcan::Status::kOk) {
          continue;
        }
        std::lock_guard<std::mutex> l(m_);
        recs_.push_back(f);
      }
    });
  }
  ~Monitor() {
    stop_ = true;
    th_.join();
  }
  bool ok() const { return ok_; }
  std::vector<socketcan::Frame> snapshot() {
    std::lock_guard<std::mutex> l(m_);
    return recs_;
  }

 private:
  socketcan::Socket sock_;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  std::mutex m_;
  std::vector<socketcan::Frame> recs_;
  std::thread th_;
};

// An expedited SDO download (client -> server, 0x600 + node) of index:sub, decoded by hand.
bool sdo_write_of(const socketcan::Frame& f, std::uint32_t node, int index, int sub) {
  return f.id == 0x600 + node && f.len == 8 && (f.data[0] & 0xE3) == 0x23 &&
         (f.data[1] | (f.data[2] << 8)) == index && f.data[3] == sub;
}
int sdo_value16(const socketcan::Frame& f) {
  return static_cast<std::int16_t>(f.data[4] | (f.data[5] << 8));
}

TEST(HilCia402RealArm, PreloadAtEnableAndEveryIterationStartsSettledWithoutAReset) {
  Monitor mon;
  ASSERT_TRUE(mon.ok()) << "no " << iface();
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  const std::string log = "/tmp/aslpd_hil_cia402_real_arm.log";
  const pid_t cli =
      spawn({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
             "--rate-hz", "1000", "--iterations", "2", "--run-up", "1", "--run-out", "1",
             "--return-move", "--out", "/tmp/aslpd_hil_cia402_real_arm"},
            log.c_str());
  ASSERT_GT(cli, 0);
  const int rc = wait_exit(cli);
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string out = ss.str();
  ASSERT_EQ(rc, 0) << out;
  std::printf("%s", out.c_str());

  const auto recs = mon.snapshot();
  // Preload: per node, the last 0x6071 write before the enable-operation controlword
  // (0x6040 = 0x000F) holds the arm where it booted, both links horizontal:
  // G1 = (10 * 0.5 + 5 * 1) 9.81 + 5 * 0.25 * 9.81 = 110.3625 N m -> 552 steps of 0.2 N m,
  // G2 = 12.2625 N m -> 61 steps.
  for (std::uint32_t node : {1u, 2u}) {
    int preload = -100000;
    bool enabled = false;
    for (const auto& f : recs) {
      if (sdo_write_of(f, node, 0x6071, 0)) preload = sdo_value16(f);
      if (sdo_write_of(f, node, 0x6040, 0) && sdo_value16(f) == 0x000F) {
        enabled = true;
        break;
      }
    }
    ASSERT_TRUE(enabled) << "node " << node << " never enabled";
    EXPECT_EQ(preload, node == 1 ? 552 : 61) << "node " << node;
  }
  // No simulation reset on the wire (object 0x2F00): the arm was brought back, not reset.
  int resets = 0;
  for (const auto& f : recs) {
    resets +=
        (f.id == 0x601 || f.id == 0x602) && f.len == 8 && f.data[1] == 0x00 && f.data[2] == 0x2F;
  }
  EXPECT_EQ(resets, 0);
  // Every iteration starts settled: the CLI's "return move" line per iteration.
  int moves = 0;
  std::size_t at = 0;
  while ((at = out.find("return move:", at)) != std::string::npos) {
    const std::size_t e = out.find("start |q-q0| ", at);
    ASSERT_NE(e, std::string::npos);
    double q_err = 1.0, v_err = 1.0;
    ASSERT_EQ(std::sscanf(out.c_str() + e, "start |q-q0| %lf rad, |q'| %lf", &q_err, &v_err), 2);
    EXPECT_LE(q_err, 2e-3) << out.substr(at, 120);
    EXPECT_LE(v_err, 1e-2) << out.substr(at, 120);
    ++moves;
    at = e;
  }
  EXPECT_EQ(moves, 2);
}

}  // namespace
}  // namespace aslpd
