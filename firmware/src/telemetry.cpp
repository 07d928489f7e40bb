#include "aslpd/telemetry.hpp"

#include <cmath>

namespace aslpd::telemetry {

Code LatencyHistogram::configure(std::span<std::uint64_t> storage, std::int64_t bin_ns) {
  bins_ = {};
  if (storage.empty() || bin_ns <= 0) return Code::kConfigCapacity;
  bins_ = storage;
  bin_ns_ = bin_ns;
  reset();
  return Code::kOk;
}

void LatencyHistogram::reset() {
  for (std::uint64_t& b : bins_) b = 0;
  count_ = 0;
  overflow_ = 0;
  min_ns_ = 0;
  max_ns_ = 0;
  sum_ns_ = 0;
}

void LatencyHistogram::record_n(std::int64_t value_ns, std::uint64_t n) {
  if (bins_.empty() || n == 0) return;
  if (count_ == 0 || value_ns < min_ns_) min_ns_ = value_ns;
  if (count_ == 0 || value_ns > max_ns_) max_ns_ = value_ns;
  count_ += n;
  sum_ns_ += value_ns * static_cast<std::int64_t>(n);
  // Early wakes are not a latency: they share bin 0 (min_ns() keeps the sign).
  const std::int64_t v = value_ns < 0 ? 0 : value_ns;
  const auto i = static_cast<std::uint64_t>(v / bin_ns_);
  if (i >= bins_.size()) {
    overflow_ += n;
  } else {
    bins_[static_cast<std::size_t>(i)] += n;
  }
}

std::int64_t LatencyHistogram::quantile_ns(double q) const {
  if (count_ == 0) return 0;
  if (!(q > 0.0)) q = 0.0;
  if (q > 1.0) q = 1.0;
  // Nearest rank: the ceil(q N)-th smallest value (at least the first).
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  if (rank == 0) rank = 1;
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    cumulative += bins_[i];
    if (cumulative >= rank) return bin_lower_ns(i);
  }
  // In the overflow bin: the only value we know there exactly is the max.
  return max_ns_;
}

double LatencyHistogram::mean_ns() const {
  if (count_ == 0) return 0.0;
  return static_cast<double>(sum_ns_) / static_cast<double>(count_);
}

Code TelemetryRecorder::configure(const TelemetryStorage& storage, std::int64_t wake_bin_ns,
                                  std::int64_t work_bin_ns) {
  has_ring_ = false;
  if (const Code c = wake_.configure(storage.wake_bins, wake_bin_ns); !ok(c)) return c;
  if (const Code c = compute_.configure(storage.compute_bins, work_bin_ns); !ok(c)) return c;
  if (const Code c = cycle_.configure(storage.cycle_bins, work_bin_ns); !ok(c)) return c;
  if (!storage.ring.empty()) {
    if (const Code c = ring_.configure(storage.ring); !ok(c)) return c;
    has_ring_ = true;
  }
  cycles_ = 0;
  overruns_ = 0;
  return Code::kOk;
}

void TelemetryRecorder::reset() {
  wake_.reset();
  compute_.reset();
  cycle_.reset();
  ring_.reset();
  cycles_ = 0;
  overruns_ = 0;
}

void TelemetryRecorder::on_cycle(const CycleTiming& timing) {
  ++cycles_;
  if (timing.overrun) ++overruns_;
  wake_.record(timing.wake_late_ns);
  compute_.record(timing.compute_ns);
  cycle_.record(timing.cycle_ns);
  if (has_ring_) (void)ring_.try_push(timing);
}

}  // namespace aslpd::telemetry
