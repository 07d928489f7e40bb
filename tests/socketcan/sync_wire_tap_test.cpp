// SyncWireTap through the SocketOps double (no CAN): its socket set-up, its thread and
// ring, the realtime -> monotonic conversion. The real-socket half is tests/hil
// (test_hil_sync_tap.cpp).
#include <gtest/gtest.h>

#include <linux/can/error.h>

#include <time.h>

#include <chrono>
#include <thread>
#include <vector>

#include "aslpd/socketcan/sync_wire_tap.hpp"
#include "fake_socket_ops.hpp"

namespace aslpd::socketcan {
namespace {

using test::FakeSocketOps;
using test::RxItem;

std::int64_t clock_ns(clockid_t c) {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

RxItem sync_at(std::int64_t realtime_ns, std::uint8_t counter) {
  RxItem it = FakeSocketOps::classic(0x080, {counter});
  it.has_time = true;
  it.time = {static_cast<time_t>(realtime_ns / 1'000'000'000), static_cast<long>(realtime_ns % 1'000'000'000)};
  return it;
}

bool wait_for(const SyncWireTap& tap, std::uint64_t n) {
  for (int i = 0; i < 2000 && tap.seen() + tap.ring_dropped() < n; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return tap.seen() >= n;
}

TEST(SyncWireTap, OpensOneSyncFilterNoErrorFramesWithTimestamps) {
  FakeSocketOps ops;
  ops.record = true;
  std::vector<SyncStamp> ring(8);
  SyncWireTap tap(ring, ops);
  ASSERT_EQ(tap.start("vcan0"), Status::kOk);
  tap.stop();
  const auto* filt = ops.find_opt(SOL_CAN_RAW, CAN_RAW_FILTER);
  ASSERT_NE(filt, nullptr);
  ASSERT_EQ(filt->value.size(), sizeof(can_filter));
  can_filter k{};
  std::memcpy(&k, filt->value.data(), sizeof k);
  EXPECT_EQ(k.can_id & CAN_SFF_MASK, 0x080u);
  EXPECT_EQ(k.can_mask & CAN_SFF_MASK, CAN_SFF_MASK);
  const auto* err = ops.find_opt(SOL_CAN_RAW, CAN_RAW_ERR_FILTER);
  ASSERT_NE(err, nullptr);
  can_err_mask_t m = 1;
  std::memcpy(&m, err->value.data(), sizeof m);
  EXPECT_EQ(m, 0u);
  EXPECT_NE(ops.find_opt(SOL_SOCKET, SO_TIMESTAMPNS), nullptr);
}

TEST(SyncWireTap, StampsInOrderConvertedToMonotonic) {
  FakeSocketOps ops;
  const std::int64_t real_now = clock_ns(CLOCK_REALTIME);
  const std::int64_t offset = real_now - clock_ns(CLOCK_MONOTONIC);
  for (std::uint8_t c = 1; c <= 3; ++c) ops.rx.push_back(sync_at(real_now + c * 1'000'000, c));
  ops.rx.push_back(FakeSocketOps::classic(0x181, {9}));  // not a SYNC: filtered by the socket
  ops.record = false;  // the thread polls the fake in a tight loop: observe nothing
  std::vector<SyncStamp> ring(8);
  SyncWireTap tap(ring, ops);
  ASSERT_EQ(tap.start("vcan0"), Status::kOk);
  ASSERT_TRUE(wait_for(tap, 3));
  tap.stop();
  SyncStamp out[8];
  ASSERT_EQ(tap.drain(out), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(out[i].counter, i + 1);
    EXPECT_EQ(out[i].wire_realtime_ns, real_now + (i + 1) * 1'000'000);
    // Converted with the offset of the moment: within 5 ms of the one taken here.
    EXPECT_NEAR(static_cast<double>(out[i].wire_ns), static_cast<double>(out[i].wire_realtime_ns - offset), 5e6);
  }
  EXPECT_EQ(tap.ring_dropped(), 0u);
  EXPECT_EQ(tap.drain(out), 0u);
}

TEST(SyncWireTap, AFullRingDropsTheNewestAndCountsIt) {
  FakeSocketOps ops;
  const std::int64_t t = clock_ns(CLOCK_REALTIME);
  for (std::uint8_t c = 1; c <= 4; ++c) ops.rx.push_back(sync_at(t + c, c));
  ops.record = false;
  std::vector<SyncStamp> ring(3);  // 2 usable slots
  SyncWireTap tap(ring, ops);
  ASSERT_EQ(tap.start("vcan0"), Status::kOk);
  for (int i = 0; i < 2000 && tap.seen() + tap.ring_dropped() < 4; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  tap.stop();
  EXPECT_EQ(tap.ring_dropped(), 2u);
  SyncStamp out[4];
  ASSERT_EQ(tap.drain(out), 2u);
  EXPECT_EQ(out[0].counter, 1);
  EXPECT_EQ(out[1].counter, 2);
}

}  // namespace
}  // namespace aslpd::socketcan
