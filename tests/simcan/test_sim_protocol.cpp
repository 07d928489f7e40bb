// The sim protocol's byte layout against frames written by hand from
// docs/sim-protocol.md (not produced by our encoder), and the plant server's
// handling of frames it does not expect.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "aslpd/sim/plant_server.hpp"
#include "aslpd/sim/sim_protocol.hpp"

namespace aslpd {
namespace {

namespace sp = simproto;

// IEEE-754 float32 bit patterns, little-endian: 1.0f = 0x3F800000,
// -2.5f = 0xC0200000, 0.5f = 0x3F000000, 3.0f = 0x40400000.
constexpr std::uint8_t kOne[4] = {0x00, 0x00, 0x80, 0x3F};
constexpr std::uint8_t kMinus2p5[4] = {0x00, 0x00, 0x20, 0xC0};
constexpr std::uint8_t kHalf[4] = {0x00, 0x00, 0x00, 0x3F};
constexpr std::uint8_t kThree[4] = {0x00, 0x00, 0x40, 0x40};

hal::CanFrame bytes(std::uint32_t id, std::initializer_list<std::uint8_t> b) {
  hal::CanFrame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(b.size());
  std::size_t i = 0;
  for (std::uint8_t x : b) f.data[i++] = x;
  return f;
}

TEST(SimProtocol, TorqueFrameLayout) {
  // tick 0x01020304, 2 joints, torques 1.0 and -2.5: 8 + 8 = 16 bytes (an FD length).
  const hal::CanFrame hand =
      bytes(sp::kIdTorque, {0x04, 0x03, 0x02, 0x01, 2, 0, 0, 0, kOne[0], kOne[1], kOne[2], kOne[3],
                            kMinus2p5[0], kMinus2p5[1], kMinus2p5[2], kMinus2p5[3]});
  std::uint32_t tick = 0;
  double tau[2] = {0, 0};
  ASSERT_EQ(sp::decode_torque(hand, 2, tick, tau), sp::Reject::kNone);
  EXPECT_EQ(tick, 0x01020304u);
  EXPECT_EQ(tau[0], 1.0);
  EXPECT_EQ(tau[1], -2.5);
  const double t[2] = {1.0, -2.5};
  const hal::CanFrame enc = sp::encode_torque(0x01020304u, t, 2);
  ASSERT_EQ(enc.len, hand.len);
  EXPECT_EQ(std::memcmp(enc.data.data(), hand.data.data(), hand.len), 0);
}

TEST(SimProtocol, StateFrameLayoutAndParts) {
  // tick 7, 2 joints, part 0, flags 0: q = (0.5, 1.0), qdot = (3.0, -2.5); 8 + 16 = 24 bytes.
  const hal::CanFrame hand = bytes(
      sp::kIdState, {7, 0, 0, 0, 2, 0, 0, 0, kHalf[0], kHalf[1], kHalf[2], kHalf[3], kOne[0],
                     kOne[1], kOne[2], kOne[3], kThree[0], kThree[1], kThree[2], kThree[3],
                     kMinus2p5[0], kMinus2p5[1], kMinus2p5[2], kMinus2p5[3]});
  sp::StateHeader h{};
  double q[sp::kMaxJoints]{}, v[sp::kMaxJoints]{};
  ASSERT_EQ(sp::decode_state(hand, 2, h, q, v), sp::Reject::kNone);
  EXPECT_EQ(h.index, 7u);
  EXPECT_EQ(q[0], 0.5);
  EXPECT_EQ(q[1], 1.0);
  EXPECT_EQ(v[0], 3.0);
  EXPECT_EQ(v[1], -2.5);
  // 12 joints need two frames: 7 + 5 joints (64 and 48 bytes).
  EXPECT_EQ(sp::state_parts(12), 2);
  EXPECT_EQ(sp::state_len(7), 64);
  EXPECT_EQ(sp::state_len(5), 48);
  EXPECT_EQ(sp::torque_len(12), 64);
}

TEST(SimProtocol, DecodersRefuseWhatDoesNotFit) {
  std::uint32_t tick = 0;
  double tau[sp::kMaxJoints]{};
  // Header says 2 joints, frame carries one value: wrong length.
  EXPECT_EQ(sp::decode_torque(bytes(sp::kIdTorque, {0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0x80, 0x3F, 0, 0}),
                              2, tick, tau),
            sp::Reject::kLength);
  // A torque set for one joint on a two-joint plant: never completed from old values.
  EXPECT_EQ(sp::decode_torque(bytes(sp::kIdTorque, {0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0x80, 0x3F}), 2,
                              tick, tau),
            sp::Reject::kJointCount);
  // NaN torque (0x7FC00000).
  EXPECT_EQ(sp::decode_torque(bytes(sp::kIdTorque, {0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0xC0, 0x7F}), 1,
                              tick, tau),
            sp::Reject::kUnknown);
  EXPECT_EQ(sp::decode_torque(bytes(sp::kIdTorque, {0, 0, 0}), 2, tick, tau), sp::Reject::kLength);
  sp::Select s{};
  EXPECT_EQ(sp::decode_select(bytes(sp::kIdSelect, {9, 0, 1, 0, 0, 0, 0x80, 0x3F, 0, 0, 0x80, 0x3A}), s),
            sp::Reject::kUnknown);  // robot 9
}

// The protocol is CAN FD (docs/sim-protocol.md): every encoder marks its frame so, since
// the bus (socketcan::SocketCanBus) sends what the frame says.
TEST(SimProtocol, EveryEncoderMakesAnFdFrame) {
  const double two[2] = {1.0, -1.0};
  sp::Select sel{};
  sel.period_s = 1e-3;
  const hal::CanFrame frames[] = {sp::encode_torque(1, two, 2),
                                  sp::encode_state(sp::kIdState, 1, two, two, 2, 0, 0),
                                  sp::encode_select(sel), sp::encode_ack(sp::Ack{}),
                                  sp::encode_hold(), sp::encode_query()};
  for (const hal::CanFrame& f : frames) {
    EXPECT_TRUE(f.is_fd()) << std::hex << f.id;
    EXPECT_FALSE(f.is_extended() || f.is_error()) << std::hex << f.id;
    EXPECT_TRUE(hal::valid_can_length(f.len, true)) << std::hex << f.id;
  }
  EXPECT_EQ(sp::encode_hold().id, sp::kIdHold);
  EXPECT_EQ(sp::encode_hold().len, 0);
  EXPECT_EQ(sp::encode_query().id, sp::kIdQuery);
  EXPECT_EQ(sp::encode_query().len, 0);
}

// The server, driven frame by frame.
struct Server {
  sim::PlantServer s;
  hal::CanFrame out[sim::PlantServer::kMaxReplies];
  int send(const hal::CanFrame& f) { return s.handle(f, out); }
  void select_and_reset() {
    sp::Select sel{};
    sel.period_s = 1e-3;
    ASSERT_EQ(send(sp::encode_select(sel)), 1);
    sp::Ack a{};
    ASSERT_EQ(sp::decode_ack(out[0], a), sp::Reject::kNone);
    ASSERT_EQ(a.status, 0);
    ASSERT_EQ(a.joints, 2);
    const double q0[2] = {0.0, 1.0}, v0[2] = {3.0, 0.0};
    ASSERT_EQ(send(sp::encode_state(sp::kIdReset, 1, q0, v0, 2, 0, 0)), 1);
    ASSERT_EQ(out[0].id, sp::kIdState);
  }
};

TEST(PlantServer, LockstepOneStepPerTorqueFrameAndStateCarriesNextTick) {
  Server sv;
  sv.select_and_reset();
  sp::StateHeader h{};
  double q[sp::kMaxJoints]{}, v[sp::kMaxJoints]{};
  ASSERT_EQ(sp::decode_state(sv.out[0], 2, h, q, v), sp::Reject::kNone);
  EXPECT_EQ(h.index, 0u);
  EXPECT_FLOAT_EQ(static_cast<float>(q[1]), 1.0F);
  const double tau[2] = {100.0, 10.0};
  for (std::uint32_t k = 0; k < 5; ++k) {
    ASSERT_EQ(sv.send(sp::encode_torque(k, tau, 2)), 1);
    ASSERT_EQ(sp::decode_state(sv.out[0], 2, h, q, v), sp::Reject::kNone);
    EXPECT_EQ(h.index, k + 1);
  }
  EXPECT_EQ(sv.s.counters().ticks_stepped, 5u);
}

TEST(PlantServer, CountsAndNeverActsOnUnexpectedFrames) {
  Server sv;
  const double tau[2] = {1.0, 1.0};
  EXPECT_EQ(sv.send(sp::encode_torque(0, tau, 2)), 0);  // before select
  EXPECT_EQ(sv.s.counters().rejected_not_selected, 1u);
  sv.select_and_reset();
  EXPECT_EQ(sv.send(sp::encode_torque(5, tau, 2)), 0);  // future tick
  EXPECT_EQ(sv.send(sp::encode_torque(0, tau, 2)), 1);  // the expected one
  EXPECT_EQ(sv.send(sp::encode_torque(0, tau, 2)), 0);  // duplicate
  EXPECT_EQ(sv.s.counters().rejected_stale, 2u);
  const double one[1] = {1.0};
  EXPECT_EQ(sv.send(sp::encode_torque(1, one, 1)), 0);  // a joint missing
  EXPECT_EQ(sv.s.counters().rejected_joints, 1u);
  hal::CanFrame bad = sp::encode_torque(1, tau, 2);
  bad.len = 12;  // truncated
  EXPECT_EQ(sv.send(bad), 0);
  EXPECT_EQ(sv.s.counters().rejected_length, 1u);
  EXPECT_EQ(sv.send(bytes(0x10A, {1, 2, 3})), 0);  // unknown command in range
  EXPECT_EQ(sv.s.counters().rejected_unknown, 1u);
  EXPECT_EQ(sv.send(bytes(0x321, {1})), 0);  // not ours at all
  EXPECT_EQ(sv.s.counters().foreign, 1u);
  EXPECT_EQ(sv.s.counters().ticks_stepped, 1u);  // only the one good frame stepped
  EXPECT_EQ(sv.s.expected_tick(), 1u);
}

TEST(PlantServer, HoldBrakesAndRefusesTorqueUntilReset) {
  Server sv;
  sv.select_and_reset();
  const double tau[2] = {1.0, 1.0};
  ASSERT_EQ(sv.send(sp::encode_torque(0, tau, 2)), 1);
  ASSERT_EQ(sv.send(sp::encode_hold()), 1);
  EXPECT_TRUE(sv.s.held());
  EXPECT_EQ(sv.send(sp::encode_torque(1, tau, 2)), 0);
  EXPECT_EQ(sv.s.counters().ticks_stepped, 1u);
}

TEST(PlantServer, PinnedRobotRefusesAnotherSelect) {
  Server sv;
  sv.s.pin_robot(sp::Robot::kFiveBar);
  sp::Select sel{};
  sel.period_s = 1e-3;
  ASSERT_EQ(sv.send(sp::encode_select(sel)), 1);
  sp::Ack a{};
  ASSERT_EQ(sp::decode_ack(sv.out[0], a), sp::Reject::kNone);
  EXPECT_EQ(a.status, 2);
  EXPECT_FALSE(sv.s.selected());
}

}  // namespace
}  // namespace aslpd
