// What the CiA 402 runs of the timing tool share (can_path.cpp, sync_wire.cpp): the
// loop's controller and reference, the virtual drives on their own thread and socket.
// Set-up allocates; the served loop does not (DrivesThread's buffers are its own).
#pragma once

#include <algorithm>
#include <atomic>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <time.h>
#include <vector>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/socket_options.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/reference.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "serial_study.hpp"

namespace aslpd::timing {

// CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID), ns: what a peer thread cost
// per cycle, to tell the master's share of a cycle from the drives' (one vCPU: they add).
inline std::int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The controller and reference of the loop for `joints` joints: the paper's
// serial-arm law and q_d = (sin 3t, cos 3t) per pair of joints (one arm per pair).
struct LoopRig {
  SinusoidReference reference;
  std::vector<double> store;
  AslPdController controller;
  TickExecutive exec;

  std::string build(int joints, double rate_hz, std::size_t ticks) {
    const SinusoidReference::Joint pair[2] = {{1.0, 3.0, 0.0, 0.0},
                                              {1.0, 3.0, std::numbers::pi / 2.0, 0.0}};
    SinusoidReference::Joint j[kMaxJoints]{};
    for (int i = 0; i < joints; ++i) j[i] = pair[i % 2];
    reference.configure(j, joints, static_cast<double>(ticks) / rate_hz);
    const ControllerConfig two = tools::paper_serial_controller(1.0 / rate_hz, true);
    ControllerConfig c = two;
    c.joints = joints;
    c.kp0.resize(joints);
    c.kd0.resize(joints);
    for (int i = 0; i < joints; ++i) {
      c.kp0(i) = two.kp0(i % 2);
      c.kd0(i) = two.kd0(i % 2);
      c.limits[i] = two.limits[i % 2];
    }
    store.assign(FeedforwardStore::required_doubles(ticks, joints, 2), 0.0);
    if (const Code e = controller.configure(c, store, ticks); !ok(e))
      return std::string("controller: ") + to_string(e);
    return "";
  }
};

// The virtual drives' side: ceil(n/2) serial arms of two nodes each, on one
// socket opened as the drives open theirs (SocketCanBus, all frames), served
// from a thread like `aslpd plant --protocol cia402` serves them.
class DrivesThread {
 public:
  // batched: replies of one frame go out in one send_batch, and what is queued is taken
  // with one receive_batch (the cia402-batch case); else one syscall per frame.
  std::string start(const char* iface, int drives, bool batched = false) {
    batched_ = batched;
    socketcan::OpenText text{};
    if (bus_.open(iface, cia402::socket_options(cia402::SocketSide::kAll), &text) != socketcan::Status::kOk) {
      return std::string("open ") + iface + ": " + text.c_str();
    }
    for (int first = 0; first < drives; first += sim::kMaxVirtualDrives) {
      sim::VirtualDrivesConfig vc{};
      vc.count = std::min(sim::kMaxVirtualDrives, drives - first);
      for (int i = 0; i < vc.count; ++i)
        vc.drive[i].node_id = static_cast<std::uint8_t>(first + i + 1);
      sets_.push_back(std::make_unique<sim::VirtualDrives>(vc));
    }
    thread_ = std::thread([this] { serve(); });
    return "";
  }
  // Returns "" or why the drives' side failed.
  std::string stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    return failed_.load() ? "the virtual drives' socket failed" : "";
  }
  ~DrivesThread() { (void)stop(); }
  // Brackets the timed part: the thread reads its CPU clock at its next wake after each
  // call (within its 2 ms receive deadline); timed_cpu_ns() is the CPU between the two.
  void mark_start() { phase_.store(1); }
  void mark_end() { phase_.store(2); }
  std::int64_t timed_cpu_ns() const { return cpu_end_ns_.load() - cpu_start_ns_.load(); }

 private:
  bool send_all(const sim::CanFrame* f, int n) {
    if (batched_) return n == 0 || bus_.send_batch(f, n, bus_.now_ns() + 100'000'000) == hal::BusResult::kOk;
    for (int i = 0; i < n; ++i) {
      if (bus_.send(f[i], bus_.now_ns() + 100'000'000) != hal::BusResult::kOk) return false;
    }
    return true;
  }
  void serve() {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    for (auto& s : sets_) {
      if (!send_all(out, s->boot(bus_.now_ns(), out))) failed_.store(true);
    }
    hal::CanFrame in[socketcan::kMaxBatch]{};
    while (!stop_.load(std::memory_order_relaxed) && !failed_.load()) {
      hal::BusResult r{};
      const std::int64_t dl = bus_.now_ns() + 2'000'000;
      const int n = batched_ ? bus_.receive_batch(in, socketcan::kMaxBatch, dl, r)
                             : (r = bus_.receive(in[0], dl), r == hal::BusResult::kOk ? 1 : 0);
      const std::int64_t now = bus_.now_ns();
      for (auto& s : sets_) {
        for (int i = 0; i < n; ++i) {
          if (!send_all(out, s->handle(in[i], now, out))) failed_.store(true);
        }
        if (!send_all(out, s->poll(now, out))) failed_.store(true);
      }
      if (r != hal::BusResult::kOk && r != hal::BusResult::kTimeout) failed_.store(true);
      const int ph = phase_.load(std::memory_order_relaxed);
      if (ph != seen_phase_) {
        (ph == 1 ? cpu_start_ns_ : cpu_end_ns_).store(thread_cpu_ns());
        seen_phase_ = ph;
      }
    }
    if (seen_phase_ == 1) cpu_end_ns_.store(thread_cpu_ns());
  }

  socketcan::SocketCanBus bus_;
  bool batched_ = false;
  std::vector<std::unique_ptr<sim::VirtualDrives>> sets_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> failed_{false};
  std::atomic<int> phase_{0};
  int seen_phase_ = 0;
  std::atomic<std::int64_t> cpu_start_ns_{0};
  std::atomic<std::int64_t> cpu_end_ns_{0};
  std::thread thread_;
};

inline std::string fault_text(const cia402::Cia402Hal& hal) {
  char t[256];
  return cia402::format_fault(hal.fault(), t, sizeof t);
}

}  // namespace aslpd::timing
