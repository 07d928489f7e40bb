// The classic CAN bus between two sides (0: the master's interface, 1: the drives'), as a
// discrete-event model with the time passed in (tests inject it; `aslpd bus-emulator` passes
// CLOCK_MONOTONIC and the kernel's receive stamps). One resource: one frame at a time, each
// for its exact stuffed bit time (can_bit_model.hpp); when it ends, the waiting frames
// arbitrate and the lowest arbitration key wins; a frame on the bus is never preempted. A
// frame that arrives within the first bit (SOF) of another's transmission takes part in that
// arbitration, as a node that hard-synchronises on the same SOF does.
//
// Each side's queue is the TX path of that side's nodes: kPriority offers the side's lowest
// identifier to the bus (every frame in its own controller mailbox), kFifo only the oldest
// (one node behind Linux's default FIFO qdisc, or a controller that sends in order).
//
// Memory: both queues (config.queue_capacity frames each, ~100 bytes per frame) and the
// delivery outbox are allocated in the constructor; submit/advance/pop never allocate. A
// frame offered to a full queue is dropped and counted, never silently lost.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>

#include "aslpd/hal/can_frame.hpp"
#include "aslpd/sim/log_histogram.hpp"

namespace aslpd::sim {

enum class TxOrder : std::uint8_t { kPriority = 0, kFifo = 1 };

struct BusConfig {
  std::int64_t bitrate_bps = 1'000'000;
  std::size_t queue_capacity = 256;  // per side, counting the frame on the bus
  TxOrder order[2] = {TxOrder::kPriority, TxOrder::kPriority};
};

// One frame that has crossed the bus, for the other side.
struct Delivery {
  hal::CanFrame frame{};
  int from_side = 0;
  std::int64_t arrival_ns = 0;  // offered to the bus
  std::int64_t start_ns = 0;    // SOF
  std::int64_t end_ns = 0;      // end of its bit time (IFS included): deliver now
  int bits = 0;
};

struct SideCounters {
  std::uint64_t frames_in = 0;        // data/remote frames taken into the queue
  std::uint64_t frames_out = 0;       // delivered to the other side
  std::uint64_t dropped_full = 0;     // offered to a full queue
  std::uint64_t error_frames = 0;     // CAN_ERR_FLAG frames: not forwarded
  std::uint64_t invalid = 0;          // FD or length > 8: no classic bus carries them
  std::size_t max_queue_depth = 0;    // frames queued at once (the one on the bus included)
};

struct BusCounters {
  SideCounters side[2];
  std::uint64_t bits = 0;             // bits transmitted (stuff bits and IFS included)
  std::int64_t busy_ns = 0;           // time the bus was taken
  std::size_t max_queue_depth = 0;    // both sides together
  std::uint64_t frames_waited = 0;    // started later than they arrived (lost arbitration / bus busy)
  std::int64_t total_wait_ns = 0;     // sum of start - arrival
  std::int64_t max_wait_ns = 0;
  std::int64_t first_arrival_ns = 0;  // span of the traffic, for the load
  std::int64_t last_end_ns = 0;
  LogHistogram latency;               // end - arrival per frame (queueing + own bit time)
};

class BusModel {
 public:
  explicit BusModel(const BusConfig& config);
  BusModel(const BusModel&) = delete;
  BusModel& operator=(const BusModel&) = delete;
  ~BusModel();

  // Offers a frame that `side` sent at `arrival_ns` (times never go back: an earlier one is
  // taken as the latest time seen). Completes what ended before it first. False when the
  // frame is not taken (error frame, FD / invalid, queue full): counted.
  bool submit(int side, const hal::CanFrame& frame, std::int64_t arrival_ns) noexcept;
  // Completes every transmission that ends at or before now_ns and starts the next ones
  // back to back (each at the previous one's end).
  void advance(std::int64_t now_ns) noexcept;
  // The oldest completed frame not yet taken; false when none.
  bool pop(Delivery& out) noexcept;
  // End of the frame on the bus; kIdle when the bus is idle.
  [[nodiscard]] std::int64_t next_end_ns() const noexcept;
  [[nodiscard]] std::size_t queued(int side) const noexcept;
  [[nodiscard]] const BusCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const BusConfig& config() const noexcept { return config_; }

  static constexpr std::int64_t kIdle = std::numeric_limits<std::int64_t>::max();

 private:
  struct Slot;
  void start_next(std::int64_t t_ns) noexcept;
  int pick(int side, std::int64_t t_ns) const noexcept;  // slot index or -1
  bool better(const Slot& a, const Slot& b) const noexcept;

  BusConfig config_;
  std::unique_ptr<Slot[]> slots_;  // side s owns [s * capacity, (s + 1) * capacity)
  std::unique_ptr<Delivery[]> outbox_;
  std::size_t outbox_capacity_ = 0;
  std::size_t outbox_head_ = 0;
  std::size_t outbox_count_ = 0;
  std::size_t depth_[2] = {0, 0};
  std::uint64_t next_seq_ = 0;
  std::int64_t now_ns_ = std::numeric_limits<std::int64_t>::min();
  int tx_slot_ = -1;  // the frame on the bus
  std::int64_t tx_start_ns_ = 0;
  std::int64_t tx_end_ns_ = 0;
  int tx_bits_ = 0;
  std::int64_t bit_ns_ = 1;
  BusCounters counters_{};
};

}  // namespace aslpd::sim
