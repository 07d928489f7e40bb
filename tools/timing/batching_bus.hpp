// A hal::CanBus decorator that does to the unchanged Cia402Hal what the lead's merge
// will do inside it (issue 20): the RPDOs of a cycle are held back and go out with the
// SYNC in one send_batch(), and replies are taken with receive_batch() and handed out one
// at a time. Only the timing tool uses it, to measure what batching saves; it is not a
// production path (a held RPDO is reported sent before it went).
//  - held: RPDO ids 0x200..0x5FF except SDO (0x580..0x5FF is a reply id anyway, never
//    sent by the master); everything else (NMT, SDO requests, heartbeats) goes at once,
//    so bring-up is unchanged. Anything held goes before any receive, so nothing waits
//    on a frame still in here.
// Cost: two arrays of socketcan::kMaxBatch frames (2.5 KB); no heap.
#pragma once

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/socketcan/socket.hpp"

namespace aslpd::timing {

class BatchingBus final : public hal::CanBus {
 public:
  explicit BatchingBus(hal::CanBus& inner) : inner_(inner) {}

  hal::BusResult send(const hal::CanFrame& f, std::int64_t deadline_ns) override {
    const bool rpdo = !f.is_extended() && f.id >= 0x200 && f.id < 0x580;
    const bool sync = !f.is_extended() && f.id == 0x080;
    if (!rpdo && !sync) {
      if (const hal::BusResult r = flush(deadline_ns); r != hal::BusResult::kOk) return r;
      return inner_.send(f, deadline_ns);
    }
    if (held_ == socketcan::kMaxBatch) {
      if (const hal::BusResult r = flush(deadline_ns); r != hal::BusResult::kOk) return r;
    }
    out_[held_++] = f;
    return sync ? flush(deadline_ns) : hal::BusResult::kOk;
  }

  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    if (const hal::BusResult r = flush(deadline_ns); r != hal::BusResult::kOk) return r;
    if (next_ == count_) {
      // A bus state the last batch reported goes to the caller after that batch's frames.
      if (deferred_ != hal::BusResult::kOk) {
        const hal::BusResult r = deferred_;
        deferred_ = hal::BusResult::kOk;
        return r;
      }
      hal::BusResult r{};
      next_ = 0;
      count_ = inner_.receive_batch(in_, socketcan::kMaxBatch, deadline_ns, r);
      if (count_ == 0) return r;
      deferred_ = r;
    }
    f = in_[next_++];
    return hal::BusResult::kOk;
  }

  std::int64_t now_ns() override { return inner_.now_ns(); }
  std::uint64_t rx_dropped() const override { return inner_.rx_dropped(); }

 private:
  hal::BusResult flush(std::int64_t deadline_ns) {
    if (held_ == 0) return hal::BusResult::kOk;
    const int n = held_;
    held_ = 0;
    return inner_.send_batch(out_, n, deadline_ns);
  }

  hal::CanBus& inner_;
  hal::CanFrame out_[socketcan::kMaxBatch]{};
  hal::CanFrame in_[socketcan::kMaxBatch]{};
  int held_ = 0;
  int count_ = 0;
  int next_ = 0;
  hal::BusResult deferred_ = hal::BusResult::kOk;
};

}  // namespace aslpd::timing
