// The SYNC wire-latency statistics (sync_latency.hpp) on made-up stamps: no CAN needed.
#include <gtest/gtest.h>

#include <vector>

#include "aslpd/socketcan/sync_latency.hpp"

namespace aslpd::socketcan {
namespace {

constexpr std::int64_t kUs = 1000;
constexpr std::int64_t kT0 = 5'000'000'000;
constexpr std::int64_t kPeriod = 1'000'000;  // 1 kHz

std::vector<SyncStamp> on_grid(const std::vector<std::int64_t>& late_ns) {
  std::vector<SyncStamp> s(late_ns.size());
  for (std::size_t i = 0; i < s.size(); ++i)
    s[i].wire_ns = kT0 + static_cast<std::int64_t>(i) * kPeriod + late_ns[i];
  return s;
}

TEST(WireLatency, PairsStampIWithDeadlineIAndGivesExactExtremes) {
  std::vector<std::int64_t> late;
  for (int i = 0; i < 100; ++i) late.push_back((i + 1) * kUs + 300);  // 1.3 .. 100.3 us
  std::vector<std::uint64_t> bins(1000);
  const WireLatency w = wire_latency(on_grid(late), kT0, kPeriod, bins, kUs);
  EXPECT_EQ(w.count, 100u);
  EXPECT_EQ(w.negative, 0u);
  EXPECT_EQ(w.overflow, 0u);
  EXPECT_EQ(w.min_ns, 1300);
  EXPECT_EQ(w.max_ns, 100'300);
  EXPECT_EQ(w.p50_ns, 50 * kUs);  // rank 50 = 50.3 us, floored to its 1 us bin
  EXPECT_EQ(w.p99_ns, 99 * kUs);  // rank 99 = 99.3 us
  EXPECT_DOUBLE_EQ(w.mean_ns, 50'800.0);
  EXPECT_EQ(bins[1], 1u);
  EXPECT_EQ(bins[0], 0u);
}

TEST(WireLatency, AnOverrunShowsAsLateNotAsTheNextTicksEarlySync) {
  // SYNC 1 goes 1.2 periods late; pairing by sequence keeps it 1.2 ms late.
  std::vector<std::uint64_t> bins(5000);
  const WireLatency w = wire_latency(on_grid({10 * kUs, 1200 * kUs, 10 * kUs}), kT0, kPeriod, bins, kUs);
  EXPECT_EQ(w.max_ns, 1200 * kUs);
  EXPECT_EQ(w.negative, 0u);
  EXPECT_EQ(bins[1200], 1u);
}

TEST(WireLatency, NegativesAreCountedAndOverflowGoesToTheMax) {
  std::vector<std::uint64_t> bins(50);  // 0 .. 50 us
  const WireLatency w =
      wire_latency(on_grid({-2 * kUs, 10 * kUs, 10 * kUs, 70 * kUs}), kT0, kPeriod, bins, kUs);
  EXPECT_EQ(w.negative, 1u);
  EXPECT_EQ(w.overflow, 1u);
  EXPECT_EQ(w.min_ns, -2 * kUs);
  EXPECT_EQ(w.max_ns, 70 * kUs);
  EXPECT_EQ(bins[0], 1u);          // the negative one clamps into bin 0
  EXPECT_EQ(w.p99_ns, 70 * kUs);   // rank 4 of 4 is in the overflow: the exact max
  EXPECT_EQ(w.p50_ns, 10 * kUs);
}

TEST(WireLatency, EmptyInputIsAllZero) {
  std::vector<std::uint64_t> bins(10, 7);
  const WireLatency w = wire_latency({}, kT0, kPeriod, bins, kUs);
  EXPECT_EQ(w.count, 0u);
  EXPECT_EQ(w.max_ns, 0);
  EXPECT_EQ(bins[3], 0u);  // cleared
}

}  // namespace
}  // namespace aslpd::socketcan
