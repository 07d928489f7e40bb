// How late the SYNCs went on the wire against the loop's deadline grid (issue 20).
// OS-free: the statistics of stamps that socketcan::SyncWireTap collects (or a test
// makes up). The wire time of SYNC i is paired with deadline i of the grid,
//   latency_i = wire_ns[i] - (t0_ns + i * period_ns),
// in sequence, not "the nearest deadline before it": a SYNC one period late then shows
// as one period late (an overrun), not as an early SYNC of the next tick. The caller
// passes the stamps of the ticks that ran, first one = tick 0 of the grid; a stamp
// missing (the tap's ring_dropped() or kernel_dropped() rose) shifts the pairing, so
// figures from such a run are not to be trusted: the tap says so, this cannot.
//
// Costs: one pass over the stamps plus one over the bins; no allocation (the histogram
// is the caller's span), no syscalls.
#pragma once

#include <cstdint>
#include <span>

namespace aslpd::socketcan {

// One SYNC as the tap saw it.
struct SyncStamp {
  std::int64_t wire_ns = 0;           // kernel RX stamp converted to CLOCK_MONOTONIC
  std::int64_t wire_realtime_ns = 0;  // the stamp as the kernel gave it (CLOCK_REALTIME)
  std::uint8_t len = 0;               // 0, or 1 with the CiA 301 SYNC counter
  std::uint8_t counter = 0;           // data[0] when len == 1
};

struct WireLatency {
  std::uint64_t count = 0;     // stamps paired with a deadline
  std::uint64_t negative = 0;  // stamps before their deadline: the pairing or clocks are wrong
  std::uint64_t overflow = 0;  // latencies beyond the histogram (in the max, not the bins)
  std::int64_t min_ns = 0;     // exact
  std::int64_t p50_ns = 0;     // nearest rank on the histogram, floored to the bin
  std::int64_t p99_ns = 0;     //   (a rank in the overflow reports max_ns)
  std::int64_t max_ns = 0;     // exact
  double mean_ns = 0.0;        // exact
};

// Fills `bins` (bins[b] counts latencies in [b, b+1) * bin_ns; negatives count in bin 0
// and in `negative`) and summarises. Empty stamps, empty bins or bin_ns <= 0: all zero
// but `count`.
[[nodiscard]] WireLatency wire_latency(std::span<const SyncStamp> stamps, std::int64_t t0_ns,
                                       std::int64_t period_ns, std::span<std::uint64_t> bins,
                                       std::int64_t bin_ns) noexcept;

}  // namespace aslpd::socketcan
