// The fault matrix (issue 9; table in docs/reliability.md), HIL over a real vcan0 through
// tools/vm/with-vcan.sh: `aslpd reproduce serial --backend cia402` (the controller, its own
// process) against `aslpd plant --protocol cia402 --nodes 1,2` (the virtual drives). Each
// row injects one fault during iteration 3 (the 4th) and states its expected outcome. A
// monitor socket records every frame with its arrival time; the checks decode the frames by
// hand from CiA 301/402:
//   SYNC 0x080 DLC 0; EMCY 0x080+n DLC 8 (code LE, error register); TPDO1 0x180+n (0x6064
//   position i32, 0x606C velocity i32); RPDO1 0x200+n (controlword u16, torque i16; quick
//   stop = 0x0002, enable operation = 0x000F); TPDO2 0x280+n statusword (fault bit 3:
//   0x0208 fault, 0x0240 switch on disabled); SDO 0x600+n / 0x580+n (download 2 bytes
//   0x2B, reply 0x60, abort 0x80 + code); heartbeat 0x700+n (0x00 boot-up, 0x05 operational).
// Iterations are told apart by the virtual plant's reset (SDO 0x601 [2F 00 2F 03 01 ..]);
// "cycle k" of an iteration is the k-th SYNC after it (SYNC 0 first).
// Short runs: 250 Hz (1250 SYNCs per 5 s iteration), injections at cycle 400 of iteration 3.
#include <gtest/gtest.h>
#include <net/if.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <ostream>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "aslpd/profile/profile.hpp"
#include "aslpd/socketcan/socket.hpp"
#include "hil_support.hpp"

namespace aslpd {
namespace {

constexpr int kIterationTicks = 1250;       // 5 s at 250 Hz
constexpr int kAt = 400;                    // injection cycle in iteration 3
constexpr double kRpdoDeadlineS = 2.0;      // paper_cia402_config(): 0x1400:5
constexpr double kHeartbeatTimeoutS = 3.0;  // paper_cia402_config(): drive heartbeat consumer
constexpr std::uint64_t kFaultStep = 3 * kIterationTicks + kAt;  // plant steps before the fault

using hil::iface;
using hil::now_s;
using hil::slurp;
using hil::wait_exit;

// stdout to /dev/null, stderr into stderr_file.
pid_t spawn(const std::vector<std::string>& args, const std::string& stderr_file) {
  return hil::spawn(args, "/dev/null", stderr_file);
}

// IFF_UP on or off (needs CAP_NET_ADMIN: root in the VM).
bool set_link(bool up) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return false;
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", iface());
  bool ok = ::ioctl(fd, SIOCGIFFLAGS, &ifr) == 0;
  if (ok) {
    ifr.ifr_flags = static_cast<short>(up ? (ifr.ifr_flags | IFF_UP) : (ifr.ifr_flags & ~IFF_UP));
    ok = ::ioctl(fd, SIOCSIFFLAGS, &ifr) == 0;
  }
  ::close(fd);
  return ok;
}

// Any SDO download to the virtual plant's reset object 0x2F00 (sub 1/2: initial state as
// REAL32, 0x23; sub 3 = 1: reset, 0x2F): the first one after a SYNC starts an iteration.
// (Several frames per reset, so one frame lost by the monitor does not lose an iteration.)
bool is_reset(const hal::CanFrame& f) {
  return (f.id == 0x601 || f.id == 0x602) && f.len == 8 &&
         (f.data[0] == 0x2F || f.data[0] == 0x23) && f.data[1] == 0x00 && f.data[2] == 0x2F;
}
bool is_sync(const hal::CanFrame& f) {
  return f.id == 0x080 && f.len == 0;
}
bool is_rpdo(const hal::CanFrame& f, std::uint32_t node, std::uint16_t cw) {
  return f.id == 0x200 + node && f.len == 4 && (f.data[0] | (f.data[1] << 8)) == cw;
}
bool is_emcy(const hal::CanFrame& f, std::uint32_t node, std::uint16_t code) {
  return f.id == 0x080 + node && f.len == 8 && (f.data[0] | (f.data[1] << 8)) == code;
}
bool is_statusword(const hal::CanFrame& f, std::uint32_t node, std::uint16_t sw) {
  return f.id == 0x280 + node && f.len == 2 && (f.data[0] | (f.data[1] << 8)) == sw;
}
std::int32_t tpdo_position(const hal::CanFrame& f) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(f.data[0]) |
                                   (static_cast<std::uint32_t>(f.data[1]) << 8) |
                                   (static_cast<std::uint32_t>(f.data[2]) << 16) |
                                   (static_cast<std::uint32_t>(f.data[3]) << 24));
}

// Every frame on the bus with its arrival time; counts resets and SYNCs as they come so a
// row can inject at "iteration 3, cycle 400" while the run goes on.
class Monitor {
 public:
  struct Rec {
    double t_s;
    hal::CanFrame f;
    int iteration;  // resets seen before this frame, minus one (-1: bring-up)
    int cycle;      // SYNCs of this iteration up to and including this frame, minus one
  };
  Monitor() {
    // Root in the VM: let the monitor's socket buffer hold a few seconds of the bus (the
    // default rmem_max caps SO_RCVBUF near 200 KB, ~1000 frames); failure is harmless.
    if (std::FILE* f = std::fopen("/proc/sys/net/core/rmem_max", "w")) {
      std::fputs("16777216", f);
      std::fclose(f);
    }
    recs_.reserve(1 << 18);
    socketcan::Options o{};
    o.receive_buffer_bytes = 4 << 20;
    ok_ = sock_.open(iface(), o) == socketcan::Status::kOk;
    th_ = std::thread([this] {
      hal::CanFrame f{};
      while (!stop_) {
        const socketcan::Status s = sock_.receive(f, sock_.ops().monotonic_ns() + 20'000'000);
        if (s == socketcan::Status::kTimeout) {
          idle_.fetch_add(1);
          continue;
        }
        if (s != socketcan::Status::kOk) {  // interface down: wait for it to come back
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
          continue;
        }
        if (f.is_error()) continue;
        // The kernel's receive stamp (SO_TIMESTAMPNS: when the frame entered the socket
        // layer, on vcan the sender's send time), not this thread's wake-up: intervals
        // between frames are then free of the VM's scheduling latency.
        const double t = f.rx_time_ns != 0 ? 1e-9 * static_cast<double>(f.rx_time_ns) : now_s();
        std::lock_guard<std::mutex> l(m_);
        if (is_reset(f) && !in_reset_) {
          ++resets_;
          cycle_ = -1;
          in_reset_ = true;
        }
        if (is_sync(f)) in_reset_ = false;
        if (is_sync(f) && resets_ > 0) ++cycle_;
        recs_.push_back({t, f, resets_ - 1, cycle_});
        dropped_.store(sock_.counters().rx_dropped);
        at_ = (static_cast<long>(resets_ - 1) << 20) + cycle_;
      }
    });
  }
  ~Monitor() {
    stop_ = true;
    th_.join();
  }
  bool ok() const { return ok_; }
  std::uint64_t dropped() const { return dropped_.load(); }
  std::vector<Rec> snapshot() {
    std::lock_guard<std::mutex> l(m_);
    return recs_;
  }
  // Waits until every frame sent before the call is recorded (as hil::Monitor::drain): the
  // second receive to time out on an empty socket after the call.
  bool drain(double timeout_s = 30.0) {
    const std::uint64_t c0 = idle_.load();
    return hil::poll_until([&] { return idle_.load() >= c0 + 2; }, timeout_s, 2);
  }
  // Waits until the run reaches cycle `c` of iteration `it`.
  bool wait_cycle(int it, int c, double timeout_s) {
    return hil::poll_until([&] { return at_.load() >= (static_cast<long>(it) << 20) + c; },
                           timeout_s, 1);
  }
  template <class P>
  bool wait_for(P pred, double timeout_s) {
    return hil::poll_until(
        [&] {
          std::lock_guard<std::mutex> l(m_);
          for (const Rec& r : recs_) {
            if (pred(r)) return true;
          }
          return false;
        },
        timeout_s);
  }

 private:
  socketcan::Socket sock_;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  std::mutex m_;
  std::vector<Rec> recs_;
  int resets_ = 0;
  int cycle_ = -1;
  bool in_reset_ = false;
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> idle_{0};
  std::atomic<long> at_{-1};
  std::thread th_;
};

enum class Act { kNone, kSigkill, kSigstop, kLinkDown, kFlood, kDuplicate };

struct Row {
  const char* name;
  std::vector<std::string> plant_args;  // fault injection in the virtual drives
  Act act;                              // or an action of the test at iteration 3, cycle 400
  int iterations;
  int exit_code;
  const char* cause;      // regex over the controller's stderr ("" for none)
  bool controller_acts;   // false: killed/stalled/link down: the drives' watchdogs are the net
  int profile_iteration;  // the learned profile on disk afterwards (-1: none written)
};

void PrintTo(const Row& r, std::ostream* os) {
  *os << r.name;
}

std::vector<Row> rows() {
  const std::string step = std::to_string(kFaultStep);
  return {
      {"drive_fault",
       {"--fault", "fault", "--fault-node", "1", "--fault-step", step},
       Act::kNone,
       4,
       3,
       R"(drive 1 \(node 1, joint 1\): EMCY 0x2310 \(continuous over-current)",
       true,
       2},
      {"silent_tpdo",
       {"--fault", "silent-tpdo", "--fault-node", "2", "--fault-step", step},
       Act::kNone,
       4,
       3,
       R"(drive 2 \(node 2, joint 2\): TPDO of this SYNC missing)",
       true,
       2},
      {"silent_heartbeat",
       {"--fault", "silent-heartbeat", "--fault-node", "2", "--fault-step", step},
       Act::kNone,
       // Enough iterations that 3 s of wall clock pass after the injection even in a fast VM
       // (~2000 free-running cycles/s seen: 8 iterations ended 2.8 s after it); the fault
       // ends the run, so a slow VM runs no longer.
       24,
       3,
       R"(drive 2 \(node 2, joint 2\): heartbeat lost)",
       true,
       2},
      {"absurd_tpdo",
       {"--fault", "absurd-tpdo", "--fault-node", "1", "--fault-step", step},
       Act::kNone,
       4,
       3,
       R"(drive 1 \(node 1, joint 1\): implausible feedback: position step)",
       true,
       2},
      {"flood_wrong_length",
       {},
       Act::kFlood,
       4,
       3,
       R"(drive 1 \(node 1, joint 1\): frames of a wrong length on the drive's own ids \(id 0x181, 3 bytes\))",
       true,
       2},
      {"duplicate_node_2",
       {},
       Act::kDuplicate,
       // The second node is a process the test starts at cycle 400 of iteration 3; its boot-up
       // comes once it has exec'd and opened its socket: under ASan in the emulated VM, or on
       // a loaded host, iterations later, and possibly between two iterations. The run is long
       // enough (robust variant: bounded) that it lands inside the run wherever that is; the
       // fault ends the run, and the detection is checked against the boot-up's own place.
       60,
       3,
       R"(drive 2 \(node 2, joint 2\): boot-up during the run \(the drive rebooted, or a second node)",
       true,
       2},
      {"sigkill", {}, Act::kSigkill, 4, 128 + SIGKILL, "", false, 2},
      {"sigstop_sigcont",
       {},
       Act::kSigstop,
       4,
       3,
       R"((every drive: control loop stalled longer than the drives' RPDO deadline|EMCY 0x8250))",
       false,
       2},
      {"link_down_up", {}, Act::kLinkDown, 4, 3, R"(CAN interface down \(ENETDOWN\))", false, 2},
      // 0x6072 = 24690: the max-torque write of node 2, answered 0.7 s late (timeout 1 s; the
      // VM adds up to ~70 ms of scheduling latency per SDO round trip under load).
      {"slow_sdo",
       {"--fault", "slow-sdo", "--fault-node", "2", "--fault-sdo-index", "24690",
        "--fault-sdo-delay-ms", "700"},
       Act::kNone,
       1,
       0,
       "",
       true,
       0},
      {"sdo_abort",
       {"--fault", "sdo-abort", "--fault-node", "2", "--fault-sdo-index", "24690"},
       Act::kNone,
       1,
       2,
       R"(drive 2 \(node 2, joint 2\): SDO abort 0x08000020 \(data cannot be transferred or stored to the application\) writing 0x6072:00)",
       true,
       -2},
  };
}

// The iteration the controller aborted ("iteration J aborted at tick"), -1: none.
int aborted_iteration(const std::string& err) {
  std::smatch m;
  static const std::regex re(R"(iteration (\d+) aborted at tick)");
  return std::regex_search(err, m, re) ? std::stoi(m[1]) : -1;
}

// The controller's reported detection tick ("... at tick N; the feedforward of ...").
int reported_tick(const std::string& err) {
  std::smatch m;
  static const std::regex re(R"(at tick (\d+); the feedforward of iteration)");
  return std::regex_search(err, m, re) ? std::stoi(m[1]) : -1;
}

class FaultMatrix : public ::testing::TestWithParam<Row> {};

TEST_P(FaultMatrix, Row) {
  const Row& row = GetParam();
  Monitor mon;
  ASSERT_TRUE(mon.ok()) << "no " << iface();
  const std::string base = std::string("/tmp/aslpd_fm_") + row.name;
  const std::string log = base + ".log", prof = base + ".prf", out = base + "_out";
  std::remove(prof.c_str());
  std::remove((prof + ".prev").c_str());
  std::vector<double> seeded;  // sdo_abort: a profile from an earlier run must survive
  if (row.profile_iteration == -2) {
    profile::ProfileHeader h{};
    h.joints = 2;
    h.samples = kIterationTicks;
    h.rate_hz = 250.0;
    h.duration_s = 5.0;
    h.iteration = 7;
    seeded.assign(2 * kIterationTicks, 1.25);
    std::vector<unsigned char> scratch;
    std::string err;
    ASSERT_TRUE(profile::save_profile(prof, h, seeded, scratch, err)) << err;
  }
  std::vector<std::string> pa = {"--protocol", "cia402", "--nodes", "1,2"};
  pa.insert(pa.end(), row.plant_args.begin(), row.plant_args.end());
  hil::Plant plant(pa, base + "_plant.log");
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << slurp(plant.log());
  const double t_start = now_s();
  std::vector<std::string> ca = {ASLPD_CLI, "reproduce", "serial", "--backend", "cia402",
                                 "--iface", iface(), "--rate-hz", "250", "--iterations",
                                 std::to_string(row.iterations), "--out", out, "--profile", prof};
  // The heartbeat row waits 3 s of wall clock for the consumer timeout; the free-running loop
  // in a fast VM is iterations further by then, and the paper's law with the drives' one-period
  // delay at 250 Hz outgrows the torque limit from iteration 5 (docs/robust-learning.md). The
  // robust variant (gain bound + Q-filter) keeps the run bounded until the heartbeat fault.
  if (std::string(row.name) == "silent_heartbeat" || row.act == Act::kDuplicate) {
    ca.push_back("--robust");
  }
  const pid_t cli = spawn(ca, log);
  ASSERT_GT(cli, 0);
  pid_t extra = -1;
  if (row.act != Act::kNone) {
    EXPECT_TRUE(mon.wait_cycle(3, kAt, 240.0))
        << "the run never reached iteration 3, cycle " << kAt;
    switch (row.act) {
      case Act::kSigkill:
        kill(cli, SIGKILL);
        break;
      case Act::kSigstop:
        kill(cli, SIGSTOP);
        // Longer than the drives' RPDO deadline: wait for both drives to stop by themselves.
        mon.wait_for(
            [](const Monitor::Rec& r) { return r.iteration == 3 && is_emcy(r.f, 2, 0x8250); },
            10.0);
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        kill(cli, SIGCONT);
        break;
      case Act::kLinkDown:
        // `ip link set vcan0 down`, 1 s, `... up`, as the ioctl ip makes (SIOCSIFFLAGS):
        // spawning ip in the emulated VM takes seconds, the ioctl microseconds.
        EXPECT_TRUE(set_link(false));
        std::this_thread::sleep_for(std::chrono::milliseconds(1000));
        EXPECT_TRUE(set_link(true));
        break;
      case Act::kFlood: {
        // Wrong lengths on the drives' own ids: TPDO1 3 bytes, TPDO2 1, EMCY 4, heartbeat 0.
        socketcan::Socket tx;
        ASSERT_EQ(tx.open(iface()), socketcan::Status::kOk);
        const std::uint32_t ids[] = {0x181, 0x182, 0x281, 0x081, 0x701};
        const std::uint8_t lens[] = {3, 3, 1, 4, 0};
        for (int k = 0; k < 200; ++k) {
          hal::CanFrame f{};
          f.id = ids[k % 5];
          f.len = lens[k % 5];
          (void)tx.send(f, tx.ops().monotonic_ns() + 10'000'000);
          if (k % 5 == 4) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
        break;
      }
      case Act::kDuplicate:
        extra =
            spawn({ASLPD_CLI, "plant", "--iface", iface(), "--protocol", "cia402", "--nodes", "2"},
                  base + "_dup.log");
        break;
      case Act::kNone:
        break;
    }
  }
  const int rc = wait_exit(cli, 300.0);
  // Give the drives' watchdogs their deadline (+ margin) before the monitor is read.
  if (!row.controller_acts) {
    mon.wait_for([](const Monitor::Rec& r) { return r.iteration == 3 && is_emcy(r.f, 2, 0x8250); },
                 kRpdoDeadlineS + 3.0);
    mon.wait_for([](const Monitor::Rec& r) { return r.iteration == 3 && is_emcy(r.f, 1, 0x8250); },
                 1.0);
  }
  if (extra > 0) {
    kill(extra, SIGTERM);
    wait_exit(extra, 10.0);
  }
  plant.stop(10.0);
  // Everything the run, the drives and the second node sent, before it is read.
  EXPECT_TRUE(mon.drain()) << "the monitor did not catch up with the bus";
  const double run_s = now_s() - t_start;
  const std::string err = slurp(log);
  const auto recs = mon.snapshot();
  EXPECT_EQ(mon.dropped(), 0u) << "the monitor lost frames: cycle numbers would be off";

  EXPECT_EQ(rc, row.exit_code) << err;
  {
    // The controller's own account of the fault, for the record (docs/reliability.md).
    std::smatch m;
    if (std::regex_search(
            err, m,
            std::regex(R"(aslpd: [^:\n]*: ([^\n]*the feedforward of iteration \d+ is kept))"))) {
      std::printf("[%s] controller: %s\n", row.name, m[1].str().c_str());
    }
  }
  if (row.cause[0] != '\0') {
    EXPECT_TRUE(std::regex_search(err, std::regex(row.cause))) << err;
  }

  // The iteration the fault ended: 3, except the heartbeat row, whose 3 s wall-clock
  // consumer may outlast the rest of iteration 3 (its detection then falls in a later one),
  // and the duplicate-node row, whose second process may boot after iteration 3 ended.
  const int fault_it = row.controller_acts && row.exit_code == 3 ? aborted_iteration(err) : 3;
  if (row.controller_acts && row.exit_code == 3) {
    if (std::string(row.name) == "silent_heartbeat" || row.act == Act::kDuplicate) {
      EXPECT_GE(fault_it, 3) << err;
    } else {
      EXPECT_EQ(fault_it, 3) << err;
    }
  }
  // --- the learned profile of the last complete iteration is on disk and loads
  {
    profile::ProfileHeader h{};
    std::vector<double> samples;
    std::string why;
    const profile::ReadStatus st = profile::read_profile_file(prof, h, samples, why);
    ASSERT_EQ(st, profile::ReadStatus::kOk) << prof << ": " << why;
    if (row.profile_iteration == -2) {
      EXPECT_EQ(h.iteration, 7) << "a failed bring-up overwrote the profile";
      EXPECT_EQ(samples, seeded);
    } else {
      EXPECT_EQ(h.iteration,
                row.exit_code == 3 && row.controller_acts ? fault_it - 1 : row.profile_iteration);
      EXPECT_EQ(h.joints, 2u);
      EXPECT_EQ(h.samples, static_cast<std::uint64_t>(kIterationTicks));
      EXPECT_EQ(samples.size(), 2u * kIterationTicks);
      double peak = 0.0;
      for (double v : samples) peak = std::max(peak, std::abs(v));
      EXPECT_GT(peak, 1.0)
          << "the saved feedforward is empty";  // T^j of the paper's arm: tens of N m
    }
  }

  // --- bring-up rows
  if (std::string(row.name) == "slow_sdo") {
    // One request for 0x6072:00 to node 2 (no retry) and its reply 0.8 s later, inside the 1 s
    // timeout.
    int requests = 0;
    double t_req = 0.0, t_rep = 0.0;
    for (const auto& r : recs) {
      if (r.f.id == 0x602 && r.f.len == 8 && r.f.data[0] == 0x2B && r.f.data[1] == 0x72 &&
          r.f.data[2] == 0x60) {
        ++requests;
        t_req = r.t_s;
      }
      if (r.f.id == 0x582 && r.f.len == 8 && r.f.data[0] == 0x60 && r.f.data[1] == 0x72 &&
          r.f.data[2] == 0x60)
        t_rep = r.t_s;
    }
    EXPECT_EQ(requests, 1);
    EXPECT_GE(t_rep - t_req, 0.65);
    EXPECT_LT(t_rep - t_req, 1.0);
    std::printf(
        "[%s] SDO 0x6072 reply after %.3f s (timeout 1 s), %d request(s); exit %d; %.1f s\n",
        row.name, t_rep - t_req, requests, rc, run_s);
    return;
  }
  if (std::string(row.name) == "sdo_abort") {
    std::size_t abort_at = recs.size();
    for (std::size_t i = 0; i < recs.size(); ++i) {
      const auto& f = recs[i].f;
      if (f.id == 0x582 && f.len == 8 && f.data[0] == 0x80 && f.data[1] == 0x72 &&
          f.data[2] == 0x60 && f.data[4] == 0x20 && f.data[5] == 0x00 && f.data[6] == 0x00 &&
          f.data[7] == 0x08) {
        abort_at = i;
        break;
      }
    }
    ASSERT_LT(abort_at, recs.size()) << "no SDO abort on the bus";
    for (std::size_t i = abort_at; i < recs.size(); ++i) {
      EXPECT_FALSE(recs[i].f.id == 0x000 && recs[i].f.len == 2 && recs[i].f.data[0] == 0x01)
          << "NMT start after the abort";
      EXPECT_FALSE(is_sync(recs[i].f)) << "SYNC after the abort";
    }
    std::printf("[%s] bring-up refused, exit %d; %.1f s\n", row.name, rc, run_s);
    return;
  }

  // --- run rows: first frame of iteration 3 at cycle >= 0
  auto first = [&](auto pred, std::size_t from = 0) {
    for (std::size_t i = from; i < recs.size(); ++i) {
      if (recs[i].iteration == fault_it && recs[i].cycle >= 0 && pred(recs[i])) return i;
    }
    return recs.size();
  };
  const std::size_t n = recs.size();

  if (!row.controller_acts) {
    // The drives stop by themselves: EMCY 0x8250 (RPDO deadline) and fault, one deadline
    // after the last RPDO that reached them, measured on the monitor's clock.
    for (std::uint32_t node : {1u, 2u}) {
      double last_rpdo = 0.0;
      std::size_t emcy = n;
      for (std::size_t i = 0; i < n; ++i) {
        if (recs[i].f.id == 0x200 + node && recs[i].f.len == 4 && emcy == n)
          last_rpdo = recs[i].t_s;
        if (emcy == n && recs[i].iteration == 3 && is_emcy(recs[i].f, node, 0x8250)) emcy = i;
      }
      ASSERT_LT(emcy, n) << "node " << node << " did not stop by itself";
      const double after = recs[emcy].t_s - last_rpdo;
      EXPECT_GE(after, kRpdoDeadlineS) << "node " << node;
      EXPECT_LT(after, kRpdoDeadlineS + 0.5) << "node " << node;
      EXPECT_LT(
          first([&](const Monitor::Rec& r) { return is_statusword(r.f, node, 0x0208); }, emcy), n)
          << node;
      std::printf("[%s] node %u: EMCY 0x8250 %.3f s after its last RPDO (deadline %.1f s)\n",
                  row.name, node, after, kRpdoDeadlineS);
    }
    const std::size_t emcy = first(
        [](const Monitor::Rec& r) { return is_emcy(r.f, 1, 0x8250) || is_emcy(r.f, 2, 0x8250); });
    if (row.act == Act::kSigstop) {
      // On waking the controller did not resume: no torque command (enable operation) after
      // the drives stopped; it exits 3 with the stall (or the drives' EMCY) as the cause.
      for (std::size_t i = emcy; i < n; ++i) {
        EXPECT_FALSE(is_rpdo(recs[i].f, 1, 0x000F) || is_rpdo(recs[i].f, 2, 0x000F))
            << "torque command after the stall at cycle " << recs[i].cycle;
      }
    }
    if (row.act == Act::kLinkDown) {
      const int tick = reported_tick(err);
      EXPECT_GE(tick, kAt) << err;
      EXPECT_LE(tick, kAt + 20) << err;
      std::printf("[%s] controller detected at cycle %d (link down after cycle %d); exit %d\n",
                  row.name, tick, kAt, rc);
    }
    std::printf("[%s] exit %d; %.1f s\n", row.name, rc, run_s);
    return;
  }

  // Controller alive: the cycle of detection (its message) against the wire, and every
  // drive commanded to its safe state (quick stop RPDO, or already in fault) <= 2 cycles later.
  const int tick = reported_tick(err);
  ASSERT_GE(tick, 0) << err;
  int expected_lo = kAt, expected_hi = kAt;
  if (row.act == Act::kDuplicate) {
    // The second node's boot-up (0x702 [00]) after the injection, wherever it landed.
    std::size_t b = n;
    for (std::size_t i = 0; i < n && b == n; ++i) {
      if (recs[i].iteration >= 3 && recs[i].f.id == 0x702 && recs[i].f.len == 1 &&
          recs[i].f.data[0] == 0x00)
        b = i;
    }
    ASSERT_LT(b, n) << "the second node's boot-up is not on the bus";
    const bool inside = recs[b].iteration == fault_it && recs[b].cycle >= 0;
    // Every SYNC between the boot-up and each drive's quick stop: at most 2 (the read of
    // the cycle it came in, or the next; then the stop's own SYNC).
    for (std::uint32_t node : {1u, 2u}) {
      int syncs = 0;
      std::size_t stop = n;
      for (std::size_t i = b; i < n && stop == n; ++i) {
        if (is_sync(recs[i].f)) ++syncs;
        if (is_rpdo(recs[i].f, node, 0x0002)) stop = i;
      }
      ASSERT_LT(stop, n) << "node " << node << " got no quick stop after the boot-up";
      EXPECT_LE(syncs, 2) << "node " << node;
      std::printf("[%s] node %u: quick stop %d SYNC(s) after the boot-up (%s)\n", row.name, node,
                  syncs, inside ? "inside an iteration" : "between iterations");
    }
    if (inside) {
      EXPECT_GE(tick, recs[b].cycle) << err;
      EXPECT_LE(tick, recs[b].cycle + 1) << err;
    } else {
      // Arrived after the last read of an iteration or during the next one's preparation:
      // that iteration is refused before its SYNC 0 (it is reported at tick 0).
      EXPECT_EQ(tick, 0) << err;
      EXPECT_TRUE(fault_it == recs[b].iteration + 1 ||
                  (fault_it == recs[b].iteration && recs[b].cycle < 0))
          << "boot-up in iteration " << recs[b].iteration << " cycle " << recs[b].cycle
          << ", aborted iteration " << fault_it;
    }
    std::printf("[%s] boot-up in iteration %d cycle %d; detected in iteration %d at tick %d; "
                "exit %d; %.1f s\n",
                row.name, recs[b].iteration, recs[b].cycle, fault_it, tick, rc, run_s);
    return;
  }
  if (row.act == Act::kFlood) {
    // The first foreign frame arrived after SYNC c: seen in the read of c, or of c + 1 if it
    // came while the controller computed.
    const std::size_t i =
        first([&](const Monitor::Rec& r) { return r.f.id == 0x181 && r.f.len == 3; });
    ASSERT_LT(i, n) << "injection not on the bus";
    expected_lo = recs[i].cycle;
    expected_hi = recs[i].cycle + 1;
  }
  if (std::string(row.name) == "silent_heartbeat") {
    // Wall-clock consumer: detected heartbeat_timeout_s after node 2's last heartbeat.
    double last_hb = 0.0;
    for (const auto& r : recs) {
      if (r.f.id == 0x702 && r.f.len == 1) last_hb = r.t_s;
    }
    const std::size_t stop = first([](const Monitor::Rec& r) { return is_rpdo(r.f, 1, 0x0002); });
    ASSERT_LT(stop, n);
    const double after = recs[stop].t_s - last_hb;
    EXPECT_GE(after, kHeartbeatTimeoutS);
    EXPECT_LT(after, kHeartbeatTimeoutS + 1.0);
    std::printf("[%s] quick stop %.3f s after node 2's last heartbeat (timeout %.1f s)\n", row.name,
                after, kHeartbeatTimeoutS);
    expected_lo = fault_it == 3 ? kAt : 0;
    expected_hi = kIterationTicks;
  }
  if (row.act == Act::kNone && std::string(row.name) == "drive_fault") {
    const std::size_t e = first([](const Monitor::Rec& r) { return is_emcy(r.f, 1, 0x2310); });
    ASSERT_LT(e, n) << "no EMCY 0x2310";
    EXPECT_EQ(recs[e].cycle, kAt);
  }
  if (std::string(row.name) == "absurd_tpdo") {
    // Node 1's TPDO1 of cycle 400 is half a motor revolution off the one of cycle 399; no
    // torque was computed from it (no enable-operation RPDO after it).
    std::size_t prev = n, bad = n;
    for (std::size_t i = 0; i < n; ++i) {
      if (recs[i].iteration == 3 && recs[i].f.id == 0x181 && recs[i].f.len == 8) {
        if (recs[i].cycle == kAt - 1) prev = i;
        if (recs[i].cycle == kAt) bad = i;
      }
    }
    ASSERT_LT(prev, n);
    ASSERT_LT(bad, n);
    const std::int64_t jump =
        static_cast<std::int64_t>(tpdo_position(recs[bad].f)) - tpdo_position(recs[prev].f);
    EXPECT_NEAR(static_cast<double>(jump), 524288.0, 20000.0);
    for (std::size_t i = bad; i < n; ++i) {
      EXPECT_FALSE(is_rpdo(recs[i].f, 1, 0x000F) || is_rpdo(recs[i].f, 2, 0x000F))
          << "torque from the absurd sample";
    }
  }
  EXPECT_GE(tick, expected_lo) << err;
  EXPECT_LE(tick, expected_hi) << err;
  for (std::uint32_t node : {1u, 2u}) {
    const std::size_t stop =
        first([&](const Monitor::Rec& r) { return is_rpdo(r.f, node, 0x0002); });
    const std::size_t fault = first([&](const Monitor::Rec& r) {
      return r.f.id == 0x280 + node && r.f.len == 2 && (r.f.data[0] & 0x08) != 0;
    });
    if (stop < n) {
      EXPECT_GE(recs[stop].cycle, tick) << "node " << node;
      EXPECT_LE(recs[stop].cycle - tick, 2) << "node " << node;
      std::printf("[%s] node %u: quick stop at cycle %d, detection at cycle %d (+%d)\n", row.name,
                  node, recs[stop].cycle, tick, recs[stop].cycle - tick);
    } else {
      ASSERT_LT(fault, n) << "node " << node << " neither quick-stopped nor in fault";
      EXPECT_LE(recs[fault].cycle - tick, 0) << "node " << node;
      std::printf("[%s] node %u: in fault itself at cycle %d (statusword 0x%02X%02X)\n", row.name,
                  node, recs[fault].cycle, recs[fault].f.data[1], recs[fault].f.data[0]);
    }
  }
  std::printf("[%s] exit %d; %.1f s\n", row.name, rc, run_s);
}

INSTANTIATE_TEST_SUITE_P(Vcan, FaultMatrix, ::testing::ValuesIn(rows()),
                         [](const ::testing::TestParamInfo<Row>& i) {
                           return std::string(i.param.name);
                         });

}  // namespace
}  // namespace aslpd
