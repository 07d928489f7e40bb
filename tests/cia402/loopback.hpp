// The master and the virtual drives connected in memory, on a simulated clock: a receive
// with nothing queued advances the clock to its deadline (and runs the drives' watchdogs
// there), so timeouts are exact and instant. Every frame on the "bus" is logged.
#pragma once

#include <deque>
#include <functional>
#include <vector>

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/sim/virtual_drives.hpp"

namespace aslpd::testing {

class Loopback final : public hal::CanBus {
 public:
  explicit Loopback(sim::VirtualDrives& drives) : drives_(drives) {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    const int n = drives_.boot(now_, out);
    for (int i = 0; i < n; ++i) deliver(out[i]);
  }
  hal::BusResult send(const hal::CanFrame& f, std::int64_t) override {
    log.push_back(f);
    if (drop_to_drives && drop_to_drives(f)) return hal::BusResult::kOk;
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    const int n = drives_.handle(f, now_, out);
    for (int i = 0; i < n; ++i) deliver(out[i]);
    run_watchdogs();
    return hal::BusResult::kOk;
  }
  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    if (rx_.empty()) {
      run_watchdogs();
      if (rx_.empty() && deadline_ns > now_) {
        now_ = deadline_ns;
        run_watchdogs();
      }
      if (rx_.empty()) return hal::BusResult::kTimeout;
    }
    f = rx_.front();
    rx_.pop_front();
    return hal::BusResult::kOk;
  }
  std::int64_t now_ns() override { return now_ += 1000; }  // 1 us per look at the clock
  void advance(std::int64_t ns) {
    now_ += ns;
    run_watchdogs();
  }
  // Frames of the drives the master has not read yet, and all frames sent by both sides.
  std::deque<hal::CanFrame>& pending() { return rx_; }
  std::vector<hal::CanFrame> log;
  std::function<bool(const hal::CanFrame&)> drop_to_drives;    // true: the drives never see it
  std::function<bool(const hal::CanFrame&)> drop_from_drives;  // true: the master never sees it

 private:
  void deliver(const sim::CanFrame& f) {
    log.push_back(f);
    if (drop_from_drives && drop_from_drives(f)) return;
    rx_.push_back(f);
  }
  void run_watchdogs() {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    const int n = drives_.poll(now_, out);
    for (int i = 0; i < n; ++i) deliver(out[i]);
  }
  sim::VirtualDrives& drives_;
  std::deque<hal::CanFrame> rx_;
  std::int64_t now_ = 1'000'000'000;
};

}  // namespace aslpd::testing
