// Unit tests of the SocketCAN transport through the SocketOps test double: no kernel CAN
// support needed. Error frames are built from <linux/can/error.h> constants by hand.
#include <gtest/gtest.h>

#include <linux/can/error.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <string>

#include "aslpd/socketcan/socket.hpp"
#include "fake_socket_ops.hpp"

// Counting global allocator (alloc_counter.cpp): proves send/receive do not allocate after open.
extern std::atomic<long> g_allocs;

namespace aslpd::socketcan {
namespace {

using test::FakeSocketOps;
using test::RxItem;
using test::SockOpt;

constexpr std::int64_t kMs = 1'000'000;

struct Opened {
  FakeSocketOps ops;
  Socket sock{ops};
  explicit Opened(Options o = {}) {
    OpenText t;
    const Status s = sock.open("vcan0", o, &t);
    EXPECT_EQ(s, Status::kOk) << t.c_str();
  }
};

// ---------------------------------------------------------------- error frames

TEST(ErrorFrames, BusOffIsDecodedAndSetsState) {
  Opened o;
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_BUSOFF, {}));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_TRUE(f.is_error());
  EXPECT_EQ(f.id, CAN_ERR_BUSOFF);
  const ErrorInfo e = decode_error(f);
  EXPECT_TRUE(e.bus_off);
  EXPECT_FALSE(e.no_ack);
  EXPECT_TRUE(e.implies_state);
  EXPECT_EQ(e.state, BusState::kBusOff);
  EXPECT_EQ(o.sock.bus_state(), BusState::kBusOff);
  EXPECT_EQ(o.sock.counters().bus_off, 1u);
  EXPECT_EQ(o.sock.counters().rx_error_frames, 1u);
  EXPECT_EQ(o.sock.counters().rx_frames, 0u);
}

TEST(ErrorFrames, ErrorPassiveWithCounters) {
  Opened o;
  std::array<std::uint8_t, 8> d{};
  d[1] = CAN_ERR_CRTL_TX_PASSIVE;
  d[6] = 131;  // tx error counter
  d[7] = 4;    // rx error counter
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL | CAN_ERR_CNT, d));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  const ErrorInfo e = decode_error(f);
  EXPECT_TRUE(e.controller);
  EXPECT_EQ(e.controller_bits, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_TRUE(e.has_counters);
  EXPECT_EQ(e.tx_error_count, 131);
  EXPECT_EQ(e.rx_error_count, 4);
  EXPECT_EQ(e.state, BusState::kErrorPassive);
  EXPECT_EQ(o.sock.bus_state(), BusState::kErrorPassive);
  EXPECT_EQ(o.sock.counters().error_passive, 1u);
  EXPECT_EQ(o.sock.counters().controller_problems, 1u);
}

TEST(ErrorFrames, RxWarningThenRecoveredToActive) {
  Opened o;
  std::array<std::uint8_t, 8> warn{};
  warn[1] = CAN_ERR_CRTL_RX_WARNING;
  std::array<std::uint8_t, 8> active{};
  active[1] = CAN_ERR_CRTL_ACTIVE;
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, warn));
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_CRTL, active));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(o.sock.bus_state(), BusState::kErrorWarning);
  EXPECT_EQ(o.sock.counters().error_warning, 1u);
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(o.sock.bus_state(), BusState::kErrorActive);
}

TEST(ErrorFrames, NoAckWithProtocolLocation) {
  Opened o;
  std::array<std::uint8_t, 8> d{};
  d[2] = CAN_ERR_PROT_TX;
  d[3] = CAN_ERR_PROT_LOC_ACK;
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_ACK | CAN_ERR_PROT, d));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  const ErrorInfo e = decode_error(f);
  EXPECT_TRUE(e.no_ack);
  EXPECT_TRUE(e.protocol);
  EXPECT_EQ(e.protocol_type, CAN_ERR_PROT_TX);
  EXPECT_EQ(e.protocol_location, CAN_ERR_PROT_LOC_ACK);
  EXPECT_FALSE(e.implies_state);
  EXPECT_EQ(o.sock.bus_state(), BusState::kErrorActive);
  EXPECT_EQ(o.sock.counters().no_ack, 1u);
  EXPECT_EQ(o.sock.counters().protocol_violations, 1u);
}

TEST(ErrorFrames, BusOffThenRestarted) {
  Opened o;
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_BUSOFF, {}));
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_RESTARTED, {}));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(o.sock.bus_state(), BusState::kBusOff);
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_TRUE(decode_error(f).restarted);
  EXPECT_EQ(o.sock.bus_state(), BusState::kErrorActive);
  EXPECT_EQ(o.sock.counters().restarted, 1u);
}

TEST(ErrorFrames, ControllerOverflowLostArbitrationTransceiver) {
  Opened o;
  std::array<std::uint8_t, 8> d{};
  d[0] = 5;  // lost arbitration in bit 5
  d[1] = CAN_ERR_CRTL_RX_OVERFLOW;
  d[4] = CAN_ERR_TRX_CANH_SHORT_TO_GND;
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_TRX | CAN_ERR_BUSERROR, d));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  const ErrorInfo e = decode_error(f);
  EXPECT_TRUE(e.lost_arbitration);
  EXPECT_EQ(e.arbitration_bit, 5);
  EXPECT_EQ(e.controller_bits, CAN_ERR_CRTL_RX_OVERFLOW);
  EXPECT_EQ(e.transceiver_status, CAN_ERR_TRX_CANH_SHORT_TO_GND);
  EXPECT_TRUE(e.bus_error);
  EXPECT_FALSE(e.implies_state);  // an overflow says nothing about the bus state
  EXPECT_EQ(o.sock.counters().lost_arbitration, 1u);
  EXPECT_EQ(o.sock.counters().transceiver_errors, 1u);
  EXPECT_EQ(o.sock.counters().bus_errors, 1u);
}

TEST(ErrorFrames, TxTimeoutClass) {
  Opened o;
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_TX_TIMEOUT, {}));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_TRUE(decode_error(f).tx_timeout);
  EXPECT_EQ(o.sock.counters().tx_timeout_errors, 1u);
}

TEST(ErrorFrames, DataFrameIsNotAnError) {
  hal::CanFrame f;
  f.id = CAN_ERR_BUSOFF;  // an ordinary frame whose id happens to equal a class bit
  const ErrorInfo e = decode_error(f);
  EXPECT_FALSE(e.bus_off);
  EXPECT_FALSE(e.implies_state);
}

// ---------------------------------------------------------------- open and options

TEST(Open, SetsFiltersErrorMaskFdAndTimestampsBeforeBind) {
  FakeSocketOps ops;
  Socket s(ops);
  const Filter filters[] = {Filter::exact(0x123), Filter::exact_extended(0x1ABCDE)};
  Options o;
  o.fd = true;
  o.filters = filters;
  ASSERT_EQ(s.open("vcan0", o), Status::kOk);
  EXPECT_TRUE(s.fd_enabled());
  EXPECT_EQ(ops.bound_ifindex, 7);

  const SockOpt* f = ops.find_opt(SOL_CAN_RAW, CAN_RAW_FILTER);
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->value.size(), 2 * sizeof(can_filter));
  can_filter k[2];
  std::memcpy(k, f->value.data(), sizeof k);
  EXPECT_EQ(k[0].can_id, 0x123u);
  EXPECT_EQ(k[0].can_mask, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
  EXPECT_EQ(k[1].can_id, 0x1ABCDEu | CAN_EFF_FLAG);
  EXPECT_EQ(k[1].can_mask, CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);

  const SockOpt* e = ops.find_opt(SOL_CAN_RAW, CAN_RAW_ERR_FILTER);
  ASSERT_NE(e, nullptr);
  can_err_mask_t m = 0;
  std::memcpy(&m, e->value.data(), sizeof m);
  EXPECT_EQ(m, CAN_ERR_MASK);
  EXPECT_NE(ops.find_opt(SOL_CAN_RAW, CAN_RAW_FD_FRAMES), nullptr);
  EXPECT_NE(ops.find_opt(SOL_SOCKET, SO_TIMESTAMPNS), nullptr);
  EXPECT_NE(ops.find_opt(SOL_SOCKET, SO_RXQ_OVFL), nullptr);

  // Every setsockopt comes before bind: no frame is queued unfiltered.
  std::size_t bind_at = 0, last_opt = 0;
  for (std::size_t i = 0; i < ops.calls.size(); ++i) {
    if (ops.calls[i] == "bind") bind_at = i;
    if (ops.calls[i] == "setsockopt") last_opt = i;
  }
  EXPECT_LT(last_opt, bind_at);
}

TEST(Open, NoFiltersMeansAcceptAll) {
  FakeSocketOps ops;
  Socket s(ops);
  ASSERT_EQ(s.open("vcan0"), Status::kOk);
  const SockOpt* f = ops.find_opt(SOL_CAN_RAW, CAN_RAW_FILTER);
  ASSERT_NE(f, nullptr);
  ASSERT_EQ(f->value.size(), sizeof(can_filter));
  can_filter k{};
  std::memcpy(&k, f->value.data(), sizeof k);
  EXPECT_EQ(k.can_id, 0u);
  EXPECT_EQ(k.can_mask, 0u);
  EXPECT_EQ(ops.find_opt(SOL_CAN_RAW, CAN_RAW_FD_FRAMES), nullptr);
}

TEST(Open, NoSuchInterface) {
  FakeSocketOps ops;
  Socket s(ops);
  OpenText t;
  EXPECT_EQ(s.open("can9", {}, &t), Status::kNoSuchInterface);
  EXPECT_FALSE(s.is_open());
  EXPECT_NE(std::string(t.c_str()).find("can9: no such interface"), std::string::npos) << t.c_str();
  EXPECT_EQ(ops.open_fds, 0);  // the socket was closed again
}

TEST(Open, NameTooLongAndEmpty) {
  FakeSocketOps ops;
  Socket s(ops);
  OpenText t;
  EXPECT_EQ(s.open("a_name_longer_than_ifnamsiz", {}, &t), Status::kNameTooLong);
  EXPECT_NE(std::string(t.c_str()).find("IFNAMSIZ"), std::string::npos);
  EXPECT_EQ(s.open("", {}, &t), Status::kNoSuchInterface);
  EXPECT_EQ(s.open(nullptr, {}, &t), Status::kNoSuchInterface);
  EXPECT_EQ(ops.open_fds, 0);
}

TEST(Open, InterfaceDown) {
  FakeSocketOps ops;
  ops.interfaces["vcan0"].up = false;
  Socket s(ops);
  OpenText t;
  EXPECT_EQ(s.open("vcan0", {}, &t), Status::kInterfaceDown);
  EXPECT_NE(std::string(t.c_str()).find("ip link set vcan0 up"), std::string::npos) << t.c_str();
  EXPECT_EQ(ops.open_fds, 0);
}

TEST(Open, PermissionDeniedAndNoCanSupport) {
  FakeSocketOps ops;
  Socket s(ops);
  OpenText t;
  ops.socket_result = -EPERM;
  EXPECT_EQ(s.open("vcan0", {}, &t), Status::kPermissionDenied);
  ops.socket_result = -EAFNOSUPPORT;
  EXPECT_EQ(s.open("vcan0", {}, &t), Status::kNoCanSupport);
  EXPECT_NE(std::string(t.c_str()).find("no SocketCAN"), std::string::npos) << t.c_str();
  ops.socket_result = 3;
  ops.bind_result = -EACCES;
  EXPECT_EQ(s.open("vcan0", {}, &t), Status::kPermissionDenied);
  EXPECT_EQ(ops.open_fds, 0);
}

TEST(Open, NotCanAndNoFd) {
  FakeSocketOps ops;
  ops.interfaces["eth0"] = test::FakeInterface{2, true, ARPHRD_ETHER, 1500};
  ops.interfaces["can0"] = test::FakeInterface{3, true, ARPHRD_CAN, static_cast<int>(CAN_MTU)};
  Socket s(ops);
  EXPECT_EQ(s.open("eth0"), Status::kNotCanInterface);
  Options fd;
  fd.fd = true;
  EXPECT_EQ(s.open("can0", fd), Status::kFdNotSupported);
  EXPECT_EQ(s.open("can0"), Status::kOk);  // classic is fine
  EXPECT_EQ(s.open("can0"), Status::kAlreadyOpen);
}

TEST(Open, TooManyFilters) {
  FakeSocketOps ops;
  Socket s(ops);
  std::array<Filter, kMaxFilters + 1> many{};
  Options o;
  o.filters = many;
  EXPECT_EQ(s.open("vcan0", o), Status::kTooManyFilters);
  EXPECT_EQ(ops.open_fds, 0);
}

TEST(Open, RealKernelGivesAClearAnswer) {
  // With the real syscalls: on this CI host (no CONFIG_CAN) the answer is kNoCanSupport;
  // on a kernel with CAN, an interface that does not exist gives kNoSuchInterface.
  Socket s;
  OpenText t;
  const Status st = s.open("aslpdnone0", {}, &t);
  EXPECT_TRUE(st == Status::kNoCanSupport || st == Status::kNoSuchInterface) << to_string(st) << ": " << t.c_str();
  EXPECT_GT(std::strlen(t.c_str()), 10u);
}

// ---------------------------------------------------------------- send

TEST(Send, ClassicAndFdEncoding) {
  Opened o([] {
    Options x;
    x.fd = true;
    return x;
  }());
  hal::CanFrame c;
  c.id = 0x7FF;
  c.len = 3;
  c.data[0] = 1;
  c.data[1] = 2;
  c.data[2] = 3;
  ASSERT_EQ(o.sock.try_send(c), Status::kOk);
  hal::CanFrame f;
  f.id = 0x1234567;
  f.flags = hal::can_flag::kFd | hal::can_flag::kExtended | hal::can_flag::kBrs;
  f.len = 64;
  f.data.fill(0xA5);
  ASSERT_EQ(o.sock.try_send(f), Status::kOk);
  ASSERT_EQ(o.ops.sent.size(), 2u);
  ASSERT_EQ(o.ops.sent[0].size(), CAN_MTU);
  can_frame kc{};
  std::memcpy(&kc, o.ops.sent[0].data(), sizeof kc);
  EXPECT_EQ(kc.can_id, 0x7FFu);
  EXPECT_EQ(kc.len, 3);
  EXPECT_EQ(kc.data[2], 3);
  ASSERT_EQ(o.ops.sent[1].size(), CANFD_MTU);
  canfd_frame kf{};
  std::memcpy(&kf, o.ops.sent[1].data(), sizeof kf);
  EXPECT_EQ(kf.can_id, 0x1234567u | CAN_EFF_FLAG);
  EXPECT_EQ(kf.len, 64);
  EXPECT_EQ(kf.flags, CANFD_BRS);
  EXPECT_EQ(kf.data[63], 0xA5);
  EXPECT_EQ(o.sock.counters().tx_frames, 2u);
}

TEST(Send, InvalidFramesNeverReachTheKernel) {
  Opened o;  // classic only
  hal::CanFrame fd;
  fd.flags = hal::can_flag::kFd;
  fd.len = 12;
  EXPECT_EQ(o.sock.try_send(fd), Status::kInvalidFrame);
  hal::CanFrame big;
  big.len = 9;
  EXPECT_EQ(o.sock.try_send(big), Status::kInvalidFrame);
  hal::CanFrame id;
  id.id = 0x800;  // 12 bits, not extended
  EXPECT_EQ(o.sock.try_send(id), Status::kInvalidFrame);
  EXPECT_EQ(o.ops.sent.size(), 0u);
  EXPECT_EQ(o.sock.counters().tx_invalid, 3u);
}

TEST(Send, EnobufsIsCountedAndReturnsAtOnce) {
  Opened o;
  o.ops.send_script = {-ENOBUFS, -ENOBUFS};
  hal::CanFrame f;
  f.len = 8;
  const std::int64_t t0 = o.ops.now;
  EXPECT_EQ(o.sock.send(f, o.ops.now + 50 * kMs), Status::kTxQueueFull);
  EXPECT_EQ(o.sock.try_send(f), Status::kTxQueueFull);
  EXPECT_EQ(o.sock.counters().tx_queue_full, 2u);
  EXPECT_EQ(o.sock.counters().tx_frames, 0u);
  EXPECT_TRUE(o.ops.polls.empty());  // no waiting for queue space
  EXPECT_EQ(o.ops.now, t0);
  // The next send goes through.
  EXPECT_EQ(o.sock.try_send(f), Status::kOk);
  EXPECT_EQ(o.sock.counters().tx_frames, 1u);
}

TEST(Send, EagainWaitsForPolloutThenSends) {
  Opened o;
  o.ops.send_script = {-EAGAIN};
  hal::CanFrame f;
  f.len = 1;
  EXPECT_EQ(o.sock.send(f, o.ops.now + 10 * kMs), Status::kOk);
  ASSERT_EQ(o.ops.polls.size(), 1u);
  EXPECT_EQ(o.ops.polls[0].events, POLLOUT);
  EXPECT_EQ(o.ops.polls[0].timeout_ns, 10 * kMs);
  EXPECT_EQ(o.sock.counters().tx_would_block, 1u);
  EXPECT_EQ(o.sock.counters().tx_frames, 1u);
}

TEST(Send, EagainUntilDeadlineTimesOut) {
  Opened o;
  for (int i = 0; i < 1000; ++i) o.ops.send_script.push_back(-EAGAIN);
  hal::CanFrame f;
  const std::int64_t deadline = o.ops.now + 1 * kMs;
  EXPECT_EQ(o.sock.send(f, deadline), Status::kTimeout);
  EXPECT_GE(o.ops.now, deadline);
  EXPECT_LE(o.ops.now, deadline + 100'000);  // the fake wakes every 100 us
  EXPECT_EQ(o.sock.counters().tx_timeouts, 1u);
}

TEST(Send, ShortWriteAndNetworkDown) {
  Opened o;
  o.ops.send_script = {8, -ENETDOWN, -EIO};
  hal::CanFrame f;
  EXPECT_EQ(o.sock.try_send(f), Status::kShortWrite);
  EXPECT_EQ(o.sock.try_send(f), Status::kNetworkDown);
  EXPECT_EQ(o.sock.try_send(f), Status::kIoError);
  EXPECT_EQ(o.sock.counters().tx_errors, 3u);
}

TEST(Send, NotOpen) {
  FakeSocketOps ops;
  Socket s(ops);
  hal::CanFrame f;
  EXPECT_EQ(s.try_send(f), Status::kNotOpen);
  EXPECT_EQ(s.receive(f, 0), Status::kNotOpen);
}

// ---------------------------------------------------------------- receive

TEST(Receive, DeadlineRespectedWhenNothingArrives) {
  Opened o;
  hal::CanFrame f;
  const std::int64_t deadline = o.ops.now + 5 * kMs;
  EXPECT_EQ(o.sock.receive(f, deadline), Status::kTimeout);
  ASSERT_EQ(o.ops.polls.size(), 1u);
  EXPECT_EQ(o.ops.polls[0].events, POLLIN);
  EXPECT_EQ(o.ops.polls[0].timeout_ns, 5 * kMs);  // waits exactly the time left, not more
  EXPECT_EQ(o.ops.now, deadline);
  EXPECT_EQ(o.sock.counters().rx_timeouts, 1u);
  // A deadline in the past: one non-blocking look, no wait.
  EXPECT_EQ(o.sock.receive(f, o.ops.now - 1), Status::kTimeout);
  EXPECT_EQ(o.ops.polls.size(), 1u);
}

TEST(Receive, FrameArrivingBeforeDeadlineIsDelivered) {
  Opened o;
  RxItem it = FakeSocketOps::classic(0x181, {1, 2, 3, 4});
  it.ready_at_ns = o.ops.now + 2 * kMs;
  o.ops.rx.push_back(it);
  hal::CanFrame f;
  EXPECT_EQ(o.sock.receive(f, o.ops.now + 5 * kMs), Status::kOk);
  EXPECT_EQ(f.id, 0x181u);
  EXPECT_EQ(f.len, 4);
  EXPECT_EQ(f.data[3], 4);
  EXPECT_FALSE(f.is_fd());
  EXPECT_EQ(o.ops.now, 1'000'000'000 + 2 * kMs);
}

TEST(Receive, TimestampAndKernelDropCount) {
  Opened o;
  RxItem it = FakeSocketOps::classic(0x10, {9});
  it.has_time = true;
  it.time = {1700000000, 123456789};
  it.has_drops = true;
  it.drops = 7;
  o.ops.rx.push_back(it);
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(f.rx_time_ns, 1700000000LL * 1'000'000'000 + 123456789);
  EXPECT_EQ(o.sock.counters().rx_dropped, 7u);
}

TEST(Receive, FdAndExtendedFlags) {
  Opened o([] {
    Options x;
    x.fd = true;
    return x;
  }());
  o.ops.rx.push_back(FakeSocketOps::fd(0x1FFFFFFF | CAN_EFF_FLAG, 48, 0x3C, CANFD_BRS | CANFD_ESI));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_TRUE(f.is_fd());
  EXPECT_TRUE(f.is_extended());
  EXPECT_EQ(f.flags & hal::can_flag::kBrs, hal::can_flag::kBrs);
  EXPECT_EQ(f.flags & hal::can_flag::kEsi, hal::can_flag::kEsi);
  EXPECT_EQ(f.id, 0x1FFFFFFFu);
  EXPECT_EQ(f.len, 48);
  EXPECT_EQ(f.data[47], 0x3C);
}

TEST(Receive, ShortReadIsCountedAndReported) {
  Opened o;
  RxItem it;
  it.bytes.assign(10, 0);
  o.ops.rx.push_back(it);
  hal::CanFrame f;
  EXPECT_EQ(o.sock.try_receive(f), Status::kShortRead);
  EXPECT_EQ(o.sock.counters().rx_short, 1u);
  EXPECT_EQ(o.sock.counters().rx_frames, 0u);
}

TEST(Receive, EagainIsNothingQueuedAndErrnoIsReported) {
  Opened o;
  hal::CanFrame f;
  EXPECT_EQ(o.sock.try_receive(f), Status::kTimeout);
  RxItem down;
  down.error = -ENETDOWN;
  o.ops.rx.push_back(down);
  EXPECT_EQ(o.sock.try_receive(f), Status::kNetworkDown);
  EXPECT_EQ(o.sock.counters().rx_errors, 1u);
}

TEST(Receive, FramesQueuedBeforeAFilterChangeAreFilteredOut) {
  Opened o;
  o.ops.rx.push_back(FakeSocketOps::classic(0x200, {1}));
  o.ops.rx.push_back(FakeSocketOps::classic(0x300 | CAN_EFF_FLAG, {2}));  // extended 0x300: other format
  o.ops.rx.push_back(FakeSocketOps::classic(0x300, {3}));
  const Filter only[] = {Filter::exact(0x300)};
  ASSERT_EQ(o.sock.set_filters(only), Status::kOk);
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(f.id, 0x300u);
  EXPECT_FALSE(f.is_extended());
  EXPECT_EQ(f.data[0], 3);
  EXPECT_EQ(o.sock.counters().rx_filtered, 2u);
  EXPECT_EQ(o.sock.counters().rx_frames, 1u);
}

TEST(Receive, InvertedAndMaskedFilters) {
  Opened o;
  Filter not_0x100{0x100, 0x7FF, false, false, true};
  Filter range_0x580{0x580, 0x780, false, false, false};  // 0x580..0x5FF
  const Filter fs[] = {not_0x100, range_0x580};
  ASSERT_EQ(o.sock.set_filters(fs), Status::kOk);
  o.ops.rx.push_back(FakeSocketOps::classic(0x100, {}));  // rejected by both
  o.ops.rx.push_back(FakeSocketOps::classic(0x5A1, {}));  // passes both
  o.ops.rx.push_back(FakeSocketOps::classic(0x101, {}));  // passes the inverted one
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(f.id, 0x5A1u);
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_EQ(f.id, 0x101u);
  EXPECT_EQ(o.sock.counters().rx_filtered, 1u);
}

TEST(Receive, ErrorFramesBypassDataFilters) {
  Opened o;
  const Filter only[] = {Filter::exact(0x300)};
  ASSERT_EQ(o.sock.set_filters(only), Status::kOk);
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_BUSOFF, {}));
  hal::CanFrame f;
  ASSERT_EQ(o.sock.try_receive(f), Status::kOk);
  EXPECT_TRUE(f.is_error());
}

TEST(NoAllocation, SendAndReceiveAfterOpenDoNotAllocate) {
  Opened o;
  for (int i = 0; i < 100; ++i) o.ops.rx.push_back(FakeSocketOps::classic(0x42, {1, 2}));
  o.ops.rx.push_back(FakeSocketOps::error(CAN_ERR_BUSOFF, {}));
  for (int i = 0; i < 50; ++i) o.ops.send_script.push_back(i % 2 == 0 ? -ENOBUFS : static_cast<ssize_t>(CAN_MTU));
  o.ops.record = false;
  hal::CanFrame f;
  const long before = g_allocs.load();
  for (int i = 0; i < 101; ++i) ASSERT_EQ(o.sock.receive(f, o.ops.now + kMs), Status::kOk);
  EXPECT_EQ(o.sock.receive(f, o.ops.now + kMs), Status::kTimeout);
  for (int i = 0; i < 50; ++i) (void)o.sock.send(f.is_error() ? hal::CanFrame{} : f, o.ops.now + kMs);
  const long after = g_allocs.load();
  EXPECT_EQ(after - before, 0);
  EXPECT_EQ(o.sock.counters().tx_queue_full, 25u);
}

TEST(Move, MovedSocketOwnsTheFd) {
  FakeSocketOps ops;
  {
    Socket a(ops);
    ASSERT_EQ(a.open("vcan0"), Status::kOk);
    Socket b(std::move(a));
    EXPECT_FALSE(a.is_open());  // NOLINT(bugprone-use-after-move)
    EXPECT_TRUE(b.is_open());
    EXPECT_EQ(ops.open_fds, 1);
  }
  EXPECT_EQ(ops.open_fds, 0);
}

TEST(Strings, EveryStatusHasAMessage) {
  for (int i = 0; i < 256; ++i) {
    const char* m = to_string(static_cast<Status>(i));
    ASSERT_NE(m, nullptr);
  }
  EXPECT_STREQ(to_string(Status::kTxQueueFull), "TX queue full (ENOBUFS)");
  EXPECT_STREQ(to_string(BusState::kBusOff), "bus-off");
}

}  // namespace
}  // namespace aslpd::socketcan
