// LatencyHistogram percentiles against hand-computed data, the SPSC ring's
// wrap-around, drop counting and a concurrent producer/consumer, and the
// recorder's feeding of both. Correctness only.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

#include "aslpd/telemetry.hpp"

namespace {

using aslpd::Code;
using aslpd::CycleTiming;
using aslpd::telemetry::LatencyHistogram;
using aslpd::telemetry::SpscRing;
using aslpd::telemetry::TelemetryRecorder;

TEST(LatencyHistogram, RefusesEmptyStorageAndZeroWidth) {
  std::vector<std::uint64_t> bins(4);
  LatencyHistogram h;
  EXPECT_EQ(h.configure({}, 1000), Code::kConfigCapacity);
  EXPECT_EQ(h.configure(bins, 0), Code::kConfigCapacity);
  EXPECT_EQ(h.configure(bins, 1000), Code::kOk);
  EXPECT_EQ(h.quantile_ns(0.5), 0);  // empty
}

TEST(LatencyHistogram, SkewedDistributionPercentiles) {
  // 1000 samples: 900 at 10.2 us, 90 at 20.7 us, 9 at 30.1 us, 1 at 40.9 us.
  // Nearest rank: p50 = 500th -> 10 us bin; p99 = 990th = last of the 20s
  // -> 20 us; p99.9 = 999th = last of the 30s -> 30 us; max exact.
  std::vector<std::uint64_t> bins(100);
  LatencyHistogram h;
  ASSERT_EQ(h.configure(bins, 1000), Code::kOk);
  h.record_n(10'200, 900);
  h.record_n(20'700, 90);
  h.record_n(30'100, 9);
  h.record(40'900);
  EXPECT_EQ(h.count(), 1000U);
  EXPECT_EQ(h.quantile_ns(0.50), 10'000);
  EXPECT_EQ(h.quantile_ns(0.99), 20'000);
  EXPECT_EQ(h.quantile_ns(0.999), 30'000);
  EXPECT_EQ(h.quantile_ns(1.0), 40'000);  // the bin; max_ns() is exact
  EXPECT_EQ(h.max_ns(), 40'900);
  EXPECT_EQ(h.min_ns(), 10'200);
  // (9180 + 1863 + 270.9 + 40.9) us / 1000 = 11.3548 us.
  EXPECT_NEAR(h.mean_ns(), 11'354.8, 1e-6);
  EXPECT_EQ(h.overflow(), 0U);
}

TEST(LatencyHistogram, OneHundredDistinctValues) {
  // i us + 500 ns for i = 0..99: the k-th smallest is in bin k - 1.
  std::vector<std::uint64_t> bins(200);
  LatencyHistogram h;
  ASSERT_EQ(h.configure(bins, 1000), Code::kOk);
  for (int i = 99; i >= 0; --i) h.record(i * 1000 + 500);
  EXPECT_EQ(h.quantile_ns(0.50), 49'000);   // rank 50
  EXPECT_EQ(h.quantile_ns(0.99), 98'000);   // rank 99
  EXPECT_EQ(h.quantile_ns(0.999), 99'000);  // rank ceil(99.9) = 100
  EXPECT_EQ(h.quantile_ns(0.001), 0);       // rank 1
  EXPECT_EQ(h.max_ns(), 99'500);
}

TEST(LatencyHistogram, OverflowReportsExactMaxAndNegativesLandInBinZero) {
  std::vector<std::uint64_t> bins(10);  // [0, 10 us)
  LatencyHistogram h;
  ASSERT_EQ(h.configure(bins, 1000), Code::kOk);
  h.record_n(1'500, 5);
  h.record(-300);      // woke early: bin 0, min keeps the sign
  h.record(55'000);    // beyond 10 us: overflow
  h.record(12'000);    // overflow
  EXPECT_EQ(h.count(), 8U);
  EXPECT_EQ(h.overflow(), 2U);
  EXPECT_EQ(h.bin_count(0), 1U);
  EXPECT_EQ(h.bin_count(1), 5U);
  EXPECT_EQ(h.min_ns(), -300);
  EXPECT_EQ(h.quantile_ns(0.5), 1'000);   // rank 4
  EXPECT_EQ(h.quantile_ns(0.75), 1'000);  // rank 6 = last of bin 1
  EXPECT_EQ(h.quantile_ns(0.99), 55'000); // rank 8: overflow -> exact max
  h.reset();
  EXPECT_EQ(h.count(), 0U);
  EXPECT_EQ(h.bin_count(1), 0U);
  EXPECT_EQ(h.overflow(), 0U);
}

CycleTiming rec(std::int64_t k) { return CycleTiming{k, k * 1000, k, 0, 0, false}; }

TEST(SpscRing, CapacityMustBeAPowerOfTwo) {
  std::vector<CycleTiming> s3(3), s1(1), s8(8);
  SpscRing<CycleTiming> r;
  EXPECT_EQ(r.configure(s3), Code::kConfigCapacity);
  EXPECT_EQ(r.configure(s1), Code::kConfigCapacity);
  EXPECT_EQ(r.configure({}), Code::kConfigCapacity);
  CycleTiming out{};
  EXPECT_FALSE(r.try_push(rec(0)));  // unconfigured: dropped, not written anywhere
  EXPECT_FALSE(r.try_pop(out));
  EXPECT_EQ(r.configure(s8), Code::kOk);
  EXPECT_EQ(r.capacity(), 8U);
  EXPECT_EQ(r.dropped(), 0U);  // configure zeroes it
}

TEST(SpscRing, FullRingDropsAndCountsThenWrapsAroundInOrder) {
  std::vector<CycleTiming> s(4);
  SpscRing<CycleTiming> r;
  ASSERT_EQ(r.configure(s), Code::kOk);
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(r.try_push(rec(k)));
  EXPECT_FALSE(r.try_push(rec(4)));  // full: the loop does not wait
  EXPECT_FALSE(r.try_push(rec(5)));
  EXPECT_EQ(r.dropped(), 2U);
  EXPECT_EQ(r.size(), 4U);
  CycleTiming out{};
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(r.try_pop(out));
    EXPECT_EQ(out.k, k);
  }
  // Slots 0 and 1 are reused: the indices wrap past the end of the storage.
  for (int k = 6; k < 8; ++k) EXPECT_TRUE(r.try_push(rec(k)));
  const std::int64_t expect[] = {2, 3, 6, 7};
  for (const std::int64_t k : expect) {
    ASSERT_TRUE(r.try_pop(out));
    EXPECT_EQ(out.k, k);
    EXPECT_EQ(out.deadline_ns, k * 1000);
  }
  EXPECT_FALSE(r.try_pop(out));
  // Many laps over the storage keep order.
  for (int k = 100; k < 1100; ++k) {
    ASSERT_TRUE(r.try_push(rec(k)));
    ASSERT_TRUE(r.try_pop(out));
    ASSERT_EQ(out.k, k);
  }
  EXPECT_EQ(r.dropped(), 2U);
}

TEST(SpscRing, ConcurrentProducerConsumerLosesNothingUncounted) {
  // A small ring so the producer outruns the consumer now and then: every
  // record must arrive in order or be counted as dropped, never both, never
  // neither, never torn.
  constexpr std::int64_t kRecords = 2'000'000;
  std::vector<CycleTiming> s(64);
  SpscRing<CycleTiming> r;
  ASSERT_EQ(r.configure(s), Code::kOk);
  std::atomic<bool> done{false};
  std::int64_t received = 0;
  std::int64_t gaps = 0;
  std::int64_t out_of_order = 0;
  std::int64_t torn = 0;
  std::thread consumer([&] {
    std::int64_t last = -1;
    CycleTiming t{};
    for (;;) {
      const bool finished = done.load(std::memory_order_acquire);
      while (r.try_pop(t)) {
        if (t.k <= last) ++out_of_order;
        if (t.deadline_ns != t.k * 1000 || t.wake_late_ns != t.k) ++torn;
        gaps += t.k - last - 1;
        last = t.k;
        ++received;
      }
      if (finished) break;
    }
    gaps += (kRecords - 1) - last;  // records dropped after the last received
  });
  for (std::int64_t k = 0; k < kRecords; ++k) (void)r.try_push(rec(k));
  done.store(true, std::memory_order_release);
  consumer.join();
  EXPECT_EQ(out_of_order, 0);
  EXPECT_EQ(torn, 0);
  EXPECT_EQ(received + static_cast<std::int64_t>(r.dropped()), kRecords);
  EXPECT_EQ(gaps, static_cast<std::int64_t>(r.dropped()));
  EXPECT_GT(received, 0);
}

TEST(TelemetryRecorder, FeedsHistogramsAndRingAndCountsOverruns) {
  std::vector<std::uint64_t> w(100), c(100), y(100);
  std::vector<CycleTiming> ring(4);
  TelemetryRecorder t;
  ASSERT_EQ(t.configure({w, c, y, ring}, 1000, 100), Code::kOk);
  for (std::int64_t k = 0; k < 6; ++k) {
    t.on_cycle(CycleTiming{k, k * 1'000'000, 3'000 + k, 250, 400, k == 5});
  }
  EXPECT_EQ(t.cycles(), 6U);
  EXPECT_EQ(t.overruns(), 1U);
  EXPECT_EQ(t.wake_latency().count(), 6U);
  EXPECT_EQ(t.wake_latency().quantile_ns(0.5), 3'000);
  EXPECT_EQ(t.compute().quantile_ns(0.5), 200);  // 100 ns bins
  EXPECT_EQ(t.cycle().quantile_ns(0.5), 400);
  EXPECT_EQ(t.ring().dropped(), 2U);  // 6 pushed into 4 slots, nobody draining
  CycleTiming out{};
  ASSERT_TRUE(t.ring().try_pop(out));
  EXPECT_EQ(out.k, 0);
  t.reset();
  EXPECT_EQ(t.cycles(), 0U);
  EXPECT_EQ(t.ring().dropped(), 0U);
  EXPECT_FALSE(t.ring().try_pop(out));
}

TEST(TelemetryRecorder, RingIsOptionalButMustBeAPowerOfTwo) {
  std::vector<std::uint64_t> w(10), c(10), y(10);
  std::vector<CycleTiming> bad(6);
  TelemetryRecorder t;
  EXPECT_EQ(t.configure({w, c, y, bad}, 1000, 1000), Code::kConfigCapacity);
  ASSERT_EQ(t.configure({w, c, y, {}}, 1000, 1000), Code::kOk);
  EXPECT_FALSE(t.has_ring());
  t.on_cycle(CycleTiming{0, 0, 10, 1, 2, false});
  EXPECT_EQ(t.wake_latency().count(), 1U);
}

}  // namespace
