// A fixed-size histogram of non-negative durations (ns) with ~1.6 % resolution: exact below
// 128 ns, then 64 bins per power of two up to 2^40 ns (~18 min; larger values land in the
// last bin). Percentiles without keeping samples: 17 KB, no allocation, record() is a few
// instructions, so it sits on the forwarding path.
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

namespace aslpd::sim {

class LogHistogram {
 public:
  static constexpr int kExactBelow = 128;
  static constexpr int kSubBins = 64;
  static constexpr int kMaxExponent = 40;
  static constexpr std::size_t kBins = kExactBelow + (kMaxExponent - 7 + 1) * kSubBins;

  void record(std::int64_t value_ns) noexcept {
    const std::uint64_t v = value_ns < 0 ? 0u : static_cast<std::uint64_t>(value_ns);
    ++bins_[index(v)];
    ++count_;
    sum_ns_ += v;
    if (v > max_ns_) max_ns_ = v;
  }
  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t max_ns() const noexcept { return static_cast<std::int64_t>(max_ns_); }
  [[nodiscard]] double mean_ns() const noexcept {
    return count_ == 0 ? 0.0 : static_cast<double>(sum_ns_) / static_cast<double>(count_);
  }
  // The smallest bin upper bound below which at least fraction q of the samples lie (never
  // above the exact maximum); 0 when empty.
  [[nodiscard]] std::int64_t percentile_ns(double q) const noexcept {
    if (count_ == 0) return 0;
    const double want = q * static_cast<double>(count_);
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBins; ++i) {
      seen += bins_[i];
      if (static_cast<double>(seen) >= want && seen > 0) {
        const std::uint64_t hi = upper(i);
        return static_cast<std::int64_t>(hi < max_ns_ ? hi : max_ns_);
      }
    }
    return max_ns();
  }

  static constexpr std::size_t index(std::uint64_t v) noexcept {
    if (v < kExactBelow) return static_cast<std::size_t>(v);
    int e = 63 - std::countl_zero(v);  // >= 7
    if (e > kMaxExponent) return kBins - 1;
    const std::uint64_t m = (v >> (e - 6)) & (kSubBins - 1);
    return static_cast<std::size_t>(kExactBelow + (e - 7) * kSubBins) + static_cast<std::size_t>(m);
  }
  // Largest value that falls in bin i.
  static constexpr std::uint64_t upper(std::size_t i) noexcept {
    if (i < kExactBelow) return i;
    const std::size_t k = i - kExactBelow;
    const int e = static_cast<int>(k / kSubBins) + 7;
    const std::uint64_t m = k % kSubBins;
    return ((kSubBins + m + 1) << (e - 6)) - 1;
  }

 private:
  std::array<std::uint64_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::uint64_t sum_ns_ = 0;
  std::uint64_t max_ns_ = 0;
};

}  // namespace aslpd::sim
