// HIL (issue 20): the batch path and the SYNC wire tap on a real SocketCAN socket over
// vcan0 (natively or in the VM: run through tools/vm/with-vcan.sh; never skips).
//  - SYNCs sent on a known CLOCK_MONOTONIC grid, half of them inside a send_batch with
//    RPDO-like frames, are each seen by SyncWireTap, in order, with a latency against
//    their deadline that is >= 0 (the kernel stamps them after the sender woke) and
//    below a generous bound (an emulated VM is slow).
//  - A flood through send_batch into a socket with a small buffer: receive_batch takes
//    what stayed, rx_dropped() says how many did not; the two add up to what was sent.
#include <gtest/gtest.h>

#include <time.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "aslpd/socketcan/socket_can_bus.hpp"
#include "aslpd/socketcan/sync_wire_tap.hpp"

namespace aslpd::socketcan {
namespace {

constexpr std::int64_t kMs = 1'000'000;

const char* iface() {
  const char* e = std::getenv("ASLPD_VCAN_IFACE");
  return e != nullptr && e[0] != '\0' ? e : "vcan0";
}

#define OPEN_OR_FAIL(expr)                                                                         \
  do {                                                                                             \
    OpenText t_;                                                                                   \
    const Status s_ = (expr);                                                                      \
    ASSERT_STREQ(to_string(s_), "ok") << "cannot open " << iface() << ": " << t_.c_str()         \
                                      << "\nRun through tools/vm/with-vcan.sh (ctest does).";      \
  } while (0)

void sleep_until(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

TEST(SyncTapHil, SeesEverySyncInOrderWithNonNegativeLatency) {
  SocketCanBus master;
  OPEN_OR_FAIL(master.open(iface(), Options{}, &t_));
  std::vector<SyncStamp> ring(1024);
  SyncWireTap tap(ring);
  OPEN_OR_FAIL(tap.start(iface(), &t_));

  constexpr int kSyncs = 300;
  constexpr std::int64_t kPeriodNs = 2 * kMs;  // 500 Hz: the VM keeps up
  hal::CanFrame cyc[4]{};
  for (int d = 0; d < 3; ++d) {
    cyc[d].id = 0x201u + static_cast<std::uint32_t>(d);
    cyc[d].len = 4;
  }
  cyc[3].id = 0x080;
  cyc[3].len = 1;  // with the CiA 301 SYNC counter, so the order is visible
  const std::int64_t t0 = master.now_ns() + 20 * kMs;  // the tap's thread is up by then
  for (int k = 0; k < kSyncs; ++k) {
    sleep_until(t0 + k * kPeriodNs);
    cyc[3].data[0] = static_cast<std::uint8_t>(k % 240 + 1);
    const std::int64_t dl = master.now_ns() + 100 * kMs;
    if (k % 2 == 0) {
      int sent = 0;
      ASSERT_EQ(master.send_batch(cyc, 4, dl, &sent), hal::BusResult::kOk) << "cycle " << k;
      ASSERT_EQ(sent, 4);
    } else {
      ASSERT_EQ(master.send(cyc[3], dl), hal::BusResult::kOk) << "SYNC " << k;
    }
  }
  for (int i = 0; i < 2000 && tap.seen() < kSyncs; ++i) sleep_until(master.now_ns() + kMs);
  tap.stop();
  std::vector<SyncStamp> got(kSyncs + 8);
  const std::size_t n = tap.drain(got);
  got.resize(n);
  ASSERT_EQ(n, static_cast<std::size_t>(kSyncs)) << "seen " << tap.seen();
  EXPECT_EQ(tap.ring_dropped(), 0u);
  EXPECT_EQ(tap.kernel_dropped(), 0u);
  for (int k = 0; k < kSyncs; ++k) {
    const auto i = static_cast<std::size_t>(k);
    ASSERT_EQ(got[i].len, 1) << k;
    ASSERT_EQ(got[i].counter, k % 240 + 1) << "out of order at " << k;
    if (k > 0) {
      ASSERT_GT(got[i].wire_ns, got[i - 1].wire_ns) << k;
    }
  }
  std::vector<std::uint64_t> bins(100'000);  // 1 us bins up to 100 ms
  const WireLatency w = wire_latency(got, t0, kPeriodNs, bins, 1000);
  std::printf("SYNC wire latency over %llu SYNCs: min %.1f p50 %.1f p99 %.1f max %.1f us\n",
              static_cast<unsigned long long>(w.count), static_cast<double>(w.min_ns) / 1e3,
              static_cast<double>(w.p50_ns) / 1e3, static_cast<double>(w.p99_ns) / 1e3,
              static_cast<double>(w.max_ns) / 1e3);
  EXPECT_EQ(w.negative, 0u) << "a SYNC stamped before its deadline: clocks or pairing wrong";
  EXPECT_GE(w.min_ns, 0);
  EXPECT_LT(w.p50_ns, 10 * kMs);
  EXPECT_LT(w.max_ns, 100 * kMs);
}

TEST(SyncTapHil, BatchFloodShowsInRxDroppedAndAddsUp) {
  SocketCanBus tx;
  OPEN_OR_FAIL(tx.open(iface(), Options{}, &t_));
  Options small;
  small.receive_buffer_bytes = 4096;  // the kernel doubles it and enforces a minimum
  SocketCanBus rx;
  OPEN_OR_FAIL(rx.open(iface(), small, &t_));
  constexpr int kFrames = 4000;
  hal::CanFrame batch[kMaxBatch]{};
  for (auto& f : batch) {
    f.id = 0x321;
    f.len = 8;
  }
  for (int i = 0; i < kFrames; i += kMaxBatch) {
    int sent = 0;
    ASSERT_EQ(tx.send_batch(batch, kMaxBatch, tx.now_ns() + 100 * kMs, &sent), hal::BusResult::kOk);
    ASSERT_EQ(sent, kMaxBatch);
  }
  std::uint64_t got = 0;
  hal::CanFrame in[kMaxBatch];
  hal::BusResult r{};
  for (int n = 0; (n = rx.receive_batch(in, kMaxBatch, rx.now_ns() + 20 * kMs, r)) > 0;) got += static_cast<std::uint64_t>(n);
  EXPECT_EQ(r, hal::BusResult::kTimeout);
  // The drop count rides on the next frame queued after the drops: send one more.
  batch[0].data[0] = 0xEE;
  ASSERT_EQ(tx.send(batch[0], tx.now_ns() + 100 * kMs), hal::BusResult::kOk);
  ASSERT_EQ(rx.receive_batch(in, kMaxBatch, rx.now_ns() + 1000 * kMs, r), 1);
  EXPECT_EQ(in[0].data[0], 0xEE);
  ++got;
  std::printf("batch flood: sent %d, received %llu, rx_dropped %llu\n", kFrames + 1,
              static_cast<unsigned long long>(got), static_cast<unsigned long long>(rx.rx_dropped()));
  EXPECT_GT(rx.rx_dropped(), 0u);
  EXPECT_EQ(got + rx.rx_dropped(), static_cast<std::uint64_t>(kFrames + 1));
  EXPECT_EQ(tx.socket().counters().tx_frames, static_cast<std::uint64_t>(kFrames + 1));
}

}  // namespace
}  // namespace aslpd::socketcan
