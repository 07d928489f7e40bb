// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh):
// `aslpd run examples/paper-serial-cia402.yaml` against the virtual drives (`aslpd plant
// --protocol cia402 --nodes 1,2`, its own process) writes the same iterations.csv, byte for
// byte, as `aslpd reproduce serial --backend cia402` with the same settings: the
// configuration file reaches the drives exactly as the built-in drive configuration does.
// The same for a sim-can configuration against `aslpd plant` (sim protocol), and for the
// real-arm example (run-up, return move, brakes) against `reproduce serial --run-up 1
// --run-out 1 --return-move`, with a monitor socket that sees no simulation reset (0x2F00).
// Both programs run as a user runs them; a fresh plant process for each.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/can.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <cerrno>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hil_support.hpp"

namespace {

namespace fs = std::filesystem;

using aslpd::hil::iface;
using aslpd::hil::slurp;
using aslpd::hil::spawn;
using aslpd::hil::wait_exit;
using aslpd::hil::write_real_arm_example;
// The virtual plant process, waited for until it serves (tests/hil/hil_support.hpp): two
// virtual CiA 402 drives with the default resolutions (200 N m rated, 2^20 increments,
// 0x606C in increments/s), the drives of the example and of `reproduce serial --backend
// cia402`; or any other `aslpd plant` (e.g. {"--robot", "serial"}: the sim protocol).
using Drives = aslpd::hil::Plant;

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

// Records every frame on the bus: a raw CAN socket of its own (plain PF_CAN, decoded by
// hand below), read by a thread until destroyed.
class Monitor {
 public:
  Monitor() {
    fd_ = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (fd_ < 0) return;
    frames_.reserve(1 << 18);  // no reallocation while the reader holds the lock
    // A buffer for seconds of the bus (~100 000 frames in a 21 s run), so a monitor thread
    // the VM does not schedule for a while drops nothing. SO_RCVBUF first (capped at
    // rmem_max, ~200 KB by default: a few hundred frames), then SO_RCVBUFFORCE (root, as in
    // the VM: beyond rmem_max). The other order let SO_RCVBUF cap the forced size again: CI
    // saw 2119 frames dropped.
    int rcvbuf = 16 << 20;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf);
    int ovfl = 1;  // the kernel counts frames dropped for a full receive queue
    setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &ovfl, sizeof ovfl);
    timeval tv{0, 20000};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex(iface()));
    if (addr.can_ifindex == 0 || bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      close(fd_);
      fd_ = -1;
      return;
    }
    th_ = std::thread([this] {
      while (!stop_) {
        can_frame f{};
        char control[CMSG_SPACE(sizeof(std::uint32_t))];
        iovec iov{&f, sizeof f};
        msghdr msg{};
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control;
        msg.msg_controllen = sizeof control;
        const ssize_t got = recvmsg(fd_, &msg, 0);
        if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) idle_.fetch_add(1);  // 20 ms
        if (got != static_cast<ssize_t>(sizeof f)) continue;
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
          if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
            std::uint32_t dropped = 0;
            std::memcpy(&dropped, CMSG_DATA(c), sizeof dropped);
            dropped_ = dropped;
          }
        }
        std::lock_guard<std::mutex> l(m_);
        frames_.push_back(f);
      }
    });
  }
  ~Monitor() {
    stop_ = true;
    if (th_.joinable()) th_.join();
    if (fd_ >= 0) close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  // The receive buffer the kernel granted (getsockopt: twice the size asked, bookkeeping in).
  int receive_buffer_bytes() const {
    int v = 0;
    socklen_t len = sizeof v;
    return getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &v, &len) == 0 ? v : -1;
  }
  std::uint32_t dropped() const { return dropped_; }
  // Waits until every frame sent before the call is recorded (as hil::Monitor::drain).
  bool drain(double timeout_s = 30.0) {
    const std::uint64_t c0 = idle_.load();
    return aslpd::hil::poll_until([&] { return idle_.load() >= c0 + 2; }, timeout_s, 2);
  }
  std::vector<can_frame> snapshot() {
    std::lock_guard<std::mutex> l(m_);
    return frames_;
  }

 private:
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint32_t> dropped_{0};
  std::atomic<std::uint64_t> idle_{0};  // receives that timed out on an empty socket
  std::mutex m_;
  std::vector<can_frame> frames_;
  std::thread th_;
};

// An expedited SDO download (client -> server, 0x600 + node) of index:sub.
bool sdo_write_of(const can_frame& f, std::uint32_t node, int index, int sub) {
  return f.can_id == 0x600 + node && f.can_dlc == 8 && (f.data[0] & 0xE3) == 0x23 &&
         (f.data[1] | (f.data[2] << 8)) == index && f.data[3] == sub;
}
std::int32_t sdo_value(const can_frame& f) {
  return static_cast<std::int32_t>(f.data[4] | (f.data[5] << 8) | (f.data[6] << 16) |
                                   (static_cast<std::uint32_t>(f.data[7]) << 24));
}
// Any SDO request to the simulation-reset object 0x2F00 (whatever sub-index or size).
int simulation_resets(const std::vector<can_frame>& frames) {
  int n = 0;
  for (const can_frame& f : frames) {
    n += f.can_id > 0x600 && f.can_id <= 0x67F && f.can_dlc == 8 && f.data[1] == 0x00 &&
         f.data[2] == 0x2F;
  }
  return n;
}

TEST(HilRunConfig, RealArmExampleEqualsReproduceSerialReturnMoveWithoutASimulationReset) {
  const fs::path d = "/tmp/aslpd_hil_run_real_arm";
  fs::remove_all(d);
  fs::create_directories(d);
  // The example as written, on the runner's interface, two iterations (each 7 s of task and
  // a 2-3 s return move: ~20 000 SYNCs per program in the emulated VM).
  ASSERT_EQ(write_real_arm_example((d / "real-arm.yaml").string(), 2), "")
      << "line not in the example";

  // The detector first: a run that resets between iterations is seen doing so.
  {
    Monitor mon;
    ASSERT_TRUE(mon.ok()) << "no " << iface();
    Drives drives;
    ASSERT_TRUE(drives.ready()) << slurp(drives.log());
    const Outcome reset =
        run({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
             "--rate-hz", "1000", "--iterations", "1", "--out", (d / "reset").string()},
            d, "reset");
    ASSERT_EQ(reset.code, 0) << reset.err;
    ASSERT_TRUE(mon.drain()) << "the monitor did not catch up with the bus";
    EXPECT_GT(simulation_resets(mon.snapshot()), 0);
  }

  const auto t0 = std::chrono::steady_clock::now();
  Outcome rep{};
  {
    Drives drives;
    ASSERT_TRUE(drives.ready()) << slurp(drives.log());
    rep = run({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
               "--rate-hz", "1000", "--iterations", "2", "--run-up", "1", "--run-out", "1",
               "--return-move", "--out", (d / "rep").string()},
              d, "reproduce");
  }
  ASSERT_EQ(rep.code, 0) << rep.err;
  const auto t1 = std::chrono::steady_clock::now();
  Outcome cfg{};
  std::vector<can_frame> frames;
  std::uint32_t dropped = 0;
  {
    Monitor mon;
    ASSERT_TRUE(mon.ok()) << "no " << iface();
    // Root (the VM): the forced size, not rmem_max's cap (seconds of the bus, see Monitor).
    if (geteuid() == 0) {
      EXPECT_GE(mon.receive_buffer_bytes(), 16 << 20);
    }
    Drives drives;
    ASSERT_TRUE(drives.ready()) << slurp(drives.log());
    cfg = run({ASLPD_CLI, "run", (d / "real-arm.yaml").string(), "--out", (d / "run").string()}, d,
              "run");
    ASSERT_TRUE(mon.drain()) << "the monitor did not catch up with the bus";
    frames = mon.snapshot();
    dropped = mon.dropped();
  }
  const auto t2 = std::chrono::steady_clock::now();
  ASSERT_EQ(cfg.code, 0) << cfg.err;
  const std::string a = slurp(d / "run" / "iterations.csv");
  EXPECT_EQ(std::count(a.begin(), a.end(), '\n'), 1 + 2 * 2);  // header + 2 iterations x 2 joints
  EXPECT_EQ(a, slurp(d / "rep" / "iterations.csv"));
  // The master's brakes put 0x60FE:01 into RPDO1 (issue 14, brake_pdo.cpp): 4 bytes, 40 bits
  // more per drive and cycle than the 515 of paper-serial-cia402.yaml.
  EXPECT_NE(cfg.out.find("cia402: bus load 595 bits per cycle"), std::string::npos) << cfg.out;

  // On the wire: the monitor saw the whole run (no frame dropped), and no 0x2F00 in it.
  EXPECT_EQ(dropped, 0u);
  EXPECT_GT(frames.size(), 40000u);  // ~20 000 SYNCs, their TPDOs and RPDOs
  EXPECT_EQ(simulation_resets(frames), 0);
  for (std::uint32_t node : {1u, 2u}) {
    // Preload before "enable operation" (0x6040 = 0x000F): the holding torque where the arm
    // booted, both links horizontal (G1 = 110.3625 N m -> 552, G2 = 12.2625 N m -> 61 steps
    // of 0.2 N m, docs/cia402.md).
    int preload = -100000;
    std::size_t enabled_at = frames.size();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (sdo_write_of(frames[i], node, 0x6071, 0))
        preload = static_cast<std::int16_t>(sdo_value(frames[i]));
      if (sdo_write_of(frames[i], node, 0x6040, 0) && (sdo_value(frames[i]) & 0xFFFF) == 0x000F) {
        enabled_at = i;
        break;
      }
    }
    ASSERT_LT(enabled_at, frames.size()) << "node " << node << " never enabled";
    EXPECT_EQ(preload, node == 1 ? 552 : 61) << "node " << node;
    // The brake (0x60FE:1 bit 0) under the master: set before enable, released after it,
    // set again at the end (before the power stage went off).
    std::vector<std::pair<std::size_t, std::int32_t>> brake;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (sdo_write_of(frames[i], node, 0x60FE, 1)) brake.emplace_back(i, sdo_value(frames[i]));
    }
    ASSERT_GE(brake.size(), 3u) << "node " << node;
    EXPECT_LT(brake.front().first, enabled_at) << "node " << node;
    EXPECT_EQ(brake.front().second & 1, 1) << "node " << node;
    bool released_after_enable = false;
    for (const auto& [at, value] : brake)
      released_after_enable |= at > enabled_at && (value & 1) == 0;
    EXPECT_TRUE(released_after_enable) << "node " << node;
    EXPECT_EQ(brake.back().second & 1, 1) << "node " << node;
  }
  // A return move before each iteration, reported as `reproduce serial` reports it.
  int moves = 0;
  for (auto at = cfg.out.find("     return move: "); at != std::string::npos;
       at = cfg.out.find("     return move: ", at + 1)) {
    const std::string line = cfg.out.substr(at, cfg.out.find('\n', at) - at);
    EXPECT_NE(rep.out.find(line), std::string::npos) << line;
    ++moves;
  }
  EXPECT_EQ(moves, 2) << cfg.out;
  std::printf(
      "reproduce serial --backend cia402 --return-move: %.1f s; run %s: %.1f s; %zu frames\n%s",
      std::chrono::duration<double>(t1 - t0).count(), "examples/paper-serial-cia402-real-arm.yaml",
      std::chrono::duration<double>(t2 - t1).count(), frames.size(), a.c_str());
  std::printf("%s", cfg.out.c_str());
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
    ASSERT_TRUE(drives.ready()) << slurp(drives.log());
    rep = run({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
               "--rate-hz", "1000", "--iterations", "9", "--out", (d / "rep").string()},
              d, "reproduce");
  }
  ASSERT_EQ(rep.code, 0) << rep.err;
  const auto t1 = std::chrono::steady_clock::now();
  Outcome cfg{};
  {
    Drives drives;
    ASSERT_TRUE(drives.ready()) << slurp(drives.log());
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
    ASSERT_TRUE(plant.ready()) << slurp(plant.log());
    rep = run(
        {ASLPD_CLI, "reproduce", "serial", "--backend", "sim-can", "--iface", iface(), "--rate-hz",
         "1000", "--iterations", "3", "--reply-timeout-s", "10", "--out", (d / "rep").string()},
        d, "reproduce");
  }
  ASSERT_EQ(rep.code, 0) << rep.err;
  Outcome cfg{};
  {
    Drives plant(std::vector<std::string>{"--robot", "serial"});
    ASSERT_TRUE(plant.ready()) << slurp(plant.log());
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
