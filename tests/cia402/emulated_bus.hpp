// The master and the virtual drives over an emulated classic CAN bus (sim::BusModel), on a
// simulated clock: every frame the master sends is offered to the bus model (side 0) and
// handed to the drives (sim::VirtualDrives::handle) only at its end of frame; every frame the
// drives answer is offered to the same bus (side 1) and received by the master only at its
// end of frame. So frames queue and arbitrate (lowest id first) for their exact stuffed bit
// times, which the in-memory Loopback (instant delivery) cannot show.
//
// The clock: receive() advances it up to the deadline or to the next end of frame,
// whichever comes first (never past a deadline with a frame due before it); now_ns() adds
// 1 us per look (as Loopback: the master's own compute time); advance() is a paced loop's
// sleep. The drives' watchdogs (poll) run at every step.
//
// Test code: a deque and vectors (allocation is fine here, not in hal/).
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <vector>

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/sim/bus_model.hpp"
#include "aslpd/sim/virtual_drives.hpp"

namespace aslpd::testing {

class EmulatedBus final : public hal::CanBus {
 public:
  static constexpr int kMaster = 0, kDrives = 1;

  EmulatedBus(sim::VirtualDrives& drives, std::int64_t bitrate_bps)
      : drives_(drives), model_(config(bitrate_bps)) {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    const int n = drives_.boot(now_, out);
    for (int i = 0; i < n; ++i) offer(kDrives, out[i]);
  }

  hal::BusResult send(const hal::CanFrame& f, std::int64_t) override {
    pump(now_);
    return offer(kMaster, f) ? hal::BusResult::kOk : hal::BusResult::kTxQueueFull;
  }

  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    for (;;) {
      if (!rx_.empty()) {
        f = rx_.front();
        rx_.pop_front();
        return hal::BusResult::kOk;
      }
      const std::int64_t end = model_.next_end_ns();
      if (end != sim::BusModel::kIdle && end <= deadline_ns) {
        now_ = std::max(now_, end);  // the next delivery comes before the deadline
        pump(now_);
        continue;
      }
      if (deadline_ns > now_) now_ = deadline_ns;  // nothing ends before it
      pump(now_);
      if (rx_.empty()) return hal::BusResult::kTimeout;
    }
  }

  std::int64_t now_ns() override {
    now_ += 1000;  // 1 us per look at the clock
    pump(now_);
    return now_;
  }

  // The simulated clock without a look's 1 us.
  std::int64_t time_ns() const { return now_; }
  void advance(std::int64_t ns) {
    now_ += ns;
    pump(now_);
  }

  const sim::BusModel& model() const { return model_; }
  // Every frame that crossed the bus, in the order it ended (either side), with its times.
  const std::vector<sim::Delivery>& deliveries() const { return deliveries_; }

 private:
  static sim::BusConfig config(std::int64_t bitrate_bps) {
    sim::BusConfig c{};
    c.bitrate_bps = bitrate_bps;
    return c;
  }
  bool offer(int side, const hal::CanFrame& f) { return model_.submit(side, f, now_); }
  // Completes every frame that ends at or before t, in order, each at its end of frame: a
  // master frame goes to the drives (their replies are offered at that instant), a drive
  // frame to the master's receive queue.
  void pump(std::int64_t t) {
    for (;;) {
      const std::int64_t end = model_.next_end_ns();
      if (end == sim::BusModel::kIdle || end > t) break;
      model_.advance(end);
      sim::Delivery d{};
      while (model_.pop(d)) route(d);
      poll(end);
    }
    model_.advance(t);
    sim::Delivery d{};
    while (model_.pop(d)) route(d);
    poll(t);
  }
  void route(const sim::Delivery& d) {
    deliveries_.push_back(d);
    if (d.from_side == kDrives) {
      rx_.push_back(d.frame);
      return;
    }
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    const int n = drives_.handle(d.frame, d.end_ns, out);
    const std::int64_t keep = now_;
    now_ = d.end_ns;
    for (int i = 0; i < n; ++i) offer(kDrives, out[i]);
    now_ = keep;
  }
  void poll(std::int64_t t) {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    const int n = drives_.poll(t, out);
    const std::int64_t keep = now_;
    now_ = t;
    for (int i = 0; i < n; ++i) offer(kDrives, out[i]);
    now_ = keep;
  }

  sim::VirtualDrives& drives_;
  sim::BusModel model_;
  std::deque<hal::CanFrame> rx_;
  std::vector<sim::Delivery> deliveries_;
  std::int64_t now_ = 1'000'000'000;
};

}  // namespace aslpd::testing
