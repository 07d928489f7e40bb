// The rows of the fault matrix (issue 9, docs/reliability.md) that vcan cannot produce: a
// full TX queue (ENOBUFS), error-passive and bus-off. vcan has no TX queue and no error
// counters, so they go through the transport's syscall seam (socketcan::SocketOps): the
// real master (Cia402Hal over SocketCanBus over socketcan::Socket) runs the serial-arm
// study, and BridgeOps below plays the kernel, carrying frames to and from the virtual
// drives in memory on a simulated clock and injecting the fault during iteration 3 (the
// 4th). Each row asserts, as the HIL rows do: the cycle of detection, the cycle the safe
// state was commanded (<= 2 later), the cause named in the message, what the drives did,
// and that the learned profile of the last complete iteration is kept. Frames are decoded
// here by hand from CiA 301/402 (SYNC 0x080 DLC 0; RPDO1 0x200 + node: controlword,
// target torque; quick stop = controlword 0x0002), and the kernel frames from <linux/can.h>.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if_arp.h>
#include <sys/ioctl.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <ostream>
#include <string>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/socket_options.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "serial_study.hpp"

namespace aslpd {
namespace {

enum class Inject { kTxQueueFull, kErrorPassive, kBusOff };

// One frame as it crossed the seam: who sent it, whether it reached the bus, the SYNC
// index of iteration 3 it followed (-1: before iteration 3), and the simulated time.
struct Logged {
  hal::CanFrame f;
  bool from_master;
  bool on_bus;
  std::int64_t sync;
  std::int64_t t_ns;
};

class BridgeOps final : public socketcan::SocketOps {
 public:
  BridgeOps(sim::VirtualDrives& drives, Inject what, std::int64_t at_sync)
      : drives_(drives), what_(what), at_sync_(at_sync) {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    deliver(out, drives_.boot(now_, out));
  }
  std::vector<Logged> log;
  std::int64_t now() const { return now_; }

  int socket(int, int, int) noexcept override { return 3; }
  int close(int) noexcept override { return 0; }
  int setsockopt(int, int, int, const void*, socklen_t) noexcept override { return 0; }
  int getsockopt(int, int, int, void*, socklen_t*) noexcept override { return -ENOPROTOOPT; }
  int bind(int, const sockaddr*, socklen_t) noexcept override { return 0; }
  int ioctl_ifreq(int, unsigned long request, ifreq* ifr) noexcept override {
    switch (request) {
      case SIOCGIFINDEX:
        ifr->ifr_ifindex = 7;
        return 0;
      case SIOCGIFFLAGS:
        ifr->ifr_flags = static_cast<short>(IFF_UP | IFF_RUNNING | IFF_NOARP);
        return 0;
      case SIOCGIFHWADDR:
        ifr->ifr_hwaddr.sa_family = ARPHRD_CAN;
        return 0;
      case SIOCGIFMTU:
        ifr->ifr_mtu = static_cast<int>(CAN_MTU);
        return 0;
      default:
        return -EINVAL;
    }
  }
  int ppoll(pollfd* fds, nfds_t, const timespec* timeout) noexcept override {
    if ((fds[0].events & POLLOUT) != 0) {
      fds[0].revents = POLLOUT;
      return 1;
    }
    // Advance in 1 ms steps so the drives' wall-clock watchdogs fire when they are due.
    const std::int64_t end =
        now_ + (timeout == nullptr ? 10'000'000'000LL
                                   : timeout->tv_sec * 1'000'000'000LL + timeout->tv_nsec);
    while (rx_.empty() && now_ < end) {
      now_ = end - now_ > 1'000'000 ? now_ + 1'000'000 : end;
      watchdogs();
    }
    fds[0].revents = rx_.empty() ? 0 : POLLIN;
    return rx_.empty() ? 0 : 1;
  }
  ssize_t send(int, const void* buf, std::size_t len, int) noexcept override {
    can_frame k{};
    std::memcpy(&k, buf, sizeof k < len ? sizeof k : len);
    hal::CanFrame f{};
    f.id = k.can_id & CAN_SFF_MASK;
    f.len = k.len;
    std::memcpy(f.data.data(), k.data, 8);
    if (enobufs_ > 0) {  // TX queue full: refused, not on the bus
      --enobufs_;
      return -ENOBUFS;
    }
    if (bus_off_) {
      // Carrier off: the qdisc takes txqueuelen (10) frames that never leave, then ENOBUFS.
      if (swallowed_ >= 10) return -ENOBUFS;
      ++swallowed_;
      log.push_back({f, true, false, sync_, now_});
      return static_cast<ssize_t>(len);
    }
    log.push_back({f, true, true, sync_, now_});
    // Iteration boundaries: the virtual plant's reset 0x2F00:03 = 1 (SDO to node 1).
    if (f.id == 0x601 && f.data[0] == 0x2F && f.data[1] == 0x00 && f.data[2] == 0x2F &&
        f.data[3] == 0x03) {
      ++resets_;
      if (resets_ == 4) sync_ = -1;  // the next SYNC is SYNC 0 of iteration 3
    }
    const bool is_sync = f.id == 0x080 && f.len == 0;
    if (is_sync && resets_ >= 4) ++sync_;
    if (is_sync && resets_ == 4 && sync_ == at_sync_ && !injected_) {
      injected_ = true;
      if (what_ == Inject::kTxQueueFull) enobufs_ = 3;  // the next three sends
      if (what_ == Inject::kErrorPassive) push_error(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE);
      if (what_ == Inject::kBusOff) {
        push_error(CAN_ERR_BUSOFF, 0);
        bus_off_ = true;  // this SYNC is the last frame that reaches the drives
      }
    }
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    deliver(out, drives_.handle(f, now_, out));
    watchdogs();
    return static_cast<ssize_t>(len);
  }
  ssize_t recvmsg(int, msghdr* msg, int) noexcept override {
    if (rx_.empty()) return -EAGAIN;
    const can_frame k = rx_.front();
    rx_.pop_front();
    std::memcpy(msg->msg_iov[0].iov_base, &k, sizeof k);
    msg->msg_controllen = 0;
    msg->msg_flags = 0;
    return static_cast<ssize_t>(sizeof k);
  }
  std::int64_t monotonic_ns() noexcept override { return now_ += 1000; }

 private:
  void push_error(canid_t cls, std::uint8_t ctrl) {
    can_frame k{};
    k.can_id = CAN_ERR_FLAG | cls;
    k.len = CAN_ERR_DLC;
    k.data[1] = ctrl;
    rx_.push_back(k);
  }
  void deliver(const sim::CanFrame* out, int n) {
    for (int i = 0; i < n; ++i) {
      // With the controller bus-off, it hears nothing either.
      log.push_back({out[i], false, true, sync_, now_});
      if (bus_off_) continue;
      can_frame k{};
      k.can_id = out[i].id;
      k.len = out[i].len;
      std::memcpy(k.data, out[i].data.data(), 8);
      rx_.push_back(k);
    }
  }
  void watchdogs() {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    deliver(out, drives_.poll(now_, out));
  }

  sim::VirtualDrives& drives_;
  Inject what_;
  std::int64_t at_sync_;
  std::deque<can_frame> rx_;
  std::int64_t now_ = 1'000'000'000;
  int resets_ = 0;
  std::int64_t sync_ = -1;
  bool injected_ = false;
  int enobufs_ = 0;
  bool bus_off_ = false;
  int swallowed_ = 0;
};

struct Row {
  const char* name;
  Inject inject;
  std::int64_t at_sync;  // SYNC of iteration 3 after which the fault appears
  cia402::Error expected;
  int drive;                 // expected drive in the message (-1: every drive)
  const char* cause;         // text the message must contain
  bool drives_get_the_stop;  // false: the bus cannot carry it (bus-off)
};

constexpr Row kRows[] = {
    {"tx_queue_full", Inject::kTxQueueFull, 300, cia402::Error::kTxQueueFull, 0,
     "drive 1 (node 1, joint 1): CAN TX queue full (ENOBUFS)", true},
    {"error_passive", Inject::kErrorPassive, 300, cia402::Error::kErrorPassive, -1,
     "every drive: CAN controller error-passive", true},
    {"bus_off", Inject::kBusOff, 300, cia402::Error::kBusOff, -1,
     "every drive: CAN controller bus-off", false},
};

void PrintTo(const Row& r, std::ostream* os) {
  *os << r.name;
}

// Matched by the controlword alone: the stop RPDO carries the holding torque (the gravity
// model's, else the last command), never a drop to 0 N m (docs/cia402.md, safe stop).
bool quick_stop(const Logged& l, std::uint32_t node) {
  return l.from_master && l.f.id == 0x200 + node && l.f.len == 4 && l.f.data[0] == 0x02 &&
         l.f.data[1] == 0x00;
}

class FaultSeam : public ::testing::TestWithParam<Row> {};

TEST_P(FaultSeam, DetectsCommandsTheSafeStateAndKeepsTheProfile) {
  const Row& row = GetParam();
  sim::VirtualDrivesConfig vc{};
  vc.count = 2;
  vc.drive[0].node_id = 1;
  vc.drive[1].node_id = 2;
  sim::VirtualDrives drives(vc);
  BridgeOps ops(drives, row.inject, row.at_sync);
  socketcan::SocketCanBus bus(ops);
  socketcan::OpenText text{};
  ASSERT_EQ(bus.open("vcan0", cia402::socket_options(cia402::SocketSide::kMaster), &text), socketcan::Status::kOk)
      << text.c_str();

  tools::SerialStudyConfig cfg{};
  cfg.backend = tools::Backend::kCia402;
  cfg.cia402 = tools::paper_cia402_config();
  cfg.cia402_bus = &bus;
  cfg.rate_hz = 250.0;  // as the HIL matrix: 1250 SYNCs per iteration
  cfg.iterations = 4;
  cfg.trace_iterations.clear();
  tools::SerialStudy study;
  ASSERT_EQ(study.configure(cfg), "");
  for (int j = 0; j < 3; ++j)
    ASSERT_EQ(study.run_iteration(j).result, Code::kOk) << "iteration " << j;
  const auto kept = study.controller().store().previous_profile();
  const std::vector<double> before(kept.begin(), kept.end());

  const IterationReport r = study.run_iteration(3);
  const cia402::Cia402Hal& hal = *study.cia402_hal();
  char msg[256];
  cia402::format_fault(hal.fault(), msg, sizeof msg);
  EXPECT_NE(r.result, Code::kOk);
  EXPECT_EQ(hal.fault().error, row.expected) << msg;
  EXPECT_EQ(hal.fault().drive, row.drive) << msg;
  EXPECT_NE(std::string(msg).find(row.cause), std::string::npos) << msg;
  // Detected at the SYNC after which the fault appeared; the safe stop commanded at most
  // two cycles later, checked on the frames the master handed to the socket.
  EXPECT_EQ(hal.fault().tick, row.at_sync) << msg;
  std::int64_t stop_cycle[2] = {-1, -1};
  for (const Logged& l : ops.log) {
    for (std::uint32_t n = 1; n <= 2; ++n) {
      if (stop_cycle[n - 1] < 0 && l.sync >= 0 && quick_stop(l, n)) stop_cycle[n - 1] = l.sync;
    }
  }
  for (int d = 0; d < 2; ++d) {
    ASSERT_GE(stop_cycle[d], 0) << "no quick stop for node " << d + 1;
    EXPECT_GE(stop_cycle[d], row.at_sync);
    EXPECT_LE(stop_cycle[d] - hal.fault().tick, 2) << "node " << d + 1;
  }
  EXPECT_EQ(hal.safe_stop_tick(), row.at_sync);
  // The feedforward of iteration 2 is kept value for value.
  const auto after = study.controller().store().previous_profile();
  ASSERT_EQ(after.size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) ASSERT_EQ(after[i], before[i]) << i;

  if (row.drives_get_the_stop) {
    // The quick stop reached the bus: both drives in "switch on disabled" (0x605A = 2).
    for (int d = 0; d < 2; ++d) {
      EXPECT_EQ(drives.state(d), sim::DriveState::kSwitchOnDisabled) << "node " << d + 1;
    }
    return;
  }
  // Bus-off: nothing of ours reaches the drives; they stop by themselves through the RPDO
  // event timer (0x1400:5), EMCY 0x8250 and fault (0x6007 = 1), one deadline after the last
  // RPDO that reached them (simulated clock, 1 ms steps).
  std::int64_t last_rpdo_ns[2] = {0, 0}, emcy_ns[2] = {0, 0};
  for (const Logged& l : ops.log) {
    for (std::uint32_t n = 1; n <= 2; ++n) {
      if (l.from_master && l.on_bus && l.f.id == 0x200 + n) last_rpdo_ns[n - 1] = l.t_ns;
      if (!l.from_master && emcy_ns[n - 1] == 0 && l.f.id == 0x080 + n && l.f.len == 8 &&
          l.f.data[0] == 0x50 && l.f.data[1] == 0x82) {
        emcy_ns[n - 1] = l.t_ns;
      }
    }
  }
  for (const Logged& l : ops.log) {
    EXPECT_FALSE(l.from_master && l.on_bus && l.sync > row.at_sync)
        << "a frame got out after bus-off";
  }
  // The master's fallback (SDO writes of 0x6040) runs its timeouts; give the drives their
  // deadline if the master returned before it.
  while (ops.now() - last_rpdo_ns[0] < 3'000'000'000LL) {
    pollfd p{3, POLLIN, 0};
    timespec ts{0, 100'000'000};
    ops.ppoll(&p, 1, &ts);
    for (const Logged& l : ops.log) {
      for (std::uint32_t n = 1; n <= 2; ++n) {
        if (!l.from_master && emcy_ns[n - 1] == 0 && l.f.id == 0x080 + n && l.f.len == 8 &&
            l.f.data[0] == 0x50 && l.f.data[1] == 0x82) {
          emcy_ns[n - 1] = l.t_ns;
        }
      }
    }
  }
  const double deadline_s = cfg.cia402.rpdo_timeout_s;
  for (int d = 0; d < 2; ++d) {
    ASSERT_GT(emcy_ns[d], 0) << "node " << d + 1 << " did not stop by itself";
    const double after_s = 1e-9 * static_cast<double>(emcy_ns[d] - last_rpdo_ns[d]);
    EXPECT_GT(after_s, deadline_s) << "node " << d + 1;
    EXPECT_LE(after_s, deadline_s + 0.002) << "node " << d + 1;
    EXPECT_EQ(drives.state(d), sim::DriveState::kFault) << "node " << d + 1;
    std::printf("bus-off: node %d stopped by itself %.3f s after the last RPDO (deadline %.1f s)\n",
                d + 1, after_s, deadline_s);
  }
}

INSTANTIATE_TEST_SUITE_P(Matrix, FaultSeam, ::testing::ValuesIn(kRows),
                         [](const ::testing::TestParamInfo<Row>& i) {
                           return std::string(i.param.name);
                         });

}  // namespace
}  // namespace aslpd
