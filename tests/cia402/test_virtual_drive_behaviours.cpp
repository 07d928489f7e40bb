// The virtual drives' behaviours of real drives that the master's safety side needs as its
// test partner: statusword bit 12 in CST ("drive follows the command value") and the
// torque-ignored personality, bit 11 ("internal limit active") and current-limit,
// faulted-at-boot, the fault-reaction objects 0x605A/B/C/E and the 0x1007 synchronous
// window (late RPDOs discarded), fixed-reactions, and the holding brake (0x60FE:1 in RPDO1,
// applied by the drive itself whenever its power stage goes off, with the time recorded).
// Raw CAN frames written out by hand from CiA 301 / CiA 402 (no master code): SDO upload
// request 0x40, expedited download 0x2F / 0x2B / 0x23 (1 / 2 / 4 bytes), download reply
// 0x60, abort 0x80 with the code little-endian.
#include <gtest/gtest.h>

#include <initializer_list>
#include <memory>
#include <vector>

#include "aslpd/sim/virtual_drives.hpp"
#include "vd_bench.hpp"

namespace aslpd::sim {
namespace {

using testing::byte;
using testing::download;
using testing::raw;
using testing::upload;

// RPDO1 of node: controlword, target torque (per mille) and, with `brake`, 0x60FE:1.
CanFrame rpdo1(int node, int cw, int torque_pm) {
  const auto t = static_cast<std::uint32_t>(static_cast<std::uint16_t>(torque_pm));
  return raw(static_cast<std::uint32_t>(0x200 + node),
             {cw & 0xFF, cw >> 8, byte(t, 0), byte(t, 1)});
}
CanFrame rpdo1(int node, int cw, int torque_pm, std::uint32_t outputs) {
  const auto t = static_cast<std::uint32_t>(static_cast<std::uint16_t>(torque_pm));
  return raw(static_cast<std::uint32_t>(0x200 + node),
             {cw & 0xFF, cw >> 8, byte(t, 0), byte(t, 1), byte(outputs, 0), byte(outputs, 1),
              byte(outputs, 2), byte(outputs, 3)});
}

constexpr std::uint32_t kReadOnly = 0x06010002u;
constexpr std::uint32_t kRange = 0x06090030u;
constexpr std::int64_t kMs = 1'000'000;

struct Bench : testing::VdBench {
  Bench(Personality p1, Personality p2) : VdBench(p1, p2) {}
  explicit Bench(Personality p) : Bench(p, p) {}
  // The reply to an SDO request: its first byte and its 32-bit data field.
  std::uint32_t reply(const CanFrame& req, int& cmd) {
    send(req);
    cmd = -1;
    for (const CanFrame& f : got) {
      if (f.id != 0x580u + (req.id - 0x600u)) continue;
      cmd = f.data[0];
      std::uint32_t v = 0;
      for (int b = 0; b < 4; ++b)
        v |= static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(4 + b)]) << (8 * b);
      return v;
    }
    ADD_FAILURE() << "no SDO reply";
    return 0;
  }
  std::uint32_t read(int node, int index, int sub) {
    int cmd = 0;
    const std::uint32_t v = reply(upload(node, index, sub), cmd);
    EXPECT_EQ(cmd & 0xE3, 0x43) << std::hex << index << ":" << sub;
    return v;
  }
  void ok(const CanFrame& req) {
    int cmd = 0;
    reply(req, cmd);
    EXPECT_EQ(cmd, 0x60) << "download 0x" << std::hex << (req.data[1] | (req.data[2] << 8))
                         << " refused";
  }
  void refused(const CanFrame& req, std::uint32_t code) {
    int cmd = 0;
    const std::uint32_t v = reply(req, cmd);
    EXPECT_EQ(cmd, 0x80) << "download 0x" << std::hex << (req.data[1] | (req.data[2] << 8))
                         << " accepted";
    EXPECT_EQ(v, code) << std::hex << v;
  }
  // Mode 10, operation enabled by SDO controlwords, then NMT start (0x1006 = 1 ms).
  void enable(int node) {
    ok(download(node, 0x1006, 0, 4, 1000));
    ok(download(node, 0x6060, 0, 1, 10));
    for (int cw : {0x06, 0x07, 0x0F})
      ok(download(node, 0x6040, 0, 2, static_cast<std::uint32_t>(cw)));
    send(raw(0x000, {0x01, node}));
    ASSERT_EQ(vd->state(node - 1), DriveState::kOperationEnabled);
  }
  std::uint16_t statusword(int node) { return static_cast<std::uint16_t>(read(node, 0x6041, 0)); }
  std::int16_t torque_actual(int node) { return static_cast<std::int16_t>(read(node, 0x6077, 0)); }
  void sync() { send(raw(0x080, {})); }
};

// RPDO1 = controlword, target torque and, with `brake`, 0x60FE:1 (64 bits; the brake then
// owned by the master and applied), synchronous.
void map_rpdo1(Bench& b, int node, bool brake) {
  const auto cob = static_cast<std::uint32_t>(0x200 + node);
  b.ok(download(node, 0x1400, 1, 4, 0x80000000u | cob));
  b.ok(download(node, 0x1400, 2, 1, 1));
  b.ok(download(node, 0x1600, 0, 1, 0));
  b.ok(download(node, 0x1600, 1, 4, 0x60400010u));
  b.ok(download(node, 0x1600, 2, 4, 0x60710010u));
  if (brake) b.ok(download(node, 0x1600, 3, 4, 0x60FE0120u));
  b.ok(download(node, 0x1600, 0, 1, brake ? 3u : 2u));
  b.ok(download(node, 0x1400, 1, 4, cob));
  if (brake) {
    b.ok(download(node, 0x60FE, 1, 4, 1));  // applied
    b.ok(download(node, 0x60FE, 2, 4, 1));  // owned by the master
  }
}

TEST(VirtualDriveBehaviours, Bit12FollowsTheCommandOnlyInOperationEnabledCst) {
  Bench b(Personality::kStandard);
  EXPECT_EQ(b.statusword(1) & 0x1000, 0);  // switch on disabled
  b.ok(download(1, 0x6060, 0, 1, 10));
  b.ok(download(1, 0x6040, 0, 2, 0x06));
  EXPECT_EQ(b.statusword(1), 0x0231);
  b.ok(download(1, 0x6040, 0, 2, 0x07));
  EXPECT_EQ(b.statusword(1), 0x0233);
  b.ok(download(1, 0x6040, 0, 2, 0x0F));
  EXPECT_EQ(b.statusword(1), 0x1237);  // operation enabled in CST: target torque used
  // Another mode (CSP, which this drive does not follow): bit 12 = 0, and back.
  b.ok(download(1, 0x6060, 0, 1, 8));
  EXPECT_EQ(b.statusword(1), 0x0237);
  b.ok(download(1, 0x6060, 0, 1, 10));
  EXPECT_EQ(b.statusword(1), 0x1237);
  b.ok(download(1, 0x6040, 0, 2, 0x07));
  EXPECT_EQ(b.statusword(1), 0x0233);
}

TEST(VirtualDriveBehaviours, TorqueIgnoredKeepsBit12ClearAndAppliesNoTorque) {
  Bench b(Personality::kStandard, Personality::kTorqueIgnored);
  for (int node = 1; node <= 2; ++node) {
    map_rpdo1(b, node, false);
    b.ok(download(node, 0x6071, 0, 2, 200));
  }
  b.enable(1);
  b.enable(2);
  EXPECT_EQ(b.statusword(1), 0x1237);
  EXPECT_EQ(b.statusword(2), 0x0237);  // operation enabled, but not following
  EXPECT_EQ(b.vd->enable_torque_pm(0), 200);
  EXPECT_EQ(b.vd->enable_torque_pm(1), 0);
  b.send(rpdo1(1, 0x0F, 300));
  b.send(rpdo1(2, 0x0F, 300));
  b.sync();  // latches
  b.sync();  // samples 0x6077
  EXPECT_EQ(b.torque_actual(1), 300);
  EXPECT_EQ(b.torque_actual(2), 0);
  EXPECT_EQ(b.vd->state(1), DriveState::kOperationEnabled);
  EXPECT_EQ(b.statusword(2), 0x0237);
}

TEST(VirtualDriveBehaviours, Bit11WhileTheAppliedTorqueIsClipped) {
  Bench b(Personality::kStandard, Personality::kCurrentLimit);
  map_rpdo1(b, 1, false);
  map_rpdo1(b, 2, false);
  b.enable(1);
  b.enable(2);
  // Standard: clipped by 0x6072 only.
  b.ok(download(1, 0x6072, 0, 2, 100));
  b.send(rpdo1(1, 0x0F, 250));
  b.sync();
  EXPECT_EQ(b.statusword(1), 0x1A37);  // bit 11 with bit 12
  b.sync();
  EXPECT_EQ(b.torque_actual(1), 100);
  b.send(rpdo1(1, 0x0F, -99));
  b.sync();
  EXPECT_EQ(b.statusword(1), 0x1237);
  b.sync();
  EXPECT_EQ(b.torque_actual(1), -99);
  // current-limit: 0x6072 = 1000 (100 %), internal limit 30 % of 0x6076.
  EXPECT_EQ(b.read(2, 0x6072, 0), 1000u);
  b.send(rpdo1(2, 0x0F, 250));
  b.sync();
  b.sync();
  EXPECT_EQ(b.torque_actual(2), 250);
  EXPECT_EQ(b.statusword(2), 0x1237);
  b.send(rpdo1(2, 0x0F, -400));
  b.sync();
  EXPECT_EQ(b.statusword(2), 0x1A37);
  b.sync();
  EXPECT_EQ(b.torque_actual(2), -kCurrentLimitPermille);
  // 0x6072 below the internal limit clips first (bit 11 too).
  b.ok(download(2, 0x6072, 0, 2, 200));
  b.send(rpdo1(2, 0x0F, 250));
  b.sync();
  b.sync();
  EXPECT_EQ(b.torque_actual(2), 200);
  EXPECT_EQ(b.statusword(2), 0x1A37);
  // The event-driven statusword TPDO told the master (mapped on TPDO1 by default, NMT
  // operational): a change of bit 11 alone is an event.
  b.send(rpdo1(2, 0x0F, 10));
  b.sync();
  bool event = false;
  for (const CanFrame& f : b.got)
    event = event || (f.id == 0x182u && f.data[0] == 0x37 && f.data[1] == 0x12);
  EXPECT_TRUE(event);
}

TEST(VirtualDriveBehaviours, FaultedAtBootUntilAFaultReset) {
  Bench b(Personality::kFaultedAtBoot, Personality::kStandard);
  // The boot-up, then at once the EMCY (0x2310 LE, error register bit 0, 5 zero bytes).
  ASSERT_GE(b.got.size(), 3u);
  EXPECT_EQ(b.got[0].id, 0x701u);
  EXPECT_EQ(b.got[1].id, 0x081u);
  ASSERT_EQ(b.got[1].len, 8);
  EXPECT_EQ(b.got[1].data[0], 0x10);
  EXPECT_EQ(b.got[1].data[1], 0x23);
  EXPECT_EQ(b.got[1].data[2] & 0x01, 0x01);
  for (std::size_t k = 3; k < 8; ++k) EXPECT_EQ(b.got[1].data[k], 0) << k;
  EXPECT_EQ(b.got[2].id, 0x702u);  // the standard node: boot-up only
  EXPECT_EQ(b.got.size(), 3u);
  EXPECT_EQ(b.vd->state(0), DriveState::kFault);
  EXPECT_EQ(b.vd->state(1), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(b.statusword(1) & 0x004F, 0x0008);  // fault
  EXPECT_EQ(b.read(1, 0x603F, 0), 0x2310u);
  EXPECT_EQ(b.read(1, 0x1001, 0) & 1u, 1u);
  EXPECT_EQ(b.vd->last_emcy(0), 0x2310);
  // Enabling does nothing in fault.
  for (int cw : {0x06, 0x07, 0x0F}) b.ok(download(1, 0x6040, 0, 2, static_cast<std::uint32_t>(cw)));
  EXPECT_EQ(b.vd->state(0), DriveState::kFault);
  // Reset node keeps it (the fault is still there).
  b.send(raw(0x000, {0x81, 0x01}));
  EXPECT_EQ(b.vd->state(0), DriveState::kFault);
  // The rising edge of bit 7: cleared, EMCY 0x0000 after the SDO reply.
  b.send(download(1, 0x6040, 0, 2, 0x80));
  ASSERT_EQ(b.got.size(), 2u);
  EXPECT_EQ(b.got[0].id, 0x581u);
  EXPECT_EQ(b.got[1].id, 0x081u);
  ASSERT_EQ(b.got[1].len, 8);
  for (std::size_t k = 0; k < 8; ++k) EXPECT_EQ(b.got[1].data[k], 0) << k;
  EXPECT_EQ(b.vd->state(0), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(b.read(1, 0x603F, 0), 0u);
  EXPECT_EQ(b.read(1, 0x1001, 0), 0u);
  EXPECT_EQ(b.statusword(1), 0x0240);
  b.ok(download(1, 0x6040, 0, 2, 0x00));
  b.enable(1);
  // Gone for good: another reset node boots into switch on disabled, no EMCY.
  b.send(raw(0x000, {0x81, 0x01}));
  ASSERT_EQ(b.got.size(), 1u);
  EXPECT_EQ(b.got[0].id, 0x701u);
  EXPECT_EQ(b.vd->state(0), DriveState::kSwitchOnDisabled);
}

TEST(VirtualDriveBehaviours, FaultReactionObjectsAndTheirRanges) {
  Bench b(Personality::kStandard);
  EXPECT_EQ(b.read(1, 0x605A, 0), 2u);
  EXPECT_EQ(b.read(1, 0x605B, 0), 0u);
  EXPECT_EQ(b.read(1, 0x605C, 0), 1u);
  EXPECT_EQ(b.read(1, 0x605E, 0), 2u);
  EXPECT_EQ(b.read(1, 0x1007, 0), 0u);
  for (int index : {0x605B, 0x605C}) {
    b.ok(download(1, index, 0, 2, 1));
    b.ok(download(1, index, 0, 2, 0));
    b.refused(download(1, index, 0, 2, 2), kRange);
    b.refused(download(1, index, 0, 2, 0xFFFF), kRange);  // -1: no manufacturer codes
  }
  for (std::uint32_t v : {0u, 1u, 2u, 3u, 4u}) b.ok(download(1, 0x605E, 0, 2, v));
  b.refused(download(1, 0x605E, 0, 2, 5), kRange);
  b.refused(download(1, 0x605E, 0, 2, 0xFFFF), kRange);
  b.refused(download(1, 0x605E, 0, 4, 2), 0x06070010u);  // INT16
  b.ok(download(1, 0x1007, 0, 4, 500));
  EXPECT_EQ(b.read(1, 0x1007, 0), 500u);
  b.refused(download(1, 0x1007, 0, 4, 100001), kRange);
  b.refused(download(1, 0x1007, 0, 2, 500), 0x06070010u);  // UNSIGNED32
  // fixed-reactions: the unsafe coast values, read-only.
  Bench f(Personality::kFixedReactions);
  EXPECT_EQ(f.read(1, 0x605A, 0), 0u);
  EXPECT_EQ(f.read(1, 0x605E, 0), 0u);
  f.refused(download(1, 0x605A, 0, 2, 2), kReadOnly);
  f.refused(download(1, 0x605E, 0, 2, 2), kReadOnly);
  f.ok(download(1, 0x605B, 0, 2, 1));
  f.ok(download(1, 0x605C, 0, 2, 0));
  EXPECT_EQ(f.read(1, 0x605A, 0), 0u);
}

TEST(VirtualDriveBehaviours, RpdoLaterThanTheSynchronousWindowIsDiscarded) {
  Bench b(Personality::kStandard);
  map_rpdo1(b, 1, false);
  b.ok(download(1, 0x1007, 0, 4, 500));
  b.enable(1);
  b.sync();
  b.now += 400'000;  // inside the window
  b.send(rpdo1(1, 0x0F, 123));
  b.now += 600'000;
  b.sync();
  EXPECT_EQ(b.vd->counters().rpdos_late, 0u);
  b.now += 501'000;  // 501 us after the SYNC: late
  b.send(rpdo1(1, 0x0F, 456));
  b.send(rpdo1(1, 0x06, 456));
  EXPECT_EQ(b.vd->counters().rpdos_late, 2u);
  b.now += 499'000;
  b.sync();
  b.sync();
  EXPECT_EQ(b.torque_actual(1), 123);  // the late ones never acted
  EXPECT_EQ(b.vd->state(0), DriveState::kOperationEnabled);
  // Window off: the same late frame acts.
  b.ok(download(1, 0x1007, 0, 4, 0));
  b.now += 900'000;
  b.send(rpdo1(1, 0x0F, 456));
  b.sync();
  b.sync();
  EXPECT_EQ(b.torque_actual(1), 456);
  EXPECT_EQ(b.vd->counters().rpdos_late, 2u);
}

TEST(VirtualDriveBehaviours, BrakeInRpdo1ActsPerSync) {
  Bench b(Personality::kStandard);
  map_rpdo1(b, 1, true);
  b.enable(1);
  b.enable(2);  // the arm runs only with both nodes enabled and no brake applied
  EXPECT_TRUE(b.vd->brake_applied(0));
  b.sync();
  b.send(rpdo1(1, 0x0F, 0, 0));         // release
  EXPECT_TRUE(b.vd->brake_applied(0));  // not before the SYNC
  b.now += kMs;
  b.sync();
  EXPECT_FALSE(b.vd->brake_applied(0));
  EXPECT_FALSE(b.vd->held());
  b.send(rpdo1(1, 0x0F, 0, 1));  // apply
  EXPECT_FALSE(b.vd->brake_applied(0));
  b.now += kMs;
  b.sync();
  EXPECT_TRUE(b.vd->brake_applied(0));
  EXPECT_EQ(b.vd->brake_applied_ns(0), b.now);
  EXPECT_TRUE(b.vd->held());
  EXPECT_EQ(b.vd->brake_drops(0), 0u);
}

TEST(VirtualDriveBehaviours, DriveAppliesAMasterOwnedBrakeWhenItsPowerStageGoesOff) {
  Bench b(Personality::kStandard);
  map_rpdo1(b, 1, true);
  b.enable(1);
  b.sync();
  b.send(rpdo1(1, 0x0F, 0, 0));
  b.now += kMs;
  b.sync();
  ASSERT_FALSE(b.vd->brake_applied(0));
  // Disable voltage from the RPDO, brake bit still "released": the drive applies it.
  b.send(rpdo1(1, 0x00, 0, 0));
  b.now += kMs;
  b.sync();
  EXPECT_EQ(b.vd->state(0), DriveState::kSwitchOnDisabled);
  EXPECT_TRUE(b.vd->brake_applied(0));
  EXPECT_EQ(b.vd->brake_applied_ns(0), b.now);
  EXPECT_EQ(b.vd->brake_drops(0), 0u);
  // Stale cyclic data (the bit still 0) do not release it on a disabled axis.
  b.send(rpdo1(1, 0x00, 0, 0));
  b.now += kMs;
  b.sync();
  EXPECT_TRUE(b.vd->brake_applied(0));
  // An explicit SDO release while disabled is the master's own act: counted as a drop.
  b.ok(download(1, 0x60FE, 1, 4, 0));
  EXPECT_FALSE(b.vd->brake_applied(0));
  EXPECT_EQ(b.vd->brake_drops(0), 1u);
}

TEST(VirtualDriveBehaviours, KilledMasterLeavesTheBrakeAppliedWithinTheHeartbeatTime) {
  for (Personality p : {Personality::kStandard, Personality::kFixedReactions}) {
    Bench b(p);
    map_rpdo1(b, 1, true);
    b.ok(download(1, 0x1016, 1, 4, (0x7Fu << 16) | 100u));  // master node 127, 100 ms
    b.enable(1);
    b.sync();
    b.send(rpdo1(1, 0x0F, 0, 0));
    b.now += kMs;
    b.sync();
    ASSERT_FALSE(b.vd->brake_applied(0));
    // The master's last heartbeat, then nothing: polled every 1 ms.
    b.send(raw(0x77F, {0x05}));
    const std::int64_t last_hb = b.now;
    for (int t = 0; t < 200 && !b.vd->brake_applied(0); ++t) b.poll(kMs);
    EXPECT_EQ(b.vd->state(0), DriveState::kFault) << to_string(p);
    EXPECT_TRUE(b.vd->brake_applied(0));
    EXPECT_EQ(b.vd->brake_drops(0), 0u);
    const std::int64_t reaction_ns = b.vd->brake_applied_ns(0) - last_hb;
    EXPECT_GT(reaction_ns, 100 * kMs);
    EXPECT_LE(reaction_ns, 101 * kMs) << to_string(p);
    for (int t = 0; t < 100; ++t) b.poll(kMs);
    EXPECT_TRUE(b.vd->brake_applied(0));
  }
}

}  // namespace
}  // namespace aslpd::sim
