// Loop telemetry: what a paced cycle cost, recorded on the loop thread without
// allocation, locks or waiting.
//  - LatencyHistogram: fixed linear bins (width bin_ns) over [0, bins * bin_ns)
//    plus an overflow bin; exact min/max kept beside the bins. Percentiles are
//    nearest-rank and come out floored to the bin width (1 us bins give the
//    same convention as cyclictest's histogram: bin i holds [i, i + 1) us).
//  - SpscRing<T>: lock-free single-producer/single-consumer ring on
//    caller-provided storage. The producer (loop) never waits: a push into a
//    full ring is dropped and counted. The consumer (a non-real-time drain
//    thread) pops what is there.
//  - TelemetryRecorder: a CycleObserver feeding three histograms (wake
//    latency, compute, cycle) and, optionally, a ring of CycleTiming records.
// OS-free: no OS headers, no exceptions, no allocation (storage comes in at
// configure).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>

#include "aslpd/executive.hpp"

namespace aslpd::telemetry {

// Memory: the object (64 B on LP64) plus 8 B per bin of caller storage (1 us bins up
// to 10 ms: 10 000 bins = 80 KB). Cost: record() O(1) (one division, no
// branches on data beyond the range check); quantile_ns() O(bins), off the
// real-time path.
class LatencyHistogram {
 public:
  // Bins = storage.size() (>= 1), each bin_ns wide (> 0). Zeroes the storage.
  // kConfigCapacity on empty storage or bin_ns <= 0.
  Code configure(std::span<std::uint64_t> storage, std::int64_t bin_ns);
  // Zeroes counts (not concurrent with record()).
  void reset();

  // Negative values (a clock that woke early) land in bin 0; min_ns() keeps
  // the exact value. Values >= bins * bin_ns land in the overflow bin.
  void record(std::int64_t value_ns) { record_n(value_ns, 1); }
  void record_n(std::int64_t value_ns, std::uint64_t n);

  // Nearest-rank q-quantile, q in (0, 1]: the smallest bin whose cumulative
  // count reaches ceil(q * count), reported as that bin's lower edge. When
  // the rank falls into the overflow bin the exact max_ns() is returned.
  // 0 when empty.
  std::int64_t quantile_ns(double q) const;

  std::uint64_t count() const { return count_; }
  std::uint64_t overflow() const { return overflow_; }
  std::int64_t min_ns() const { return min_ns_; }  // 0 when empty
  std::int64_t max_ns() const { return max_ns_; }  // 0 when empty
  // Mean of the recorded values (exact, from a running sum), 0 when empty.
  double mean_ns() const;
  // Overrides the exact maximum (for a histogram rebuilt from another tool's
  // bins, whose own max is finer than its last bin).
  void set_max_ns(std::int64_t max_ns) { max_ns_ = max_ns; }

  std::size_t bins() const { return bins_.size(); }
  std::int64_t bin_ns() const { return bin_ns_; }
  std::uint64_t bin_count(std::size_t i) const { return i < bins_.size() ? bins_[i] : 0; }
  std::int64_t bin_lower_ns(std::size_t i) const { return static_cast<std::int64_t>(i) * bin_ns_; }
  bool configured() const { return !bins_.empty(); }

 private:
  std::span<std::uint64_t> bins_{};
  std::int64_t bin_ns_ = 0;
  std::uint64_t count_ = 0;
  std::uint64_t overflow_ = 0;
  std::int64_t min_ns_ = 0;
  std::int64_t max_ns_ = 0;
  // Sum in ns: 2^63 ns is 292 years of latency, no overflow in any run.
  std::int64_t sum_ns_ = 0;
};

inline constexpr bool is_power_of_two(std::size_t n) { return n != 0 && (n & (n - 1)) == 0; }

// Lock-free SPSC ring. Memory: the object (3 cache lines, so the producer's
// and consumer's indices never share one) plus capacity * sizeof(T) of caller
// storage; capacity a power of two (index = sequence & mask) and at most
// 2^31 (32-bit sequences: lock-free on every target, including 32-bit MCUs;
// their unsigned difference stays exact across wrap-around).
// Cost: try_push/try_pop O(1), one acquire load and one release store each.
// Exactly one producer thread and one consumer thread; T trivially copyable.
template <typename T>
class SpscRing {
  static_assert(std::atomic<std::uint32_t>::is_always_lock_free, "ring needs lock-free 32-bit atomics");

 public:
  // kConfigCapacity unless storage.size() is a power of two in [2, 2^31].
  // Not concurrent with push/pop.
  Code configure(std::span<T> storage) {
    slots_ = {};
    if (!is_power_of_two(storage.size()) || storage.size() < 2 ||
        storage.size() > (std::size_t{1} << 31)) {
      return Code::kConfigCapacity;
    }
    slots_ = storage;
    mask_ = static_cast<std::uint32_t>(storage.size() - 1);
    reset();
    return Code::kOk;
  }

  // Empties the ring and zeroes dropped() (not concurrent with push/pop).
  void reset() {
    head_.store(0, std::memory_order_relaxed);
    tail_.store(0, std::memory_order_relaxed);
    dropped_.store(0, std::memory_order_relaxed);
  }

  // Producer only. False (and dropped() + 1) when full or not configured.
  bool try_push(const T& value) {
    const std::uint32_t tail = tail_.load(std::memory_order_relaxed);
    // Acquire: the consumer's reads of the slot we may overwrite are done.
    const std::uint32_t head = head_.load(std::memory_order_acquire);
    if (slots_.empty() || tail - head > mask_) {
      dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      return false;
    }
    slots_[tail & mask_] = value;
    // Release: the slot's contents are visible before the new tail is.
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  // Consumer only. False when empty.
  bool try_pop(T& out) {
    const std::uint32_t head = head_.load(std::memory_order_relaxed);
    const std::uint32_t tail = tail_.load(std::memory_order_acquire);
    if (head == tail) return false;
    out = slots_[head & mask_];
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  std::size_t capacity() const { return slots_.size(); }
  // Records lost to a full ring (producer-written; wraps after 2^32 drops).
  std::uint32_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  // Records waiting (approximate while both sides run).
  std::size_t size() const {
    return tail_.load(std::memory_order_acquire) - head_.load(std::memory_order_acquire);
  }

 private:
  std::span<T> slots_{};
  std::uint32_t mask_ = 0;
  alignas(64) std::atomic<std::uint32_t> head_{0};  // consumer-owned
  alignas(64) std::atomic<std::uint32_t> tail_{0};  // producer-owned
  std::atomic<std::uint32_t> dropped_{0};           // producer-owned
};

struct TelemetryStorage {
  std::span<std::uint64_t> wake_bins;     // wake latency histogram
  std::span<std::uint64_t> compute_bins;  // wake -> torque written
  std::span<std::uint64_t> cycle_bins;    // wake -> end of the tick's work
  std::span<CycleTiming> ring;            // empty: no per-cycle records
};

// Memory: 3 histograms + a ring (~250 B of object) plus the caller storage
// above: 8 B per bin, sizeof(CycleTiming) = 48 B per ring slot (LP64).
// Cost of on_cycle(): three histogram records and one ring push, O(1), no
// allocation, never waits (a full ring drops the record and counts it).
class TelemetryRecorder final : public CycleObserver {
 public:
  // Wake latency in wake_bin_ns bins (1 us matches cyclictest), compute and
  // cycle in work_bin_ns bins (work is often sub-us, so finer). The ring, if
  // any, must be a power of two. Errors: kConfigCapacity.
  Code configure(const TelemetryStorage& storage, std::int64_t wake_bin_ns, std::int64_t work_bin_ns);
  // Zeroes histograms and counters (not concurrent with on_cycle or the drain).
  void reset();

  void on_cycle(const CycleTiming& timing) override;

  const LatencyHistogram& wake_latency() const { return wake_; }
  const LatencyHistogram& compute() const { return compute_; }
  const LatencyHistogram& cycle() const { return cycle_; }
  // The drain side pops from here (one consumer thread).
  SpscRing<CycleTiming>& ring() { return ring_; }
  bool has_ring() const { return has_ring_; }
  std::uint64_t cycles() const { return cycles_; }
  std::uint64_t overruns() const { return overruns_; }

 private:
  LatencyHistogram wake_{};
  LatencyHistogram compute_{};
  LatencyHistogram cycle_{};
  SpscRing<CycleTiming> ring_{};
  bool has_ring_ = false;
  std::uint64_t cycles_ = 0;
  std::uint64_t overruns_ = 0;
};

}  // namespace aslpd::telemetry
