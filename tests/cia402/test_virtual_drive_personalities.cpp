// The virtual drives' personalities (issue 14): each a documented behaviour of real drives,
// checked by raw CAN frames written out by hand from CiA 301 / CiA 402 (no master code):
// SDO upload request 0x40, expedited download 0x2F / 0x2B / 0x23 (1 / 2 / 4 bytes), upload
// reply 0x4F / 0x4B / 0x43, download reply 0x60, abort 0x80 with the code little-endian.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "aslpd/sim/serial_arm.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "vd_bench.hpp"

namespace aslpd::sim {
namespace {

using testing::download;
using testing::raw;
using testing::upload;

std::uint32_t real32(float x) {
  std::uint32_t v = 0;
  std::memcpy(&v, &x, 4);
  return v;
}

struct Bench : testing::VdBench {
  Bench(Personality p1, Personality p2) : VdBench(p1, p2) {}
  explicit Bench(Personality p) : Bench(p, p) {}
  // The single reply to req is exactly these bytes.
  void expect_reply(const CanFrame& req, std::initializer_list<int> bytes) {
    send(req);
    ASSERT_EQ(got.size(), 1u) << "request 0x" << std::hex << (req.data[1] | (req.data[2] << 8)) << ":"
                              << int(req.data[3]);
    EXPECT_EQ(got[0].id, 0x580u + (req.id - 0x600u));
    ASSERT_EQ(got[0].len, bytes.size());
    std::size_t i = 0;
    for (int b : bytes) {
      EXPECT_EQ(got[0].data[i], b) << "byte " << i << " of the reply to 0x" << std::hex
                                   << (req.data[1] | (req.data[2] << 8)) << ":" << int(req.data[3]);
      ++i;
    }
  }
  void expect_abort(const CanFrame& req, std::uint32_t code) {
    expect_reply(req, {0x80, req.data[1], req.data[2], req.data[3], static_cast<int>(code & 0xFF),
                       static_cast<int>((code >> 8) & 0xFF), static_cast<int>((code >> 16) & 0xFF),
                       static_cast<int>((code >> 24) & 0xFF)});
  }
  void expect_ok(const CanFrame& req) {
    expect_reply(req, {0x60, req.data[1], req.data[2], req.data[3], 0, 0, 0, 0});
  }
  // An expedited upload's value (the reply must be one).
  std::uint32_t read(int node, int index, int sub) {
    send(upload(node, index, sub));
    EXPECT_EQ(got.size(), 1u);
    if (got.size() != 1 || (got[0].data[0] & 0xE3) != 0x43) {
      ADD_FAILURE() << "no value for 0x" << std::hex << index << ":" << sub;
      return 0;
    }
    std::uint32_t v = 0;
    for (int b = 0; b < 4; ++b) v |= static_cast<std::uint32_t>(got[0].data[static_cast<std::size_t>(4 + b)]) << (8 * b);
    return v;
  }
  // CST, operation enabled by SDO controlwords (in pre-operational: no statusword events),
  // then NMT start; `period` writes 0x1006 = 1 ms.
  void enable(bool period) {
    for (int node = 1; node <= 2; ++node) {
      if (period) expect_ok(download(node, 0x1006, 0, 4, 1000));
      expect_ok(download(node, 0x6060, 0, 1, 10));
      for (int cw : {0x06, 0x07, 0x0F}) expect_ok(download(node, 0x6040, 0, 2, static_cast<std::uint32_t>(cw)));
    }
    send(raw(0x000, {0x01, 0x00}));
    ASSERT_EQ(vd->state(0), DriveState::kOperationEnabled);
    ASSERT_EQ(vd->state(1), DriveState::kOperationEnabled);
    ASSERT_FALSE(vd->held());
  }
  // The simulation's reset (0x2F00) to q = q1 / q' = v1 on joint 1, zero on joint 2.
  void reset(float q1, float v1) {
    expect_ok(download(1, 0x2F00, 1, 4, real32(q1)));
    expect_ok(download(1, 0x2F00, 2, 4, real32(v1)));
    expect_ok(download(1, 0x2F00, 3, 1, 1));
  }
  void sync() { send(raw(0x080, {})); }
};

constexpr std::uint32_t kNoObject = 0x06020000u;
constexpr std::uint32_t kReadOnly = 0x06010002u;
constexpr std::uint32_t kRange = 0x06090030u;
constexpr std::uint32_t kNotMappable = 0x06040041u;

TEST(VirtualDrivePersonalities, NamesRoundTripAndUnknownNamesAreRefused) {
  EXPECT_EQ(std::size(kPersonalities), 15u);
  for (Personality p : kPersonalities) {
    Personality q = Personality::kSlowSdo;
    if (p == q) q = Personality::kStandard;
    ASSERT_TRUE(personality_from_string(to_string(p), q)) << to_string(p);
    EXPECT_EQ(q, p);
  }
  EXPECT_STREQ(to_string(Personality::kStandard), "standard");
  EXPECT_STREQ(to_string(Personality::kFixedMappingShort), "fixed-mapping-short");
  Personality p = Personality::kSlowBoot;
  EXPECT_FALSE(personality_from_string("Standard", p));
  EXPECT_FALSE(personality_from_string("", p));
  EXPECT_FALSE(personality_from_string("fixed-mapping-", p));
  EXPECT_FALSE(personality_from_string(nullptr, p));
  EXPECT_EQ(p, Personality::kSlowBoot);  // unchanged
  EXPECT_EQ(VirtualDriveParams{}.personality, Personality::kStandard);
}

// The objects the personalities add or remove are as before on a standard node.
TEST(VirtualDrivePersonalities, StandardHasNoneOfThePersonalitiesObjects) {
  Bench b(Personality::kStandard);
  b.expect_abort(upload(1, 0x60A9, 0), kNoObject);
  b.expect_abort(upload(1, 0x607F, 0), kNoObject);
  b.expect_ok(download(1, 0x1006, 0, 4, 1000));
  b.expect_ok(download(1, 0x60C2, 1, 1, 2));
  b.expect_ok(download(1, 0x6007, 0, 2, 2));
  b.expect_reply(upload(1, 0x6080, 0), {0x43, 0x80, 0x60, 0x00, 0xB8, 0x0B, 0x00, 0x00});
  b.expect_reply(upload(1, 0x1803, 1), {0x43, 0x03, 0x18, 0x01, 0x81, 0x04, 0x00, 0x80});
  b.expect_reply(upload(1, 0x1800, 2), {0x4F, 0x00, 0x18, 0x02, 0xFF, 0, 0, 0});
}

TEST(VirtualDrivePersonalities, MinimalPdosHasOnlyRpdo1Tpdo1Tpdo2) {
  Bench b(Personality::kMinimalPdos, Personality::kStandard);
  for (int index : {0x1401, 0x1402, 0x1403, 0x1601, 0x1602, 0x1603, 0x1802, 0x1803, 0x1A02, 0x1A03}) {
    for (int sub : {0, 1}) {
      b.expect_abort(upload(1, index, sub), kNoObject);
      b.expect_abort(download(1, index, sub, 1, 0), kNoObject);
      b.expect_abort(download(1, index, sub, 4, 0x80000000u), kNoObject);
    }
  }
  // What it has.
  b.expect_reply(upload(1, 0x1400, 1), {0x43, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x00});
  b.expect_reply(upload(1, 0x1600, 1), {0x43, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60});
  b.expect_reply(upload(1, 0x1800, 1), {0x43, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x00});
  b.expect_reply(upload(1, 0x1801, 1), {0x43, 0x01, 0x18, 0x01, 0x81, 0x02, 0x00, 0x80});
  b.expect_reply(upload(1, 0x1A01, 0), {0x4F, 0x01, 0x1A, 0x00, 0x00, 0, 0, 0});
  // The standard node on the same bus has all four.
  b.expect_reply(upload(2, 0x1803, 1), {0x43, 0x03, 0x18, 0x01, 0x82, 0x04, 0x00, 0x80});
  b.expect_reply(upload(2, 0x1A03, 0), {0x4F, 0x03, 0x1A, 0x00, 0x00, 0, 0, 0});
  // Operational with SYNCs: the absent PDOs send nothing (only TPDO1 exists, event-driven).
  b.send(raw(0x000, {0x01, 0x01}));
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x181u);  // TPDO1 statusword event on entering operational
  for (int k = 0; k < 3; ++k) {
    b.sync();
    EXPECT_TRUE(b.got.empty());
  }
  // Reset communication keeps them absent.
  b.send(raw(0x000, {0x82, 0x01}));
  b.expect_abort(upload(1, 0x1802, 1), kNoObject);
}

TEST(VirtualDrivePersonalities, RoInterpolationHoldsOneMillisecondAndHasNo1006) {
  Bench b(Personality::kRoInterpolation);
  b.expect_reply(upload(1, 0x60C2, 1), {0x4F, 0xC2, 0x60, 0x01, 0x01, 0, 0, 0});
  b.expect_reply(upload(1, 0x60C2, 2), {0x4F, 0xC2, 0x60, 0x02, 0xFD, 0, 0, 0});
  b.expect_abort(download(1, 0x60C2, 1, 1, 2), kReadOnly);
  b.expect_abort(download(1, 0x60C2, 2, 1, 0xFC), kReadOnly);
  b.expect_abort(download(1, 0x60C2, 1, 1, 1), kReadOnly);  // even the value it holds
  b.expect_abort(upload(1, 0x1006, 0), kNoObject);
  b.expect_abort(download(1, 0x1006, 0, 4, 1000), kNoObject);
  b.expect_reply(upload(1, 0x60C2, 1), {0x4F, 0xC2, 0x60, 0x01, 0x01, 0, 0, 0});
  // The period is 0x60C2's 1 ms: without any 0x1006 the arm advances 1 ms per SYNC, with the
  // torque (100 per mille of 200 N m on joint 1) latched at the previous SYNC.
  b.enable(/*period=*/false);
  b.reset(0.0f, 0.0f);
  b.sync();  // sample only
  b.expect_ok(download(1, 0x6071, 0, 2, 100));
  b.sync();
  b.sync();
  EXPECT_EQ(b.vd->counters().steps, 2u);
  SerialArmPlant ref{};
  const double z[2] = {0.0, 0.0};
  ref.reset(z, z, 0.0);
  ref.step(z, 1e-3);
  const double tau[2] = {100.0 * (200000.0 * 1e-6 * 1.0), 0.0};
  ref.step(tau, 1e-3);
  double q[2], v[2], rq[2], rv[2];
  b.vd->plant_state(q, v);
  ref.state(rq, rv);
  EXPECT_DOUBLE_EQ(q[0], rq[0]);
  EXPECT_DOUBLE_EQ(v[0], rv[0]);
  EXPECT_NE(v[0], 0.0);
}

TEST(VirtualDrivePersonalities, NoSpeedLimitHas607FInsteadAndFaultsOnLostCommunication) {
  Bench b(Personality::kNoSpeedLimit);
  b.expect_abort(upload(1, 0x6080, 0), kNoObject);
  b.expect_abort(download(1, 0x6080, 0, 4, 3000), kNoObject);
  b.expect_abort(upload(1, 0x6007, 0), kNoObject);
  b.expect_abort(download(1, 0x6007, 0, 2, 0), kNoObject);
  // 0x607F: UNSIGNED32 (reply 0x43), rw, in 0x606C units: 50 rev/s x 2^20 = 0x03200000.
  b.expect_reply(upload(1, 0x607F, 0), {0x43, 0x7F, 0x60, 0x00, 0x00, 0x00, 0x20, 0x03});
  b.expect_ok(download(1, 0x607F, 0, 4, 0x00123456u));
  b.expect_reply(upload(1, 0x607F, 0), {0x43, 0x7F, 0x60, 0x00, 0x56, 0x34, 0x12, 0x00});
  b.expect_abort(download(1, 0x607F, 0, 2, 1), 0x06070010u);  // UNSIGNED32 only
  // Heartbeat loss: consume node 127's heartbeat at 100 ms; it stops -> EMCY 0x8130, fault.
  b.enable(true);
  b.expect_ok(download(1, 0x1016, 1, 4, (127u << 16) | 100u));
  b.send(raw(0x77F, {0x05}));
  b.poll(90'000'000);
  EXPECT_EQ(b.vd->state(0), DriveState::kOperationEnabled);
  b.poll(11'000'000);
  EXPECT_EQ(b.vd->state(0), DriveState::kFault);
  EXPECT_EQ(b.vd->last_emcy(0), 0x8130);
  ASSERT_FALSE(b.got.empty());
  EXPECT_EQ(b.got[0].id, 0x081u);
  // RPDO timeout on node 2 (event timer 50 ms on its RPDO1 = controlword): fault too.
  b.expect_ok(download(2, 0x1400, 5, 2, 50));
  b.send(raw(0x202, {0x0F, 0x00}));
  b.poll(60'000'000);
  EXPECT_EQ(b.vd->state(1), DriveState::kFault);
  EXPECT_EQ(b.vd->last_emcy(1), 0x8250);
}

TEST(VirtualDrivePersonalities, FixedMappingIsReadOnlyInAnotherOrderAndThePdosFollowIt) {
  Bench b(Personality::kFixedMapping, Personality::kStandard);
  b.expect_reply(upload(1, 0x1600, 0), {0x4F, 0x00, 0x16, 0x00, 0x02, 0, 0, 0});
  b.expect_reply(upload(1, 0x1600, 1), {0x43, 0x00, 0x16, 0x01, 0x10, 0x00, 0x71, 0x60});
  b.expect_reply(upload(1, 0x1600, 2), {0x43, 0x00, 0x16, 0x02, 0x10, 0x00, 0x40, 0x60});
  b.expect_reply(upload(1, 0x1A00, 0), {0x4F, 0x00, 0x1A, 0x00, 0x02, 0, 0, 0});
  b.expect_reply(upload(1, 0x1A00, 1), {0x43, 0x00, 0x1A, 0x01, 0x20, 0x00, 0x6C, 0x60});
  b.expect_reply(upload(1, 0x1A00, 2), {0x43, 0x00, 0x1A, 0x02, 0x20, 0x00, 0x64, 0x60});
  b.expect_reply(upload(1, 0x1A01, 0), {0x4F, 0x01, 0x1A, 0x00, 0x01, 0, 0, 0});
  b.expect_reply(upload(1, 0x1A01, 1), {0x43, 0x01, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60});
  // Read-only on every sub, also with the PDO invalid (the order CiA 301 asks for).
  b.expect_ok(download(1, 0x1400, 1, 4, 0x80000201u));
  b.expect_ok(download(1, 0x1800, 1, 4, 0x80000181u));
  for (int index : {0x1600, 0x1A00, 0x1A01}) {
    b.expect_abort(download(1, index, 0, 1, 0), kReadOnly);
    for (int sub = 1; sub <= 8; ++sub) b.expect_abort(download(1, index, sub, 4, 0x60400010u), kReadOnly);
  }
  // Mapping objects of the other PDOs and the communication objects stay writable.
  b.expect_ok(download(1, 0x1A02, 0, 1, 0));
  b.expect_ok(download(1, 0x1400, 1, 4, 0x00000201u));
  b.expect_ok(download(1, 0x1800, 2, 1, 1));  // TPDO1 synchronous, every SYNC
  b.expect_ok(download(1, 0x1800, 5, 2, 0));
  b.expect_ok(download(1, 0x1800, 1, 4, 0x00000181u));
  b.expect_ok(download(1, 0x1801, 1, 4, 0x00000281u));
  // Node 2 enabled by SDO; node 1 by its RPDO1 = torque (16) then controlword (16), latched
  // at each SYNC.
  b.expect_ok(download(1, 0x6060, 0, 1, 10));
  b.expect_ok(download(2, 0x1006, 0, 4, 1000));
  b.expect_ok(download(2, 0x6060, 0, 1, 10));
  for (int cw : {0x06, 0x07, 0x0F}) b.expect_ok(download(2, 0x6040, 0, 2, static_cast<std::uint32_t>(cw)));
  b.send(raw(0x000, {0x01, 0x00}));
  for (int cw : {0x06, 0x07, 0x0F}) {
    b.send(raw(0x201, {0x00, 0x00, cw, 0x00}));
    EXPECT_TRUE(b.got.empty());
    b.sync();
  }
  ASSERT_EQ(b.vd->state(0), DriveState::kOperationEnabled);
  b.send(raw(0x201, {0x64, 0x00, 0x0F, 0x00}));
  b.sync();
  b.expect_reply(upload(1, 0x6071, 0), {0x4B, 0x71, 0x60, 0x00, 0x64, 0x00, 0, 0});
  b.expect_reply(upload(1, 0x6040, 0), {0x4B, 0x40, 0x60, 0x00, 0x0F, 0x00, 0, 0});
  // TPDO1 at a SYNC: velocity first, then position (joint 1 at q = 0.5 rad, q' = 1 rad/s).
  b.expect_ok(download(1, 0x6071, 0, 2, 0));
  b.reset(0.5f, 1.0f);
  b.sync();
  const CanFrame* tp = nullptr;
  for (const CanFrame& f : b.got) {
    if (f.id == 0x181u) tp = &f;
  }
  ASSERT_NE(tp, nullptr);
  ASSERT_EQ(tp->len, 8);
  std::int32_t vel = 0, pos = 0;
  std::memcpy(&vel, tp->data.data(), 4);
  std::memcpy(&pos, tp->data.data() + 4, 4);
  const double units_per_rad = 1048576.0 / (2.0 * std::numbers::pi);
  EXPECT_EQ(vel, static_cast<std::int32_t>(std::llround(1.0 * units_per_rad)));
  EXPECT_EQ(pos, static_cast<std::int32_t>(std::llround(0.5 * units_per_rad)));
  // The statusword TPDO2 (event) carries 0x6041 alone.
  b.send(download(1, 0x6040, 0, 2, 0x07));  // switched on: the reply, then the event
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[0].id, 0x581u);
  EXPECT_EQ(b.got[0].data[0], 0x60);
  EXPECT_EQ(b.got[1].id, 0x281u);
  ASSERT_EQ(b.got[1].len, 2);
  EXPECT_EQ(b.got[1].data[0], 0x33);
  EXPECT_EQ(b.got[1].data[1], 0x02);
}

TEST(VirtualDrivePersonalities, FixedMappingShortHasNoVelocityInAnyPdo) {
  Bench b(Personality::kFixedMappingShort, Personality::kStandard);
  b.expect_reply(upload(1, 0x1A00, 0), {0x4F, 0x00, 0x1A, 0x00, 0x01, 0, 0, 0});
  b.expect_reply(upload(1, 0x1A00, 1), {0x43, 0x00, 0x1A, 0x01, 0x20, 0x00, 0x64, 0x60});
  b.expect_reply(upload(1, 0x1A00, 2), {0x43, 0x00, 0x1A, 0x02, 0x00, 0x00, 0x00, 0x00});
  b.expect_reply(upload(1, 0x1600, 1), {0x43, 0x00, 0x16, 0x01, 0x10, 0x00, 0x71, 0x60});
  b.expect_abort(download(1, 0x1A00, 1, 4, 0x606C0020u), kReadOnly);
  // Nor can a master put 0x606C into a free PDO: not mappable; the position can.
  b.expect_ok(download(1, 0x1A02, 0, 1, 0));
  b.expect_abort(download(1, 0x1A02, 1, 4, 0x606C0020u), kNotMappable);
  b.expect_ok(download(1, 0x1A02, 1, 4, 0x60640020u));
  // The standard node maps 0x606C.
  b.expect_ok(download(2, 0x1A02, 0, 1, 0));
  b.expect_ok(download(2, 0x1A02, 1, 4, 0x606C0020u));
  // 0x606C is still readable by SDO.
  b.expect_reply(upload(1, 0x606C, 0), {0x43, 0x6C, 0x60, 0x00, 0, 0, 0, 0});
  // TPDO1 at a SYNC: 4 bytes, the position.
  b.expect_ok(download(1, 0x1800, 1, 4, 0x80000181u));
  b.expect_ok(download(1, 0x1800, 2, 1, 1));
  b.expect_ok(download(1, 0x1800, 1, 4, 0x00000181u));
  b.send(raw(0x000, {0x01, 0x01}));
  b.reset(0.5f, 1.0f);
  b.sync();
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x181u);
  ASSERT_EQ(b.got[0].len, 4);
  std::int32_t pos = 0;
  std::memcpy(&pos, b.got[0].data.data(), 4);
  EXPECT_EQ(pos, static_cast<std::int32_t>(std::llround(0.5 * 1048576.0 / (2.0 * std::numbers::pi))));
}

TEST(VirtualDrivePersonalities, RpmVelocityReportsRpmAnd60A9) {
  Bench b(Personality::kRpmVelocity, Personality::kStandard);
  // 0x60A9 = 0x00B44700 (UNSIGNED32, 0x43), read-only.
  b.expect_reply(upload(1, 0x60A9, 0), {0x43, 0xA9, 0x60, 0x00, 0x00, 0x47, 0xB4, 0x00});
  b.expect_abort(download(1, 0x60A9, 0, 4, 0x00B50300u), kReadOnly);
  b.expect_abort(upload(2, 0x60A9, 0), kNoObject);
  // Both joints at one motor revolution per second: node 1 says 60 (rpm), node 2 2^20 (inc/s).
  const auto rev_s = static_cast<float>(2.0 * std::numbers::pi);
  b.expect_ok(download(1, 0x2F00, 2, 4, real32(rev_s)));
  b.expect_ok(download(2, 0x2F00, 2, 4, real32(rev_s)));
  b.expect_ok(download(1, 0x2F00, 3, 1, 1));
  b.sync();
  EXPECT_EQ(b.read(1, 0x606C, 0), 60u);
  EXPECT_EQ(b.read(2, 0x606C, 0), 1048576u);
  // The rpm holds whatever the params said (a user's configuration of increments/s).
  VirtualDrivesConfig c{};
  c.count = 1;
  c.drive[0].personality = Personality::kRpmVelocity;
  c.drive[0].velocity_units_per_rev_s = 4096.0;
  VirtualDrives vd(c);
  CanFrame out[VirtualDrives::kMaxOut];
  vd.boot(0, out);
  vd.handle(download(1, 0x2F00, 2, 4, real32(rev_s)), 0, out);
  vd.handle(download(1, 0x2F00, 3, 1, 1), 0, out);
  vd.handle(raw(0x080, {}), 0, out);
  ASSERT_EQ(vd.handle(upload(1, 0x606C, 0), 0, out), 1);
  EXPECT_EQ(out[0].data[4], 60);
}

TEST(VirtualDrivePersonalities, CyclicStatusOnlyRefusesEventDrivenTpdos) {
  Bench b(Personality::kCyclicStatusOnly, Personality::kStandard);
  b.expect_reply(upload(1, 0x1800, 2), {0x4F, 0x00, 0x18, 0x02, 0x01, 0, 0, 0});  // default: sync
  for (int index : {0x1800, 0x1801, 0x1802, 0x1803}) {
    b.expect_abort(download(1, index, 2, 1, 255), kRange);
    b.expect_abort(download(1, index, 2, 1, 254), kRange);
    b.expect_abort(download(1, index, 2, 1, 241), kRange);
    b.expect_ok(download(1, index, 2, 1, 240));
    b.expect_ok(download(1, index, 2, 1, 0));
    b.expect_ok(download(1, index, 2, 1, 1));
  }
  b.expect_ok(download(1, 0x1400, 2, 1, 255));  // RPDOs: unaffected
  b.expect_ok(download(2, 0x1800, 2, 1, 255));  // the standard node: event-driven allowed
  // No statusword event: entering operational sends nothing, the SYNC sends TPDO1.
  b.send(raw(0x000, {0x01, 0x01}));
  EXPECT_TRUE(b.got.empty());
  b.expect_ok(download(1, 0x6040, 0, 2, 0x06));  // ready to switch on: no event frame
  b.sync();
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x181u);
  ASSERT_EQ(b.got[0].len, 2);
  EXPECT_EQ(b.got[0].data[0], 0x31);
  EXPECT_EQ(b.got[0].data[1], 0x02);
}

// One run: reset to rest, 100 per mille on joint 1 from SYNC 1; joint 1's velocity after
// SYNC 2 minus that of the same two periods without torque.
double velocity_from_torque(Personality p) {
  Bench b(p);
  b.enable(true);
  b.reset(0.0f, 0.0f);
  b.sync();
  b.expect_ok(download(1, 0x6071, 0, 2, 100));
  b.sync();
  b.sync();
  double q[2], v[2], rq[2], rv[2];
  b.vd->plant_state(q, v);
  SerialArmPlant ref{};
  const double z[2] = {0.0, 0.0};
  ref.reset(z, z, 0.0);
  ref.step(z, 1e-3);
  ref.step(z, 1e-3);
  ref.state(rq, rv);
  return v[0] - rv[0];
}

TEST(VirtualDrivePersonalities, ScaleMismatchRatesTheDriveAtOneTwentiethAndThePhysicsFollows) {
  {
    Bench b(Personality::kScaleMismatch, Personality::kStandard);
    b.expect_reply(upload(1, 0x6076, 0), {0x43, 0x76, 0x60, 0x00, 0x10, 0x27, 0x00, 0x00});  // 10000 mN m
    b.expect_reply(upload(2, 0x6076, 0), {0x43, 0x76, 0x60, 0x00, 0x40, 0x0D, 0x03, 0x00});  // 200000
  }
  // 100 per mille of the drive's 10 N m = 1 N m, where the params (200 N m) expect 20 N m.
  Bench b(Personality::kScaleMismatch);
  b.enable(true);
  b.reset(0.0f, 0.0f);
  b.sync();
  b.expect_ok(download(1, 0x6071, 0, 2, 100));
  b.sync();
  b.sync();
  SerialArmPlant ref{};
  const double z[2] = {0.0, 0.0};
  ref.reset(z, z, 0.0);
  ref.step(z, 1e-3);
  const double tau[2] = {100.0 * (10000.0 * 1e-6 * 1.0), 0.0};
  ref.step(tau, 1e-3);
  double q[2], v[2], rq[2], rv[2];
  b.vd->plant_state(q, v);
  ref.state(rq, rv);
  EXPECT_DOUBLE_EQ(v[0], rv[0]);
  EXPECT_DOUBLE_EQ(q[0], rq[0]);
  // The same command accelerates the arm 20x less than on standard drives.
  const double standard = velocity_from_torque(Personality::kStandard);
  const double mismatch = velocity_from_torque(Personality::kScaleMismatch);
  ASSERT_GT(std::fabs(mismatch), 0.0);
  EXPECT_NEAR(standard / mismatch, 20.0, 0.2);
}

TEST(VirtualDrivePersonalities, SlowBootIsSilentForThreeSecondsAfterPowerOnAndResets) {
  Bench b(Personality::kSlowBoot, Personality::kStandard);
  ASSERT_EQ(b.got.size(), 1u);  // only node 2's boot-up
  EXPECT_EQ(b.got[0].id, 0x702u);
  EXPECT_EQ(b.vd->nmt_state(0), 0x00);
  const auto silent_until_boot_up = [&](const char* when) {
    SCOPED_TRACE(when);
    EXPECT_TRUE(b.send(upload(1, 0x1000, 0)).empty());
    EXPECT_TRUE(b.send(download(1, 0x1017, 0, 2, 10)).empty());
    EXPECT_TRUE(b.send(raw(0x000, {0x01, 0x01})).empty());  // NMT start: ignored
    EXPECT_EQ(b.vd->nmt_state(0), 0x00);
    EXPECT_TRUE(b.poll(1'000'000'000).empty());
    EXPECT_TRUE(b.send(upload(1, 0x6041, 0)).empty());
    EXPECT_TRUE(b.poll(1'999'999'999).empty());  // 1 ns before 3 s
    b.poll(1);
    ASSERT_EQ(b.got.size(), 1u);
    EXPECT_EQ(b.got[0].id, 0x701u);
    ASSERT_EQ(b.got[0].len, 1);
    EXPECT_EQ(b.got[0].data[0], 0x00);
    EXPECT_EQ(b.vd->nmt_state(0), 0x7F);
    EXPECT_EQ(b.vd->state(0), DriveState::kSwitchOnDisabled);
    b.expect_reply(upload(1, 0x1000, 0), {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
    b.expect_reply(upload(1, 0x1017, 0), {0x4B, 0x17, 0x10, 0x00, 0x00, 0x00, 0, 0});  // nothing was written
  };
  silent_until_boot_up("power-on");
  // Reset communication of node 1: silent again, boot-up 3 s later; node 2 unaffected.
  b.send(raw(0x000, {0x82, 0x01}));
  EXPECT_TRUE(b.got.empty());
  b.expect_reply(upload(2, 0x1000, 0), {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  silent_until_boot_up("reset communication");
  // Reset node (all nodes): node 2 boots at once, node 1 after 3 s.
  b.send(raw(0x000, {0x81, 0x00}));
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x702u);
  silent_until_boot_up("reset node");
}

TEST(VirtualDrivePersonalities, SlowSdoRepliesTwentyMillisecondsLate) {
  Bench b(Personality::kSlowSdo, Personality::kStandard);
  EXPECT_TRUE(b.send(upload(1, 0x6041, 0)).empty());
  EXPECT_TRUE(b.poll(19'999'999).empty());
  b.poll(1);
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x581u);
  const std::uint8_t want[8] = {0x4B, 0x41, 0x60, 0x00, 0x40, 0x02, 0x00, 0x00};
  EXPECT_EQ(std::memcmp(b.got[0].data.data(), want, 8), 0);
  EXPECT_TRUE(b.poll(100'000'000).empty());  // once
  // The standard node answers at once.
  b.expect_reply(upload(2, 0x6041, 0), {0x4B, 0x41, 0x60, 0x00, 0x40, 0x02, 0x00, 0x00});
  // A write acts at once, only its confirmation is late; aborts are late too.
  EXPECT_TRUE(b.send(download(1, 0x6040, 0, 2, 0x06)).empty());
  EXPECT_EQ(b.vd->state(0), DriveState::kReady);
  b.poll(10'000'000);
  EXPECT_TRUE(b.got.empty());
  EXPECT_TRUE(b.send(upload(1, 0x1234, 0)).empty());  // 10 ms later: a second one held
  b.poll(10'000'000);
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].data[0], 0x60);
  EXPECT_EQ(b.got[0].data[1], 0x40);
  EXPECT_TRUE(b.poll(9'999'999).empty());
  b.poll(1);
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].data[0], 0x80);
  EXPECT_EQ(b.got[0].data[6], 0x02);
  EXPECT_EQ(b.got[0].data[7], 0x06);
  EXPECT_EQ(b.vd->counters().sdo_delayed, 3u);
}

}  // namespace
}  // namespace aslpd::sim
