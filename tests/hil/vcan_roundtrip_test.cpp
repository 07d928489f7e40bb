// HIL: real raw-socket traffic over vcan0 (natively or in the VM: run through
// tools/vm/with-vcan.sh). Never skips: no vcan is a failure that says what is missing.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <thread>
#include <vector>

#include "aslpd/socketcan/socket.hpp"

namespace aslpd::socketcan {
namespace {

constexpr std::int64_t kMs = 1'000'000;

const char* iface() {
  const char* e = std::getenv("ASLPD_VCAN_IFACE");
  return e != nullptr && e[0] != '\0' ? e : "vcan0";
}
const char* path() {
  const char* e = std::getenv("ASLPD_VCAN_PATH");
  return e != nullptr ? e : "unknown (not started by tools/vm/with-vcan.sh)";
}
std::int64_t now_ns() { return posix_socket_ops().monotonic_ns(); }
std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Opens or fails the test with the reason (the open text names what is missing).
#define OPEN_OR_FAIL(sock, opts)                                                                   \
  do {                                                                                             \
    OpenText t_;                                                                                   \
    const Status s_ = (sock).open(iface(), (opts), &t_);                                           \
    ASSERT_STREQ(to_string(s_), "ok") << "cannot open " << iface() << " (" << to_string(s_) << "): " << t_.c_str() \
                               << "\nRun this test through tools/vm/with-vcan.sh (ctest does), which needs "  \
                                  "a kernel with vcan or qemu-system-x86 + busybox-static + kmod "            \
                                  "(tools/vm/install-vm-deps.sh)."; \
  } while (0)

hal::CanFrame classic(std::uint32_t id, std::uint8_t len, std::uint8_t seed) {
  hal::CanFrame f;
  f.id = id;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(seed + i);
  return f;
}

TEST(VcanHil, ClassicAndFdFramesFiltersAndTimestamps) {
  std::printf("HIL path: %s, interface %s\n", path(), iface());
  Options fd;
  fd.fd = true;
  Socket tx;
  OPEN_OR_FAIL(tx, fd);
  const Filter wanted[] = {Filter::exact(0x123), Filter::exact_extended(0x1ABCDEF)};
  Options rxo = fd;
  rxo.filters = wanted;
  Socket rx;
  OPEN_OR_FAIL(rx, rxo);

  // Not in the filter: must never show up.
  ASSERT_EQ(tx.send(classic(0x124, 8, 0), now_ns() + 100 * kMs), Status::kOk);
  ASSERT_EQ(tx.send(classic(0x123 | 0, 8, 10), now_ns() + 100 * kMs), Status::kOk);

  const std::int64_t before = realtime_ns();
  hal::CanFrame f;
  ASSERT_EQ(rx.receive(f, now_ns() + 1000 * kMs), Status::kOk);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.len, 8);
  EXPECT_FALSE(f.is_fd());
  EXPECT_EQ(f.data[7], 17);
  // The kernel stamp was taken at send time, i.e. just before `before`.
  EXPECT_GT(f.rx_time_ns, 0);
  EXPECT_LE(f.rx_time_ns, realtime_ns());
  EXPECT_GT(f.rx_time_ns, before - 1000 * kMs);

  hal::CanFrame big;
  big.id = 0x1ABCDEF;
  big.flags = hal::can_flag::kFd | hal::can_flag::kExtended | hal::can_flag::kBrs;
  big.len = 64;
  for (std::size_t i = 0; i < 64; ++i) big.data[i] = static_cast<std::uint8_t>(i * 3);
  ASSERT_EQ(tx.send(big, now_ns() + 100 * kMs), Status::kOk);
  ASSERT_EQ(rx.receive(f, now_ns() + 1000 * kMs), Status::kOk);
  EXPECT_TRUE(f.is_fd());
  EXPECT_TRUE(f.is_extended());
  EXPECT_NE(f.flags & hal::can_flag::kBrs, 0);
  EXPECT_EQ(f.id, 0x1ABCDEFu);
  ASSERT_EQ(f.len, 64);
  EXPECT_EQ(f.data[63], static_cast<std::uint8_t>(63 * 3));

  // Same id but standard format: the extended filter must not pass it.
  ASSERT_EQ(tx.send(classic(0x0EF, 1, 0), now_ns() + 100 * kMs), Status::kOk);
  EXPECT_EQ(rx.receive(f, now_ns() + 20 * kMs), Status::kTimeout);
  EXPECT_EQ(rx.counters().rx_frames, 2u);
  EXPECT_EQ(tx.counters().tx_frames, 4u);
  EXPECT_EQ(rx.counters().rx_dropped, 0u);
}

TEST(VcanHil, ReceiveDeadlineOnARealSocket) {
  Socket s;
  OPEN_OR_FAIL(s, Options{});
  const std::int64_t t0 = now_ns();
  hal::CanFrame f;
  EXPECT_EQ(s.receive(f, t0 + 30 * kMs), Status::kTimeout);
  const std::int64_t waited = now_ns() - t0;
  EXPECT_GE(waited, 30 * kMs);
  EXPECT_LT(waited, 530 * kMs);  // generous: emulated VMs are slow
}

TEST(VcanHil, KernelDropCounterShowsAFullReceiveBuffer) {
  Socket tx;
  OPEN_OR_FAIL(tx, Options{});
  Options small;
  small.receive_buffer_bytes = 4096;  // the kernel doubles it and enforces a minimum
  Socket rx;
  OPEN_OR_FAIL(rx, small);
  int sent = 0;
  for (int i = 0; i < 5000; ++i) {
    if (tx.send(classic(0x321, 8, static_cast<std::uint8_t>(i)), now_ns() + 100 * kMs) == Status::kOk) ++sent;
  }
  ASSERT_EQ(sent, 5000);
  hal::CanFrame f;
  std::uint64_t got = 0;
  while (rx.receive(f, now_ns() + 20 * kMs) == Status::kOk) ++got;
  // The kernel reports its drop count (SO_RXQ_OVFL) with the next frame queued *after*
  // the drops: the frames that filled the buffer predate them. So send one more.
  ASSERT_EQ(tx.send(classic(0x321, 8, 0xEE), now_ns() + 100 * kMs), Status::kOk);
  ASSERT_EQ(rx.receive(f, now_ns() + 1000 * kMs), Status::kOk);
  ASSERT_EQ(f.data[0], 0xEE);
  ++got;
  ++sent;
  std::printf("flood: sent %d, received %llu, kernel-dropped %llu\n", sent, static_cast<unsigned long long>(got),
              static_cast<unsigned long long>(rx.counters().rx_dropped));
  EXPECT_GT(rx.counters().rx_dropped, 0u);
  EXPECT_EQ(got + rx.counters().rx_dropped, 5001u);
}

struct Stats {
  double median_us, p99_us, max_us;
};
Stats stats(std::vector<std::int64_t>& ns) {
  std::sort(ns.begin(), ns.end());
  auto at = [&](double q) { return static_cast<double>(ns[static_cast<std::size_t>(q * static_cast<double>(ns.size() - 1))]) / 1e3; };
  return {at(0.5), at(0.99), static_cast<double>(ns.back()) / 1e3};
}

TEST(VcanHil, RoundTripSingleThread) {
  const Filter ping[] = {Filter::exact(0x100)};
  const Filter pong[] = {Filter::exact(0x101)};
  Options a;
  a.filters = pong;
  Options b;
  b.filters = ping;
  Socket sa, sb;
  OPEN_OR_FAIL(sa, a);
  OPEN_OR_FAIL(sb, b);
  constexpr int kN = 2000;
  std::vector<std::int64_t> rtt;
  rtt.reserve(kN);
  hal::CanFrame f;
  for (int i = 0; i < kN; ++i) {
    const std::int64_t t0 = now_ns();
    ASSERT_EQ(sa.send(classic(0x100, 8, static_cast<std::uint8_t>(i)), t0 + 100 * kMs), Status::kOk);
    ASSERT_EQ(sb.receive(f, t0 + 1000 * kMs), Status::kOk);
    f.id = 0x101;
    ASSERT_EQ(sb.send(f, t0 + 100 * kMs), Status::kOk);
    ASSERT_EQ(sa.receive(f, t0 + 1000 * kMs), Status::kOk);
    ASSERT_EQ(f.id, 0x101u);
    ASSERT_EQ(f.data[0], static_cast<std::uint8_t>(i));
    rtt.push_back(now_ns() - t0);
  }
  const Stats s = stats(rtt);
  std::printf("round trip (one thread, 2 sockets, %s): median %.1f us, p99 %.1f us, max %.1f us over %d\n", path(),
              s.median_us, s.p99_us, s.max_us, kN);
  EXPECT_LT(s.median_us, 5000.0);
}

TEST(VcanHil, RoundTripTwoThreads) {
  const Filter ping[] = {Filter::exact(0x200)};
  const Filter pong[] = {Filter::exact(0x201)};
  Options a;
  a.filters = pong;
  Options b;
  b.filters = ping;
  Socket sa, sb;
  OPEN_OR_FAIL(sa, a);
  OPEN_OR_FAIL(sb, b);
  constexpr int kN = 2000;
  std::atomic<bool> stop{false};
  std::atomic<int> echoed{0};
  std::thread echo([&] {
    hal::CanFrame f;
    while (!stop.load()) {
      if (sb.receive(f, now_ns() + 50 * kMs) == Status::kOk) {
        f.id = 0x201;
        if (sb.send(f, now_ns() + 100 * kMs) == Status::kOk) ++echoed;
      }
    }
  });
  std::vector<std::int64_t> rtt;
  rtt.reserve(kN);
  hal::CanFrame f;
  int failures = 0;
  for (int i = 0; i < kN && failures == 0; ++i) {
    const std::int64_t t0 = now_ns();
    if (sa.send(classic(0x200, 8, static_cast<std::uint8_t>(i)), t0 + 100 * kMs) != Status::kOk ||
        sa.receive(f, t0 + 1000 * kMs) != Status::kOk || f.data[0] != static_cast<std::uint8_t>(i)) {
      ++failures;
      break;
    }
    rtt.push_back(now_ns() - t0);
  }
  stop = true;
  echo.join();
  ASSERT_EQ(failures, 0);
  const Stats s = stats(rtt);
  std::printf("round trip (two threads, %s): median %.1f us, p99 %.1f us, max %.1f us over %d\n", path(), s.median_us,
              s.p99_us, s.max_us, kN);
  EXPECT_EQ(echoed.load(), kN);
  EXPECT_LT(s.median_us, 20000.0);
}

}  // namespace
}  // namespace aslpd::socketcan
