// The bus (sim/bus_emulator/bus_model.hpp) with an injected clock: arbitration, queueing,
// back-to-back frames each for its own bit time, drops and counters. The frames are the
// worked examples of test_can_bit_model.cpp, whose lengths were counted by hand there:
// 0x000 DLC 0 = 53 bits, SYNC 0x080 DLC 0 = 51, 0x7FF DLC 8 FF.. = 126, 0x181 DLC 4
// 37 02 00 10 = 84. At 1 Mbit/s one bit is 1 us.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "aslpd/sim/bus_model.hpp"
#ifdef ASLPD_COUNT_ALLOCATIONS
#include "alloc_counter.hpp"
#endif

namespace aslpd::sim {
namespace {

constexpr std::int64_t kUs = 1000;

hal::CanFrame frame(std::uint32_t id, std::vector<std::uint8_t> data, std::uint8_t flags = 0) {
  hal::CanFrame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) f.data[i] = data[i];
  f.flags = flags;
  return f;
}
const hal::CanFrame kId000 = frame(0x000, {});                      // 53 bits
const hal::CanFrame kSync = frame(0x080, {});                       // 51 bits
const hal::CanFrame kId7ff = frame(0x7FF, std::vector<std::uint8_t>(8, 0xFF));  // 126 bits
const hal::CanFrame kTpdo = frame(0x181, {0x37, 0x02, 0x00, 0x10});  // 84 bits

std::vector<Delivery> drain(BusModel& bus, std::int64_t until_ns) {
  bus.advance(until_ns);
  std::vector<Delivery> out;
  Delivery d;
  while (bus.pop(d)) out.push_back(d);
  return out;
}

TEST(BusModel, TwoFramesQueuedAtOnceComeOutLowestIdFirstBackToBack) {
  BusModel bus(BusConfig{});
  const std::int64_t t0 = 1'000 * kUs;
  ASSERT_TRUE(bus.submit(0, kSync, t0));   // first offered, but 0x000 arrives in the same SOF
  ASSERT_TRUE(bus.submit(0, kId000, t0));
  EXPECT_EQ(bus.next_end_ns(), t0 + 53 * kUs);
  EXPECT_TRUE(drain(bus, t0 + 53 * kUs - 1).empty()) << "delivered before its end of frame";
  const auto d = drain(bus, t0 + 1'000 * kUs);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].frame.id, 0x000u);
  EXPECT_EQ(d[0].start_ns, t0);
  EXPECT_EQ(d[0].end_ns, t0 + 53 * kUs);
  EXPECT_EQ(d[1].frame.id, 0x080u);
  EXPECT_EQ(d[1].start_ns, t0 + 53 * kUs);  // back to back
  EXPECT_EQ(d[1].end_ns, t0 + (53 + 51) * kUs);
  EXPECT_EQ(bus.next_end_ns(), BusModel::kIdle);
  const BusCounters& c = bus.counters();
  EXPECT_EQ(c.bits, 104u);
  EXPECT_EQ(c.busy_ns, 104 * kUs);
  EXPECT_EQ(c.frames_waited, 1u);
  EXPECT_EQ(c.total_wait_ns, 53 * kUs);
  EXPECT_EQ(c.max_queue_depth, 2u);
  EXPECT_EQ(c.latency.max_ns(), 104 * kUs);
}

TEST(BusModel, AFrameArrivingWhileTheBusIsBusyWaitsAndIsNeverPreempting) {
  BusModel bus(BusConfig{});
  ASSERT_TRUE(bus.submit(0, kId7ff, 0));
  // 10 us later the highest priority frame there is: it must wait for the 126 bits.
  ASSERT_TRUE(bus.submit(1, kId000, 10 * kUs));
  const auto d = drain(bus, 10'000 * kUs);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].frame.id, 0x7FFu);
  EXPECT_EQ(d[0].from_side, 0);
  EXPECT_EQ(d[0].end_ns, 126 * kUs);
  EXPECT_EQ(d[1].frame.id, 0x000u);
  EXPECT_EQ(d[1].from_side, 1);
  EXPECT_EQ(d[1].start_ns, 126 * kUs);
  EXPECT_EQ(d[1].end_ns, (126 + 53) * kUs);
  EXPECT_EQ(bus.counters().max_wait_ns, 116 * kUs);
  EXPECT_EQ(bus.counters().side[0].frames_out, 1u);
  EXPECT_EQ(bus.counters().side[1].frames_out, 1u);
}

TEST(BusModel, AFrameWithinTheSofBitJoinsTheArbitration) {
  BusModel bus(BusConfig{});
  ASSERT_TRUE(bus.submit(0, kId7ff, 0));
  ASSERT_TRUE(bus.submit(1, kId000, kUs / 2));  // within the first bit: it wins
  const auto d = drain(bus, 10'000 * kUs);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].frame.id, 0x000u);
  EXPECT_EQ(d[0].start_ns, kUs / 2);
  EXPECT_EQ(d[1].frame.id, 0x7FFu);
  EXPECT_EQ(d[1].start_ns, kUs / 2 + 53 * kUs);
}

TEST(BusModel, BothSidesArbitrateOnOneBusAndEachFrameGoesToTheOtherSide) {
  BusModel bus(BusConfig{});
  ASSERT_TRUE(bus.submit(0, kId7ff, 0));  // occupies the bus
  ASSERT_TRUE(bus.submit(1, kTpdo, 5 * kUs));
  ASSERT_TRUE(bus.submit(0, kSync, 6 * kUs));
  ASSERT_TRUE(bus.submit(1, frame(0x182, {1}), 7 * kUs));
  const auto d = drain(bus, 10'000 * kUs);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[1].frame.id, 0x080u);
  EXPECT_EQ(d[1].from_side, 0);
  EXPECT_EQ(d[2].frame.id, 0x181u);
  EXPECT_EQ(d[2].from_side, 1);
  EXPECT_EQ(d[2].start_ns, (126 + 51) * kUs);
  EXPECT_EQ(d[2].end_ns, (126 + 51 + 84) * kUs);
  EXPECT_EQ(d[3].frame.id, 0x182u);
  EXPECT_EQ(bus.counters().max_queue_depth, 4u);
}

TEST(BusModel, StandardBeforeExtendedAndDataBeforeRemote) {
  BusModel bus(BusConfig{});
  ASSERT_TRUE(bus.submit(0, kId7ff, 0));
  ASSERT_TRUE(bus.submit(0, frame(0x100u << 18, {}, hal::can_flag::kExtended), 2 * kUs));
  ASSERT_TRUE(bus.submit(0, frame(0x100, {}, hal::can_flag::kRemote), 3 * kUs));
  ASSERT_TRUE(bus.submit(1, frame(0x100, {}), 4 * kUs));
  const auto d = drain(bus, 10'000 * kUs);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[1].frame.flags, 0);
  EXPECT_EQ(d[2].frame.flags, hal::can_flag::kRemote);
  EXPECT_EQ(d[3].frame.flags, hal::can_flag::kExtended);
}

TEST(BusModel, FifoSideOffersOnlyItsOldestFrame) {
  BusConfig cfg{};
  cfg.order[0] = TxOrder::kFifo;
  BusModel bus(cfg);
  ASSERT_TRUE(bus.submit(0, kId7ff, 0));
  ASSERT_TRUE(bus.submit(0, frame(0x300, {}), 2 * kUs));
  ASSERT_TRUE(bus.submit(0, frame(0x100, {}), 3 * kUs));  // behind 0x300 in the same node
  ASSERT_TRUE(bus.submit(1, frame(0x200, {}), 4 * kUs));  // beats 0x300, loses to 0x100
  const auto d = drain(bus, 10'000 * kUs);
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[1].frame.id, 0x200u);  // priority inversion a FIFO queue causes
  EXPECT_EQ(d[2].frame.id, 0x300u);
  EXPECT_EQ(d[3].frame.id, 0x100u);
}

TEST(BusModel, OverflowIsCountedErrorAndFdFramesAreNotForwarded) {
  BusConfig cfg{};
  cfg.queue_capacity = 2;
  BusModel bus(cfg);
  EXPECT_TRUE(bus.submit(0, kId7ff, 0));
  EXPECT_TRUE(bus.submit(0, kSync, 2 * kUs));
  EXPECT_FALSE(bus.submit(0, kSync, 3 * kUs));
  EXPECT_TRUE(bus.submit(1, kSync, 3 * kUs));  // the other side's queue is its own
  EXPECT_FALSE(bus.submit(1, frame(0x1, {}, hal::can_flag::kError), 4 * kUs));
  EXPECT_FALSE(bus.submit(1, frame(0x1, {}, hal::can_flag::kFd), 4 * kUs));
  const auto& c = bus.counters();
  EXPECT_EQ(c.side[0].dropped_full, 1u);
  EXPECT_EQ(c.side[1].error_frames, 1u);
  EXPECT_EQ(c.side[1].invalid, 1u);
  EXPECT_EQ(drain(bus, 10'000 * kUs).size(), 3u);
}

TEST(BusModel, BitrateScalesTheFrameTime) {
  BusConfig cfg{};
  cfg.bitrate_bps = 125'000;  // 8 us per bit
  BusModel bus(cfg);
  ASSERT_TRUE(bus.submit(0, kTpdo, 0));
  EXPECT_EQ(bus.next_end_ns(), 84 * 8 * kUs);
}

TEST(BusModel, LateCallerStillGetsTheEmulatedTimes) {
  // The emulator process woke late: everything that ended meanwhile comes out at once, with
  // the times it ended on the emulated bus (the process measures its own lateness).
  BusModel bus(BusConfig{});
  ASSERT_TRUE(bus.submit(0, kSync, 0));
  ASSERT_TRUE(bus.submit(0, kSync, 1 * kUs));
  ASSERT_TRUE(bus.submit(0, kSync, 2 * kUs));
  const auto d = drain(bus, 1'000'000 * kUs);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[2].end_ns, 3 * 51 * kUs);
}

TEST(LogHistogram, PercentilesWithinItsResolution) {
  LogHistogram h;
  for (int i = 1; i <= 1000; ++i) h.record(i * kUs);
  EXPECT_NEAR(static_cast<double>(h.percentile_ns(0.5)), 500.0 * kUs, 500.0 * kUs / 60.0);
  EXPECT_NEAR(static_cast<double>(h.percentile_ns(0.99)), 990.0 * kUs, 990.0 * kUs / 60.0);
  EXPECT_EQ(h.percentile_ns(1.0), 1000 * kUs);
  EXPECT_EQ(h.max_ns(), 1000 * kUs);
  for (std::uint64_t v : {0ull, 127ull, 128ull, 1000ull, 123456789ull}) {
    EXPECT_GE(LogHistogram::upper(LogHistogram::index(v)), v);
  }
}

#ifdef ASLPD_COUNT_ALLOCATIONS
TEST(BusModel, NoAllocationAfterConstruction) {
  ASSERT_TRUE(test_support::counter_sees_an_allocation());
  BusModel bus(BusConfig{});
  test_support::g_counting = true;
  Delivery d;
  std::int64_t t = 0;
  for (int i = 0; i < 10000; ++i) {
    t += 20 * kUs;
    (void)bus.submit(i % 2, i % 3 == 0 ? kTpdo : kSync, t);
    bus.advance(t);
    while (bus.pop(d)) {
    }
  }
  test_support::g_counting = false;
  EXPECT_EQ(test_support::g_allocations.load(), 0);
  EXPECT_GT(bus.counters().side[0].dropped_full, 0u);  // it was overloaded, and said so
}
#endif

}  // namespace
}  // namespace aslpd::sim
