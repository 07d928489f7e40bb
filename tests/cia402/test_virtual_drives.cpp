// The virtual drives' object dictionary, NMT, PDO mapping rules, state machine, SYNC
// timing and watchdogs, by frames written out by hand (no master code involved).
#include <gtest/gtest.h>

#include <cstring>
#include <initializer_list>
#include <vector>

#include "aslpd/sim/serial_arm.hpp"
#include "aslpd/sim/virtual_drives.hpp"

namespace aslpd::sim {
namespace {

CanFrame raw(std::uint32_t id, std::initializer_list<int> bytes) {
  CanFrame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (int b : bytes) f.data[i++] = static_cast<std::uint8_t>(b);
  return f;
}

struct Bench {
  VirtualDrivesConfig cfg{};
  std::unique_ptr<VirtualDrives> vd;
  std::int64_t now = 1'000'000'000;
  CanFrame out[VirtualDrives::kMaxOut];
  std::vector<CanFrame> got;
  explicit Bench(VirtualDrivesConfig c = {}) : cfg(c) {
    cfg.drive[0].node_id = 1;
    cfg.drive[1].node_id = 2;
    vd = std::make_unique<VirtualDrives>(cfg);
    take(vd->boot(now, out));
  }
  void take(int n) {
    got.assign(out, out + n);
  }
  const std::vector<CanFrame>& send(const CanFrame& f) {
    take(vd->handle(f, now, out));
    return got;
  }
  const std::vector<CanFrame>& poll(std::int64_t advance_ns) {
    now += advance_ns;
    take(vd->poll(now, out));
    return got;
  }
  // The single reply, expected to be exactly these bytes.
  void expect_reply(const CanFrame& req, std::uint32_t id, std::initializer_list<int> bytes) {
    send(req);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].id, id);
    ASSERT_EQ(got[0].len, bytes.size());
    std::size_t i = 0;
    for (int b : bytes) {
      EXPECT_EQ(got[0].data[i], b) << "byte " << i;
      ++i;
    }
  }
};

TEST(VirtualDrives, BootUpMessagesAndNmt) {
  Bench b;
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[0].id, 0x701u);
  EXPECT_EQ(b.got[0].len, 1);
  EXPECT_EQ(b.got[0].data[0], 0x00);
  EXPECT_EQ(b.got[1].id, 0x702u);
  EXPECT_EQ(b.vd->nmt_state(0), 0x7F);
  EXPECT_EQ(b.vd->state(0), DriveState::kSwitchOnDisabled);
  b.send(raw(0x000, {0x01, 0x02}));  // start node 2 only
  EXPECT_EQ(b.vd->nmt_state(0), 0x7F);
  EXPECT_EQ(b.vd->nmt_state(1), 0x05);
  b.send(raw(0x000, {0x82, 0x00}));  // reset communication, all
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[0].id, 0x701u);
  EXPECT_EQ(b.got[0].data[0], 0x00);
  EXPECT_EQ(b.vd->nmt_state(1), 0x7F);
  b.send(raw(0x000, {0x02, 0x01}));  // stop node 1: no SDO any more
  EXPECT_EQ(b.vd->nmt_state(0), 0x04);
  b.send(raw(0x601, {0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}));
  EXPECT_TRUE(b.got.empty());
}

TEST(VirtualDrives, SdoServerReadsAndRefuses) {
  Bench b;
  // Read the statusword: switch on disabled 0x0240 (remote bit 9 set), 2 bytes -> 0x4B.
  b.expect_reply(raw(0x601, {0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0}), 0x581, {0x4B, 0x41, 0x60, 0x00, 0x40, 0x02, 0x00, 0x00});
  // Device type 0x00020192 (CiA 402 servo), 4 bytes -> 0x43.
  b.expect_reply(raw(0x602, {0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0}), 0x582, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  // Supported modes 0x6502: bits 7, 8, 9 (CSP, CSV, CST).
  b.expect_reply(raw(0x601, {0x40, 0x02, 0x65, 0x00, 0, 0, 0, 0}), 0x581, {0x43, 0x02, 0x65, 0x00, 0x80, 0x03, 0x00, 0x00});
  // Writing the read-only statusword: abort 0x06010002.
  b.expect_reply(raw(0x601, {0x2B, 0x41, 0x60, 0x00, 0x0F, 0x00, 0, 0}), 0x581, {0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06});
  // Writing read-only position actual.
  b.expect_reply(raw(0x601, {0x23, 0x64, 0x60, 0x00, 1, 2, 3, 4}), 0x581, {0x80, 0x64, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06});
  // Unknown object 0x1234: 0x06020000 (read and write).
  b.expect_reply(raw(0x601, {0x40, 0x34, 0x12, 0x00, 0, 0, 0, 0}), 0x581, {0x80, 0x34, 0x12, 0x00, 0x00, 0x00, 0x02, 0x06});
  b.expect_reply(raw(0x602, {0x2F, 0x34, 0x12, 0x00, 1, 0, 0, 0}), 0x582, {0x80, 0x34, 0x12, 0x00, 0x00, 0x00, 0x02, 0x06});
  // Unknown sub-index 0x6064:05 and 0x1400:03: 0x06090011.
  b.expect_reply(raw(0x601, {0x40, 0x64, 0x60, 0x05, 0, 0, 0, 0}), 0x581, {0x80, 0x64, 0x60, 0x05, 0x11, 0x00, 0x09, 0x06});
  b.expect_reply(raw(0x601, {0x2B, 0x00, 0x14, 0x03, 0, 0, 0, 0}), 0x581, {0x80, 0x00, 0x14, 0x03, 0x11, 0x00, 0x09, 0x06});
  // Controlword (2 bytes) written with 4: length mismatch 0x06070010.
  b.expect_reply(raw(0x601, {0x23, 0x40, 0x60, 0x00, 0x06, 0, 0, 0}), 0x581, {0x80, 0x40, 0x60, 0x00, 0x10, 0x00, 0x07, 0x06});
  // Mode 7 is not supported: value range 0x06090030.
  b.expect_reply(raw(0x601, {0x2F, 0x60, 0x60, 0x00, 0x07, 0, 0, 0}), 0x581, {0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06});
  // Segmented download initiate (e = 0): not supported, 0x05040001.
  b.expect_reply(raw(0x601, {0x21, 0x08, 0x10, 0x00, 10, 0, 0, 0}), 0x581, {0x80, 0x08, 0x10, 0x00, 0x01, 0x00, 0x04, 0x05});
  // A good write: mode 10 -> 0x60 reply, and 0x6061 follows.
  b.expect_reply(raw(0x601, {0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0}), 0x581, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  b.expect_reply(raw(0x601, {0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0}), 0x581, {0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0});
}

TEST(VirtualDrives, PdoMappingOnlyInTheOrderTheSpecRequires) {
  Bench b;
  // RPDO1 is valid by default (0x201): mapping may not change.
  b.expect_reply(raw(0x601, {0x2F, 0x00, 0x16, 0x00, 0x00, 0, 0, 0}), 0x581, {0x80, 0x00, 0x16, 0x00, 0x00, 0x00, 0x01, 0x06});
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x71, 0x60}), 0x581, {0x80, 0x00, 0x16, 0x02, 0x00, 0x00, 0x01, 0x06});
  // Invalidate: 0x1400:1 = 0x80000201.
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x80}), 0x581, {0x60, 0x00, 0x14, 0x01, 0, 0, 0, 0});
  // Entry while sub0 != 0 (it is 1): still refused.
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x71, 0x60}), 0x581, {0x80, 0x00, 0x16, 0x02, 0x00, 0x00, 0x01, 0x06});
  // sub0 = 0, then the entries.
  b.expect_reply(raw(0x601, {0x2F, 0x00, 0x16, 0x00, 0x00, 0, 0, 0}), 0x581, {0x60, 0x00, 0x16, 0x00, 0, 0, 0, 0});
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60}), 0x581, {0x60, 0x00, 0x16, 0x01, 0, 0, 0, 0});
  // Read-only object in an RPDO: cannot be mapped 0x06040041; wrong bit length too.
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x41, 0x60}), 0x581, {0x80, 0x00, 0x16, 0x02, 0x41, 0x00, 0x04, 0x06});
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x16, 0x02, 0x20, 0x00, 0x71, 0x60}), 0x581, {0x80, 0x00, 0x16, 0x02, 0x41, 0x00, 0x04, 0x06});
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x71, 0x60}), 0x581, {0x60, 0x00, 0x16, 0x02, 0, 0, 0, 0});
  b.expect_reply(raw(0x601, {0x2F, 0x00, 0x16, 0x00, 0x02, 0, 0, 0}), 0x581, {0x60, 0x00, 0x16, 0x00, 0, 0, 0, 0});
  // Validate: 0x1400:1 = 0x00000201.
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x00}), 0x581, {0x60, 0x00, 0x14, 0x01, 0, 0, 0, 0});
  // TPDO over 64 bits: 3 x 32 bits refused 0x06040042.
  b.expect_reply(raw(0x601, {0x23, 0x00, 0x18, 0x01, 0x81, 0x01, 0x00, 0x80}), 0x581, {0x60, 0x00, 0x18, 0x01, 0, 0, 0, 0});
  b.expect_reply(raw(0x601, {0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0}), 0x581, {0x60, 0x00, 0x1A, 0x00, 0, 0, 0, 0});
  for (int s = 1; s <= 3; ++s) {
    b.expect_reply(raw(0x601, {0x23, 0x00, 0x1A, s, 0x20, 0x00, 0x64, 0x60}), 0x581, {0x60, 0x00, 0x1A, s, 0, 0, 0, 0});
  }
  b.expect_reply(raw(0x601, {0x2F, 0x00, 0x1A, 0x00, 0x03, 0, 0, 0}), 0x581, {0x80, 0x00, 0x1A, 0x00, 0x42, 0x00, 0x04, 0x06});
}

// Brings both drives to operation enabled in CST by hand-written SDOs and NMT start, with
// RPDO1 = controlword + torque, TPDO1 = position + velocity (sync), TPDO2 = statusword (event).
void bring_up(Bench& b, std::uint16_t event_timer_ms = 0, std::uint32_t consumer = 0) {
  for (int node = 1; node <= 2; ++node) {
    const auto id = static_cast<std::uint32_t>(0x600 + node);
    const std::vector<CanFrame> seq = {
        raw(id, {0x23, 0x00, 0x14, 0x01, 0x00 + node, 0x02, 0x00, 0x80}),
        raw(id, {0x2F, 0x00, 0x14, 0x02, 0x01, 0, 0, 0}),
        raw(id, {0x2B, 0x00, 0x14, 0x05, event_timer_ms & 0xFF, event_timer_ms >> 8, 0, 0}),
        raw(id, {0x2F, 0x00, 0x16, 0x00, 0x00, 0, 0, 0}),
        raw(id, {0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x40, 0x60}),
        raw(id, {0x23, 0x00, 0x16, 0x02, 0x10, 0x00, 0x71, 0x60}),
        raw(id, {0x2F, 0x00, 0x16, 0x00, 0x02, 0, 0, 0}),
        raw(id, {0x23, 0x00, 0x14, 0x01, 0x00 + node, 0x02, 0x00, 0x00}),
        raw(id, {0x23, 0x00, 0x18, 0x01, 0x80 + node, 0x01, 0x00, 0x80}),
        raw(id, {0x2F, 0x00, 0x18, 0x02, 0x01, 0, 0, 0}),
        raw(id, {0x2F, 0x00, 0x1A, 0x00, 0x00, 0, 0, 0}),
        raw(id, {0x23, 0x00, 0x1A, 0x01, 0x20, 0x00, 0x64, 0x60}),
        raw(id, {0x23, 0x00, 0x1A, 0x02, 0x20, 0x00, 0x6C, 0x60}),
        raw(id, {0x2F, 0x00, 0x1A, 0x00, 0x02, 0, 0, 0}),
        raw(id, {0x23, 0x00, 0x18, 0x01, 0x80 + node, 0x01, 0x00, 0x00}),
        raw(id, {0x23, 0x01, 0x18, 0x01, 0x80 + node, 0x02, 0x00, 0x80}),
        raw(id, {0x2F, 0x01, 0x18, 0x02, 0xFF, 0, 0, 0}),
        raw(id, {0x2F, 0x01, 0x1A, 0x00, 0x00, 0, 0, 0}),
        raw(id, {0x23, 0x01, 0x1A, 0x01, 0x10, 0x00, 0x41, 0x60}),
        raw(id, {0x2F, 0x01, 0x1A, 0x00, 0x01, 0, 0, 0}),
        raw(id, {0x23, 0x01, 0x18, 0x01, 0x80 + node, 0x02, 0x00, 0x00}),
        raw(id, {0x23, 0x06, 0x10, 0x00, 0xE8, 0x03, 0x00, 0x00}),  // 0x1006 = 1000 us
        raw(id, {0x23, 0x16, 0x10, 0x01, static_cast<int>(consumer & 0xFF), static_cast<int>((consumer >> 8) & 0xFF),
                 static_cast<int>((consumer >> 16) & 0xFF), 0x00}),
        raw(id, {0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0}),
    };
    for (const CanFrame& f : seq) {
      b.send(f);
      ASSERT_EQ(b.got.size(), 1u);
      ASSERT_EQ(b.got[0].data[0], 0x60) << "node " << node << " refused 0x" << std::hex
                                         << (f.data[1] | (f.data[2] << 8)) << ":" << int(f.data[3]);
    }
  }
  b.send(raw(0x000, {0x01, 0x00}));
  for (int node = 1; node <= 2; ++node) {
    const auto id = static_cast<std::uint32_t>(0x600 + node);
    for (int cw : {0x06, 0x07, 0x0F}) b.send(raw(id, {0x2B, 0x40, 0x60, 0x00, cw, 0, 0, 0}));
  }
  ASSERT_EQ(b.vd->state(0), DriveState::kOperationEnabled);
  ASSERT_EQ(b.vd->state(1), DriveState::kOperationEnabled);
}

TEST(VirtualDrives, PowerStateMachineAndStatuswordEvents) {
  Bench b;
  bring_up(b);
  // Disable voltage on node 1 over SDO: reply, then the TPDO2 event 0x0240.
  b.send(raw(0x601, {0x2B, 0x40, 0x60, 0x00, 0x00, 0, 0, 0}));
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[0].id, 0x581u);
  EXPECT_EQ(b.got[1].id, 0x281u);
  ASSERT_EQ(b.got[1].len, 2);
  EXPECT_EQ(b.got[1].data[0], 0x40);
  EXPECT_EQ(b.got[1].data[1], 0x02);
  EXPECT_TRUE(b.vd->held());
  // Quick stop from operation enabled with 0x605A = 6: stays in quick stop active (0x0217).
  b.send(raw(0x602, {0x2B, 0x5A, 0x60, 0x00, 0x06, 0x00, 0, 0}));
  b.send(raw(0x602, {0x2B, 0x40, 0x60, 0x00, 0x02, 0, 0, 0}));
  EXPECT_EQ(b.vd->state(1), DriveState::kQuickStopActive);
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[1].data[0], 0x17);
  EXPECT_EQ(b.got[1].data[1], 0x02);
  // Enable operation returns from quick stop active (option 5..8).
  b.send(raw(0x602, {0x2B, 0x40, 0x60, 0x00, 0x0F, 0, 0, 0}));
  EXPECT_EQ(b.vd->state(1), DriveState::kOperationEnabled);
  EXPECT_EQ(b.got[1].data[0], 0x37);
  EXPECT_EQ(b.got[1].data[1], 0x12);
}

TEST(VirtualDrives, TorqueAfterSyncKActsFromSyncKPlus1) {
  Bench b;
  bring_up(b);
  // Reset to q = (0, 0), q' = 0 (REAL32 zero) and go.
  b.send(raw(0x601, {0x2F, 0x00, 0x2F, 0x03, 0x01, 0, 0, 0}));
  SerialArmPlant ref{};
  const double z[2] = {0.0, 0.0};
  ref.reset(z, z, 0.0);
  b.send(raw(0x080, {}));  // SYNC 0: sample only
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[0].id, 0x181u);
  EXPECT_EQ(b.got[0].len, 8);
  // Torque 100 per mille of 200 N m = 20 N m on joint 1, written after SYNC 0.
  b.send(raw(0x201, {0x0F, 0x00, 0x64, 0x00}));
  b.send(raw(0x202, {0x0F, 0x00, 0x00, 0x00}));
  b.send(raw(0x080, {}));  // SYNC 1: the period [0, T) ran with the torque latched at SYNC 0 (zero)
  const double zero[2] = {0.0, 0.0};
  ref.step(zero, 1e-3);
  double q[2], v[2], rq[2], rv[2];
  b.vd->plant_state(q, v);
  ref.state(rq, rv);
  EXPECT_EQ(q[0], rq[0]);
  EXPECT_EQ(v[0], rv[0]);
  b.send(raw(0x080, {}));  // SYNC 2: [T, 2T) with 20 N m
  const double tau[2] = {20.0, 0.0};
  ref.step(tau, 1e-3);
  b.vd->plant_state(q, v);
  ref.state(rq, rv);
  EXPECT_EQ(q[0], rq[0]);
  EXPECT_EQ(v[0], rv[0]);
  EXPECT_EQ(v[1], rv[1]);
  // TPDO1 of SYNC 2 carries the position in increments (2^20 per rev), rounded to nearest.
  const std::vector<CanFrame> tp = b.got;
  ASSERT_GE(tp.size(), 1u);
  std::int32_t pos = 0;
  std::memcpy(&pos, tp[0].data.data(), 4);
  EXPECT_EQ(pos, static_cast<std::int32_t>(std::llround(rq[0] * 1048576.0 / (2.0 * 3.14159265358979323846))));
  // An RPDO of the wrong length: EMCY 0x8210, nothing latched.
  b.send(raw(0x201, {0x0F, 0x00, 0x64}));
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x081u);
  EXPECT_EQ(b.got[0].data[0], 0x10);
  EXPECT_EQ(b.got[0].data[1], 0x82);
}

TEST(VirtualDrives, RpdoEventTimerAndMasterHeartbeatOnTheWallClock) {
  {
    Bench b;
    bring_up(b, /*event_timer_ms=*/50);
    b.send(raw(0x201, {0x0F, 0x00, 0x00, 0x00}));  // starts node 1's monitor
    EXPECT_TRUE(b.poll(40'000'000).empty());
    b.poll(20'000'000);  // 60 ms after the last RPDO: EMCY 0x8250, then fault (0x6007 = 1)
    ASSERT_GE(b.got.size(), 2u);
    EXPECT_EQ(b.got[0].id, 0x081u);
    EXPECT_EQ(b.got[0].data[0], 0x50);
    EXPECT_EQ(b.got[0].data[1], 0x82);
    EXPECT_EQ(b.vd->state(0), DriveState::kFault);
    EXPECT_EQ(b.vd->state(1), DriveState::kOperationEnabled);  // its monitor never started
    EXPECT_TRUE(b.vd->held());
  }
  {
    Bench b;
    bring_up(b, 0, (127u << 16) | 100u);  // consume node 127's heartbeat, 100 ms
    b.send(raw(0x77F, {0x05}));
    b.poll(90'000'000);
    EXPECT_EQ(b.vd->state(0), DriveState::kOperationEnabled);
    b.send(raw(0x77F, {0x05}));
    b.poll(101'000'000);
    EXPECT_EQ(b.vd->state(0), DriveState::kFault);
    EXPECT_EQ(b.vd->state(1), DriveState::kFault);
    EXPECT_EQ(b.vd->last_emcy(0), 0x8130);
  }
}

TEST(VirtualDrives, HeartbeatProduction) {
  Bench b;
  b.send(raw(0x601, {0x2B, 0x17, 0x10, 0x00, 0x64, 0x00, 0, 0}));  // 100 ms
  b.poll(0);
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x701u);
  EXPECT_EQ(b.got[0].data[0], 0x7F);
  EXPECT_TRUE(b.poll(50'000'000).empty());
  EXPECT_EQ(b.poll(50'000'000).size(), 1u);
}

}  // namespace
}  // namespace aslpd::sim
