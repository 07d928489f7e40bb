#include "aslpd/socketcan/sync_latency.hpp"

#include <algorithm>

namespace aslpd::socketcan {

namespace {
// Nearest rank: the smallest latency with at least ceil(p * n) latencies at or below it.
std::int64_t rank_ns(std::span<const std::uint64_t> bins, std::uint64_t n, std::uint64_t per_mille,
                     std::int64_t bin_ns, std::int64_t max_ns) noexcept {
  const std::uint64_t rank = std::max<std::uint64_t>(1, (n * per_mille + 999) / 1000);
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < bins.size(); ++b) {
    seen += bins[b];
    if (seen >= rank) return static_cast<std::int64_t>(b) * bin_ns;
  }
  return max_ns;  // in the overflow
}
}  // namespace

WireLatency wire_latency(std::span<const SyncStamp> stamps, std::int64_t t0_ns, std::int64_t period_ns,
                         std::span<std::uint64_t> bins, std::int64_t bin_ns) noexcept {
  WireLatency w{};
  std::fill(bins.begin(), bins.end(), 0u);
  w.count = stamps.size();
  if (stamps.empty() || bins.empty() || bin_ns <= 0) return w;
  double sum = 0.0;
  for (std::size_t i = 0; i < stamps.size(); ++i) {
    const std::int64_t late = stamps[i].wire_ns - (t0_ns + static_cast<std::int64_t>(i) * period_ns);
    if (i == 0 || late < w.min_ns) w.min_ns = late;
    if (i == 0 || late > w.max_ns) w.max_ns = late;
    sum += static_cast<double>(late);
    if (late < 0) {
      ++w.negative;
      ++bins[0];
      continue;
    }
    const auto b = static_cast<std::uint64_t>(late / bin_ns);
    if (b >= bins.size()) {
      ++w.overflow;
    } else {
      ++bins[b];
    }
  }
  w.mean_ns = sum / static_cast<double>(stamps.size());
  w.p50_ns = rank_ns(bins, w.count, 500, bin_ns, w.max_ns);
  w.p99_ns = rank_ns(bins, w.count, 990, bin_ns, w.max_ns);
  return w;
}

}  // namespace aslpd::socketcan
