// The bus as one shared resource with arbitration (see bus_model.hpp).
#include "aslpd/sim/bus_model.hpp"

#include "aslpd/sim/can_bit_model.hpp"

namespace aslpd::sim {

struct BusModel::Slot {
  hal::CanFrame frame{};
  std::uint32_t key = 0;
  std::uint64_t seq = 0;  // order of arrival over both sides
  std::int64_t arrival_ns = 0;
  bool used = false;
};

BusModel::BusModel(const BusConfig& config)
    : config_(config),
      slots_(new Slot[2 * (config.queue_capacity == 0 ? 1 : config.queue_capacity)]),
      // Every frame in the outbox left a queue; twice the queues plus one never fills while
      // the caller pops after each call. If it does fill, the bus just holds the frame.
      outbox_(new Delivery[2 * (config.queue_capacity == 0 ? 1 : config.queue_capacity) + 1]),
      outbox_capacity_(2 * (config.queue_capacity == 0 ? 1 : config.queue_capacity) + 1) {
  if (config_.queue_capacity == 0) config_.queue_capacity = 1;
  if (config_.bitrate_bps <= 0) config_.bitrate_bps = 1;
  bit_ns_ = canbits::bits_to_ns(1, config_.bitrate_bps);
}

BusModel::~BusModel() = default;

bool BusModel::submit(int side, const hal::CanFrame& frame, std::int64_t arrival_ns) noexcept {
  const int s = side == 0 ? 0 : 1;
  if (arrival_ns < now_ns_) arrival_ns = now_ns_;
  advance(arrival_ns);
  SideCounters& c = counters_.side[s];
  if (frame.is_error()) {
    ++c.error_frames;
    return false;
  }
  if (frame.is_fd() || frame.len > 8) {
    ++c.invalid;
    return false;
  }
  const std::size_t cap = config_.queue_capacity;
  if (depth_[s] >= cap) {
    ++c.dropped_full;
    return false;
  }
  Slot* slot = nullptr;
  for (std::size_t i = 0; i < cap; ++i) {
    Slot& q = slots_[static_cast<std::size_t>(s) * cap + i];
    if (!q.used) {
      slot = &q;
      break;
    }
  }
  if (slot == nullptr) {  // cannot happen while depth_ is right; never write past a queue
    ++c.dropped_full;
    return false;
  }
  slot->frame = frame;
  slot->key = canbits::arbitration_key(frame);
  slot->seq = next_seq_++;
  slot->arrival_ns = arrival_ns;
  slot->used = true;
  if (counters_.side[0].frames_in + counters_.side[1].frames_in == 0) {
    counters_.first_arrival_ns = arrival_ns;
  }
  ++c.frames_in;
  ++depth_[s];
  if (depth_[s] > c.max_queue_depth) c.max_queue_depth = depth_[s];
  if (depth_[0] + depth_[1] > counters_.max_queue_depth) counters_.max_queue_depth = depth_[0] + depth_[1];
  if (tx_slot_ < 0) {
    start_next(arrival_ns);
  } else if (arrival_ns < tx_start_ns_ + bit_ns_) {
    // Still within the SOF of the frame on the bus: this one joins its arbitration.
    const std::int64_t t = tx_start_ns_;
    tx_slot_ = -1;
    start_next(t);
  }
  return true;
}

void BusModel::advance(std::int64_t now_ns) noexcept {
  if (now_ns > now_ns_) now_ns_ = now_ns;
  while (tx_slot_ >= 0 && tx_end_ns_ <= now_ns && outbox_count_ < outbox_capacity_) {
    Slot& q = slots_[static_cast<std::size_t>(tx_slot_)];
    const int side = tx_slot_ < static_cast<int>(config_.queue_capacity) ? 0 : 1;
    Delivery& d = outbox_[(outbox_head_ + outbox_count_) % outbox_capacity_];
    ++outbox_count_;
    d.frame = q.frame;
    d.from_side = side;
    d.arrival_ns = q.arrival_ns;
    d.start_ns = tx_start_ns_;
    d.end_ns = tx_end_ns_;
    d.bits = tx_bits_;
    q.used = false;
    --depth_[side];
    ++counters_.side[side].frames_out;
    counters_.bits += static_cast<std::uint64_t>(tx_bits_);
    counters_.busy_ns += tx_end_ns_ - tx_start_ns_;
    const std::int64_t wait_ns = tx_start_ns_ - q.arrival_ns;
    if (wait_ns > 0) {
      ++counters_.frames_waited;
      counters_.total_wait_ns += wait_ns;
      if (wait_ns > counters_.max_wait_ns) counters_.max_wait_ns = wait_ns;
    }
    counters_.latency.record(tx_end_ns_ - q.arrival_ns);
    counters_.last_end_ns = tx_end_ns_;
    tx_slot_ = -1;
    start_next(tx_end_ns_);
  }
}

bool BusModel::pop(Delivery& out) noexcept {
  if (outbox_count_ == 0) return false;
  out = outbox_[outbox_head_];
  outbox_head_ = (outbox_head_ + 1) % outbox_capacity_;
  --outbox_count_;
  return true;
}

std::int64_t BusModel::next_end_ns() const noexcept { return tx_slot_ >= 0 ? tx_end_ns_ : kIdle; }

std::size_t BusModel::queued(int side) const noexcept { return depth_[side == 0 ? 0 : 1]; }

bool BusModel::better(const Slot& a, const Slot& b) const noexcept {
  // Lower arbitration key wins; the same key from two places (not legal on CAN, but a test
  // may do it) goes in arrival order.
  return a.key < b.key || (a.key == b.key && a.seq < b.seq);
}

int BusModel::pick(int side, std::int64_t t_ns) const noexcept {
  const std::size_t cap = config_.queue_capacity;
  const std::size_t base = static_cast<std::size_t>(side) * cap;
  int best = -1;
  for (std::size_t i = 0; i < cap; ++i) {
    const Slot& q = slots_[base + i];
    if (!q.used) continue;
    if (config_.order[side] == TxOrder::kFifo) {
      if (best < 0 || q.seq < slots_[static_cast<std::size_t>(best)].seq) best = static_cast<int>(base + i);
    } else if (q.arrival_ns < t_ns + bit_ns_ &&
               (best < 0 || better(q, slots_[static_cast<std::size_t>(best)]))) {
      best = static_cast<int>(base + i);
    }
  }
  // FIFO: only the oldest is offered, and only once it is there.
  if (best >= 0 && slots_[static_cast<std::size_t>(best)].arrival_ns >= t_ns + bit_ns_) return -1;
  return best;
}

void BusModel::start_next(std::int64_t t_ns) noexcept {
  if (depth_[0] + depth_[1] == 0) return;
  // An idle bus waits for the earliest frame (only when the caller stalled the outbox can a
  // queued frame be later than t_ns).
  std::int64_t earliest = kIdle;
  for (std::size_t i = 0; i < 2 * config_.queue_capacity; ++i) {
    if (slots_[i].used && slots_[i].arrival_ns < earliest) earliest = slots_[i].arrival_ns;
  }
  const std::int64_t t0 = earliest > t_ns ? earliest : t_ns;
  const int a = pick(0, t0);
  const int b = pick(1, t0);
  int w = a;
  if (w < 0 || (b >= 0 && better(slots_[static_cast<std::size_t>(b)], slots_[static_cast<std::size_t>(a)]))) w = b;
  if (w < 0) return;
  const Slot& q = slots_[static_cast<std::size_t>(w)];
  tx_slot_ = w;
  // A frame that joined within the SOF bit starts when it arrived, not before.
  tx_start_ns_ = q.arrival_ns > t0 ? q.arrival_ns : t0;
  tx_bits_ = canbits::frame_bits(q.frame).total_bits;
  tx_end_ns_ = tx_start_ns_ + canbits::bits_to_ns(tx_bits_, config_.bitrate_bps);
}

}  // namespace aslpd::sim
