// Unit tests of the batch path (issue 20): Socket::send_batch / receive_batch,
// SocketCanBus::send_batch / receive_batch / rx_dropped, and hal::CanBus's default
// batch loops. Through the SocketOps double: no kernel CAN support needed.
#include <gtest/gtest.h>

#include <linux/can/error.h>

#include <atomic>
#include <deque>

#include "aslpd/socketcan/socket.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "fake_socket_ops.hpp"

extern std::atomic<long> g_allocs;

namespace aslpd::socketcan {
namespace {

using test::FakeSocketOps;
using test::RxItem;

constexpr std::int64_t kMs = 1'000'000;

// The scripted kernel (FakeSocketOps) plus what a batch needs to be seen as a batch: it
// counts sendmmsg/recvmmsg calls and can make sendmmsg take fewer messages than offered
// (the kernel does that when it stops mid-batch). Each message still goes through the
// fake's send()/recvmsg() (SocketOps' default loops), so send_script errors land mid-batch.
class MmsgOps final : public SocketOps {
 public:
  FakeSocketOps k;
  int sendmmsg_calls = 0;
  int recvmmsg_calls = 0;
  std::deque<unsigned int> sendmmsg_cap;  // per call: at most this many messages (empty: all)

  int socket(int d, int t, int p) noexcept override { return k.socket(d, t, p); }
  int close(int fd) noexcept override { return k.close(fd); }
  int setsockopt(int fd, int l, int n, const void* v, socklen_t len) noexcept override { return k.setsockopt(fd, l, n, v, len); }
  int getsockopt(int fd, int l, int n, void* v, socklen_t* len) noexcept override { return k.getsockopt(fd, l, n, v, len); }
  int bind(int fd, const sockaddr* a, socklen_t len) noexcept override { return k.bind(fd, a, len); }
  int ioctl_ifreq(int fd, unsigned long r, ifreq* i) noexcept override { return k.ioctl_ifreq(fd, r, i); }
  int ppoll(pollfd* f, nfds_t n, const timespec* t) noexcept override { return k.ppoll(f, n, t); }
  ssize_t send(int fd, const void* b, std::size_t len, int fl) noexcept override { return k.send(fd, b, len, fl); }
  ssize_t recvmsg(int fd, msghdr* m, int fl) noexcept override { return k.recvmsg(fd, m, fl); }
  std::int64_t monotonic_ns() noexcept override { return k.monotonic_ns(); }
  int sendmmsg(int fd, mmsghdr* m, unsigned int n, int fl) noexcept override {
    ++sendmmsg_calls;
    if (!sendmmsg_cap.empty()) {
      n = std::min(n, sendmmsg_cap.front());
      sendmmsg_cap.pop_front();
    }
    return SocketOps::sendmmsg(fd, m, n, fl);
  }
  int recvmmsg(int fd, mmsghdr* m, unsigned int n, int fl) noexcept override {
    ++recvmmsg_calls;
    return SocketOps::recvmmsg(fd, m, n, fl);
  }
};

struct Opened {
  MmsgOps ops;
  SocketCanBus bus{ops};
  Socket& sock = bus.socket();
  Opened() {
    OpenText t;
    EXPECT_EQ(bus.open("vcan0", Options{}, &t), Status::kOk) << t.c_str();
  }
};

// A CiA 402 cycle: `n` RPDO-like frames 0x201.. then SYNC 0x080.
std::vector<hal::CanFrame> cycle(int n) {
  std::vector<hal::CanFrame> f(static_cast<std::size_t>(n) + 1);
  for (int d = 0; d < n; ++d) {
    f[static_cast<std::size_t>(d)].id = 0x201u + static_cast<std::uint32_t>(d);
    f[static_cast<std::size_t>(d)].len = 4;
    f[static_cast<std::size_t>(d)].data[0] = static_cast<std::uint8_t>(d);
  }
  f.back().id = 0x080;
  return f;
}

std::uint32_t sent_id(const FakeSocketOps& k, std::size_t i) {
  can_frame f{};
  std::memcpy(&f, k.sent.at(i).data(), sizeof f);
  return f.can_id;
}

TEST(SendBatch, OneSyscallForTheWholeCycleInOrder) {
  Opened o;
  const auto f = cycle(6);
  int sent = -1;
  EXPECT_EQ(o.sock.send_batch(f.data(), 7, o.ops.k.now + kMs, sent), Status::kOk);
  EXPECT_EQ(sent, 7);
  EXPECT_EQ(o.ops.sendmmsg_calls, 1);
  ASSERT_EQ(o.ops.k.sent.size(), 7u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(sent_id(o.ops.k, i), 0x201u + i);
  EXPECT_EQ(sent_id(o.ops.k, 6), 0x080u);
  EXPECT_EQ(o.sock.counters().tx_frames, 7u);
}

TEST(SendBatch, PartialSendIsRetriedForTheRest) {
  Opened o;
  o.ops.sendmmsg_cap = {3, 2};
  const auto f = cycle(6);
  int sent = -1;
  EXPECT_EQ(o.sock.send_batch(f.data(), 7, o.ops.k.now + kMs, sent), Status::kOk);
  EXPECT_EQ(sent, 7);
  EXPECT_EQ(o.ops.sendmmsg_calls, 3);  // 3, then 2, then the last 2
  ASSERT_EQ(o.ops.k.sent.size(), 7u);
  EXPECT_EQ(sent_id(o.ops.k, 3), 0x204u);
  EXPECT_TRUE(o.ops.k.polls.empty());  // a partial result is not a full buffer: no wait
}

// sendmmsg() that stops mid-batch returns the count and drops the errno; the retry of the
// rest asks again. A full TX queue is still full then, so the script says ENOBUFS twice:
// once lost inside the partial result, once for the retry.
TEST(SendBatch, EnobufsMidBatchReturnsAtOnceWithThePrefixSent) {
  Opened o;
  o.ops.k.send_script = {16, 16, -ENOBUFS, -ENOBUFS};
  const auto f = cycle(4);
  int sent = -1;
  const std::int64_t t0 = o.ops.k.now;
  EXPECT_EQ(o.sock.send_batch(f.data(), 5, o.ops.k.now + 50 * kMs, sent), Status::kTxQueueFull);
  EXPECT_EQ(sent, 2);
  EXPECT_EQ(o.sock.counters().tx_queue_full, 1u);
  EXPECT_EQ(o.sock.counters().tx_frames, 2u);
  EXPECT_TRUE(o.ops.k.polls.empty());  // as send(): no waiting for TX queue space
  EXPECT_EQ(o.ops.k.now, t0);
  int bus_sent = -1;
  o.ops.k.send_script = {16, -ENOBUFS, -ENOBUFS};
  EXPECT_EQ(o.bus.send_batch(f.data(), 5, o.ops.k.now + kMs, &bus_sent), hal::BusResult::kTxQueueFull);
  EXPECT_EQ(bus_sent, 1);
}

TEST(SendBatch, EagainWaitsForPolloutThenSendsTheRest) {
  Opened o;
  o.ops.k.send_script = {16, -EAGAIN, -EAGAIN};  // lost in the partial result, then the retry's
  const auto f = cycle(2);
  int sent = -1;
  EXPECT_EQ(o.sock.send_batch(f.data(), 3, o.ops.k.now + 10 * kMs, sent), Status::kOk);
  EXPECT_EQ(sent, 3);
  ASSERT_EQ(o.ops.k.polls.size(), 1u);
  EXPECT_EQ(o.ops.k.polls[0].events, POLLOUT);
  EXPECT_EQ(o.ops.k.polls[0].timeout_ns, 10 * kMs);
  EXPECT_EQ(o.sock.counters().tx_would_block, 1u);  // the one sendmmsg() reported
  EXPECT_EQ(o.ops.sendmmsg_calls, 3);                // 1 of 3, EAGAIN, then the last 2
}

TEST(SendBatch, EagainUntilTheDeadlineTimesOut) {
  Opened o;
  o.ops.k.send_script.push_back(16);
  for (int i = 0; i < 1000; ++i) o.ops.k.send_script.push_back(-EAGAIN);
  const auto f = cycle(2);
  int sent = -1;
  const std::int64_t deadline = o.ops.k.now + kMs;
  EXPECT_EQ(o.sock.send_batch(f.data(), 3, deadline, sent), Status::kTimeout);
  EXPECT_EQ(sent, 1);
  EXPECT_GE(o.ops.k.now, deadline);
  EXPECT_LE(o.ops.k.now, deadline + 100'000);
  EXPECT_EQ(o.sock.counters().tx_timeouts, 1u);
}

TEST(SendBatch, InvalidFrameEndsTheBatchThereAndTheFramesBeforeItGo) {
  Opened o;
  auto f = cycle(3);
  f[2].len = 9;  // classic socket: invalid
  int sent = -1;
  EXPECT_EQ(o.sock.send_batch(f.data(), 4, o.ops.k.now + kMs, sent), Status::kInvalidFrame);
  EXPECT_EQ(sent, 2);
  EXPECT_EQ(o.ops.k.sent.size(), 2u);
  EXPECT_EQ(o.sock.counters().tx_invalid, 1u);
}

TEST(SendBatch, MoreThanKMaxBatchIsCutIntoCalls) {
  Opened o;
  const auto f = cycle(kMaxBatch + 3);
  int sent = -1;
  EXPECT_EQ(o.sock.send_batch(f.data(), kMaxBatch + 4, o.ops.k.now + kMs, sent), Status::kOk);
  EXPECT_EQ(sent, kMaxBatch + 4);
  EXPECT_EQ(o.ops.sendmmsg_calls, 2);
}

TEST(ReceiveBatch, TakesTheQueuedBurstInOneCallInOrderWithStamps) {
  Opened o;
  for (std::uint8_t d = 1; d <= 6; ++d) {
    RxItem it = FakeSocketOps::classic(0x180u + d, {d});
    it.has_time = true;
    it.time = {100, d};
    o.ops.k.rx.push_back(it);
  }
  hal::CanFrame f[kMaxBatch];
  int got = -1;
  EXPECT_EQ(o.sock.receive_batch(f, kMaxBatch, o.ops.k.now + kMs, got), Status::kOk);
  ASSERT_EQ(got, 6);
  EXPECT_EQ(o.ops.recvmmsg_calls, 1);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(f[i].id, 0x181u + static_cast<std::uint32_t>(i));
    EXPECT_EQ(f[i].rx_time_ns, 100'000'000'000 + i + 1);
  }
  EXPECT_TRUE(o.ops.k.polls.empty());
}

TEST(ReceiveBatch, WaitsForTheFirstFrameUntilTheDeadlineOnly) {
  Opened o;
  hal::CanFrame f[4];
  int got = -1;
  const std::int64_t deadline = o.ops.k.now + 5 * kMs;
  EXPECT_EQ(o.sock.receive_batch(f, 4, deadline, got), Status::kTimeout);
  EXPECT_EQ(got, 0);
  EXPECT_EQ(o.ops.k.now, deadline);
  EXPECT_EQ(o.sock.counters().rx_timeouts, 1u);
  // A frame that arrives before the deadline ends the wait; the max is not waited for.
  RxItem late = FakeSocketOps::classic(0x181, {1});
  late.ready_at_ns = o.ops.k.now + 2 * kMs;
  o.ops.k.rx.push_back(late);
  EXPECT_EQ(o.sock.receive_batch(f, 4, o.ops.k.now + 5 * kMs, got), Status::kOk);
  EXPECT_EQ(got, 1);
}

TEST(ReceiveBatch, ShortReadIsCountedAndSkippedNotTheRest) {
  Opened o;
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x181, {1}));
  RxItem bad;
  bad.bytes.assign(10, 0);
  o.ops.k.rx.push_back(bad);
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x182, {2}));
  hal::CanFrame f[4];
  int got = -1;
  EXPECT_EQ(o.sock.receive_batch(f, 4, o.ops.k.now, got), Status::kOk);
  ASSERT_EQ(got, 2);
  EXPECT_EQ(f[1].id, 0x182u);
  EXPECT_EQ(o.sock.counters().rx_short, 1u);
}

TEST(ReceiveBatch, BusAbsorbsErrorFramesAndReportsBusOffWithTheBurstsData) {
  Opened o;
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x181, {1}));
  o.ops.k.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_WARNING, 0, 0, 0, 0, 0, 0}));
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x182, {2}));
  hal::CanFrame f[8];
  hal::BusResult r{};
  EXPECT_EQ(o.bus.receive_batch(f, 8, o.ops.k.now + kMs, r), 2);
  EXPECT_EQ(r, hal::BusResult::kOk);
  EXPECT_EQ(f[0].id, 0x181u);
  EXPECT_EQ(f[1].id, 0x182u);
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x183, {3}));
  o.ops.k.rx.push_back(FakeSocketOps::error(CAN_ERR_BUSOFF, {}));
  EXPECT_EQ(o.bus.receive_batch(f, 8, o.ops.k.now + kMs, r), 1);
  EXPECT_EQ(r, hal::BusResult::kBusOff);
  EXPECT_EQ(f[0].id, 0x183u);
  EXPECT_EQ(o.bus.receive_batch(f, 8, o.ops.k.now + kMs, r), 0);
  EXPECT_EQ(r, hal::BusResult::kTimeout);
}

TEST(ReceiveBatch, ErrorPassiveEarlyInTheBurstIsReportedEvenIfActiveAgainByItsEnd) {
  Opened o;
  o.ops.k.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_PASSIVE, 0, 0, 0, 0, 0, 0}));
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x181, {1}));
  o.ops.k.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, {0, CAN_ERR_CRTL_ACTIVE, 0, 0, 0, 0, 0, 0}));
  hal::CanFrame f[8];
  hal::BusResult r{};
  EXPECT_EQ(o.bus.receive_batch(f, 8, o.ops.k.now + kMs, r), 1);
  EXPECT_EQ(r, hal::BusResult::kErrorPassive);  // as three receive() calls would have said
  EXPECT_EQ(o.sock.bus_state(), BusState::kErrorActive);
}

TEST(RxDropped, KernelCountAndControllerOverflowFrames) {
  Opened o;
  EXPECT_EQ(o.bus.rx_dropped(), 0u);
  RxItem it = FakeSocketOps::classic(0x181, {1});
  it.has_drops = true;
  it.drops = 7;  // SO_RXQ_OVFL: cumulative
  o.ops.k.rx.push_back(it);
  hal::CanFrame f[4];
  hal::BusResult r{};
  EXPECT_EQ(o.bus.receive_batch(f, 4, o.ops.k.now, r), 1);
  EXPECT_EQ(o.bus.rx_dropped(), 7u);
  o.ops.k.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_OVERFLOW, 0, 0, 0, 0, 0, 0}));
  o.ops.k.rx.push_back(FakeSocketOps::classic(0x182, {2}));
  EXPECT_EQ(o.bus.receive(f[0], o.ops.k.now), hal::BusResult::kOk);
  EXPECT_EQ(f[0].id, 0x182u);
  EXPECT_EQ(o.sock.counters().rx_overflow, 1u);
  EXPECT_EQ(o.bus.rx_dropped(), 8u);
  // A TX overflow is not a lost received frame.
  o.ops.k.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, {0, CAN_ERR_CRTL_TX_OVERFLOW, 0, 0, 0, 0, 0, 0}));
  (void)o.bus.receive(f[0], o.ops.k.now);
  EXPECT_EQ(o.bus.rx_dropped(), 8u);
}

TEST(NoAllocation, BatchesAfterOpenDoNotAllocate) {
  Opened o;
  for (int i = 0; i < 40; ++i) o.ops.k.rx.push_back(FakeSocketOps::classic(0x181, {1}));
  o.ops.k.record = false;
  const auto f = cycle(6);
  hal::CanFrame in[kMaxBatch];
  hal::BusResult r{};
  const long before = g_allocs.load();
  for (int i = 0; i < 10; ++i) EXPECT_EQ(o.bus.send_batch(f.data(), 7, o.ops.k.now + kMs), hal::BusResult::kOk);
  int total = 0;
  for (int i = 0; i < 4; ++i) total += o.bus.receive_batch(in, kMaxBatch, o.ops.k.now + kMs, r);
  EXPECT_EQ(g_allocs.load() - before, 0);
  EXPECT_EQ(total, 40);
}

// hal::CanBus's defaults, for backends that do not override them.
class ScriptedBus final : public hal::CanBus {
 public:
  std::deque<hal::BusResult> send_results;
  std::deque<hal::CanFrame> rx;
  std::vector<std::int64_t> receive_deadlines;
  std::int64_t now = 500;
  int sends = 0;
  hal::BusResult send(const hal::CanFrame&, std::int64_t) override {
    ++sends;
    if (send_results.empty()) return hal::BusResult::kOk;
    const hal::BusResult r = send_results.front();
    send_results.pop_front();
    return r;
  }
  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    receive_deadlines.push_back(deadline_ns);
    if (rx.empty()) return hal::BusResult::kTimeout;
    f = rx.front();
    rx.pop_front();
    return hal::BusResult::kOk;
  }
  std::int64_t now_ns() override { return now; }
};

TEST(CanBusDefaults, SendBatchStopsAtTheFirstFailureAndSaysHowManyWent) {
  ScriptedBus b;
  const auto f = cycle(3);
  int sent = -1;
  EXPECT_EQ(b.send_batch(f.data(), 4, 1000, &sent), hal::BusResult::kOk);
  EXPECT_EQ(sent, 4);
  b.send_results = {hal::BusResult::kOk, hal::BusResult::kTxQueueFull};
  b.sends = 0;
  EXPECT_EQ(b.send_batch(f.data(), 4, 1000, &sent), hal::BusResult::kTxQueueFull);
  EXPECT_EQ(sent, 1);
  EXPECT_EQ(b.sends, 2);  // the rest was not tried
  EXPECT_EQ(b.rx_dropped(), 0u);
}

TEST(CanBusDefaults, ReceiveBatchWaitsForTheFirstOnlyThenTakesWhatIsReady) {
  ScriptedBus b;
  hal::CanFrame a{};
  a.id = 1;
  b.rx = {a, a, a};
  hal::CanFrame f[8];
  hal::BusResult r{};
  EXPECT_EQ(b.receive_batch(f, 2, 9000, r), 2);
  EXPECT_EQ(r, hal::BusResult::kOk);
  ASSERT_EQ(b.receive_deadlines.size(), 2u);
  EXPECT_EQ(b.receive_deadlines[0], 9000);
  EXPECT_EQ(b.receive_deadlines[1], b.now);  // after the first: only what is ready
  EXPECT_EQ(b.receive_batch(f, 8, 9000, r), 1);
  EXPECT_EQ(r, hal::BusResult::kOk);
  EXPECT_EQ(b.receive_batch(f, 8, 9000, r), 0);
  EXPECT_EQ(r, hal::BusResult::kTimeout);
}

}  // namespace
}  // namespace aslpd::socketcan
