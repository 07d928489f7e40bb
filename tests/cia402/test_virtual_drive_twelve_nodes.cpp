// Twelve virtual drives on one bus: boot-ups, SDO and NMT per node (raw frames), and the CiA
// 402 master (hal/cia402, 12 drives) bringing all of them up in memory and running them in
// SYNC lockstep. Nodes 1-2 drive the serial arm; nodes 3-12 each drive their own 1-DOF
// inertia (kIndependentInertia_kgm2), whose motion under a constant torque the test knows
// exactly: a torque written at tick k acts from SYNC k+1 on.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "loopback.hpp"
#include "rig.hpp"
#include "serial_study.hpp"

namespace aslpd::cia402 {
namespace {

constexpr int kNodes = 12;
static_assert(sim::kMaxVirtualDrives >= kNodes);

sim::VirtualDrivesConfig twelve() {
  sim::VirtualDrivesConfig vc{};
  vc.count = kNodes;
  for (int i = 0; i < kNodes; ++i) vc.drive[i].node_id = static_cast<std::uint8_t>(i + 1);
  return vc;
}

TEST(VirtualDriveTwelveNodes, EveryNodeBootsAndAnswersItsOwnSdo) {
  sim::VirtualDrives vd(twelve());
  ASSERT_EQ(vd.count(), kNodes);
  sim::CanFrame out[sim::VirtualDrives::kMaxOut];
  const int n = vd.boot(1'000'000'000, out);
  ASSERT_EQ(n, kNodes);
  for (int i = 0; i < kNodes; ++i) {
    EXPECT_EQ(out[i].id, 0x701u + static_cast<std::uint32_t>(i));
    EXPECT_EQ(out[i].len, 1);
    EXPECT_EQ(out[i].data[0], 0x00);
  }
  for (int i = 0; i < kNodes; ++i) {
    // Upload 0x1000:00 (device type) from node i + 1: reply 0x43 on 0x580 + node.
    sim::CanFrame req{};
    req.id = 0x601u + static_cast<std::uint32_t>(i);
    req.len = 8;
    req.data[0] = 0x40;
    req.data[2] = 0x10;
    ASSERT_EQ(vd.handle(req, 1'000'000'000, out), 1) << i;
    EXPECT_EQ(out[0].id, 0x581u + static_cast<std::uint32_t>(i));
    EXPECT_EQ(out[0].data[0], 0x43);
    EXPECT_EQ(out[0].data[4] | (out[0].data[5] << 8), 0x0192);
  }
  // NMT start to node 12 only, then to all.
  sim::CanFrame nmt{};
  nmt.id = 0x000;
  nmt.len = 2;
  nmt.data[0] = 0x01;
  nmt.data[1] = kNodes;
  vd.handle(nmt, 1'000'000'000, out);
  for (int i = 0; i < kNodes; ++i) EXPECT_EQ(vd.nmt_state(i), i == kNodes - 1 ? 0x05 : 0x7F) << i;
  nmt.data[1] = 0;
  vd.handle(nmt, 1'000'000'000, out);
  for (int i = 0; i < kNodes; ++i) EXPECT_EQ(vd.nmt_state(i), 0x05) << i;
  // More nodes than the maximum are clamped, not overrun.
  sim::VirtualDrivesConfig too_many = twelve();
  too_many.count = sim::kMaxVirtualDrives + 5;
  EXPECT_EQ(sim::VirtualDrives(too_many).count(), sim::kMaxVirtualDrives);
}

TEST(VirtualDriveTwelveNodes, MasterBringsUpTwelveDrivesAndRunsThemInSyncLockstep) {
  auto vd = std::make_unique<sim::VirtualDrives>(twelve());
  testing::Loopback bus(*vd);
  Cia402Config cfg = tools::paper_cia402_config();
  cfg.drives = kNodes;
  for (int d = 1; d < kNodes; ++d) {
    cfg.drive[d] = cfg.drive[0];
    cfg.drive[d].node_id = static_cast<std::uint8_t>(d + 1);
  }
  cfg.rpdo_timeout_s = 0.5;
  cfg.tpdo_timeout_s = 0.25;
  cfg.master_heartbeat_timeout_s = 1.0;
  for (int d = 0; d < kNodes; ++d) cfg.drive[d].heartbeat_timeout_s = 1.0;
  // 12 drives at 1 Mbit/s: a 10 ms period keeps the cyclic frames under max_bus_load.
  constexpr double kPeriod_s = 10e-3;
  Cia402Hal hal(bus, cfg);
  ASSERT_EQ(hal.configure(kPeriod_s), Code::kOk) << testing::text(hal.fault());
  ASSERT_EQ(hal.activate(), Code::kOk) << testing::text(hal.fault());
  // Every node's boot-up (the master may reset the nodes and see more than one each).
  int bootups[kNodes]{};
  for (const auto& f : bus.log) {
    if (f.id > 0x700 && f.id <= 0x700u + kNodes && f.len == 1 && f.data[0] == 0)
      ++bootups[f.id - 0x701];
  }
  for (int i = 0; i < kNodes; ++i) EXPECT_GE(bootups[i], 1) << i;
  for (int i = 0; i < kNodes; ++i) {
    EXPECT_EQ(vd->state(i), sim::DriveState::kOperationEnabled) << i;
    EXPECT_EQ(vd->nmt_state(i), 0x05) << i;
    EXPECT_EQ(hal.info(i).rated_torque_mNm, 200000u) << i;
    EXPECT_EQ(hal.info(i).mode_display, 10) << i;
  }
  JointVector q0 = JointVector::Zero(kNodes), v0 = JointVector::Zero(kNodes),
              t = JointVector::Zero(kNodes);
  for (int d = sim::kArmJoints; d < kNodes; ++d) {
    q0(d) = 0.1 * d;
    v0(d) = d % 2 == 0 ? 0.5 : -0.5;
    t(d) = 0.2 * d;  // whole multiples of the 0.2 N m torque LSB (0.1 % of 200 N m)
  }
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk) << testing::text(hal.fault());
  const std::uint64_t syncs0 = vd->counters().syncs;
  constexpr int kTicks = 50;
  hal::JointState s{};
  for (Tick k = 0; k < kTicks; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << k << ": " << testing::text(hal.fault());
    ASSERT_EQ(s.sample_tick, k);
    ASSERT_EQ(hal.write_torque(k, t), Code::kOk) << k << ": " << testing::text(hal.fault());
  }
  ASSERT_EQ(hal.read_state(kTicks, s), Code::kOk);
  // SYNC 0 goes out in read_state(0), at the start of the first cycle (issue 20), not in
  // prepare_iteration: SYNCs 0..kTicks since syncs0.
  EXPECT_EQ(vd->counters().syncs - syncs0, static_cast<std::uint64_t>(kTicks + 1));
  EXPECT_EQ(vd->counters().steps, static_cast<std::uint64_t>(kTicks));
  EXPECT_EQ(vd->counters().rpdo_length_errors, 0u);
  EXPECT_EQ(vd->counters().rpdos, static_cast<std::uint64_t>(kTicks * kNodes));
  EXPECT_EQ(hal.counters().stale_or_duplicate, 0u);
  // Period 1 runs without torque (nothing latched at SYNC 0), periods 2..kTicks with t.
  const double T = kTicks * kPeriod_s, Tt = (kTicks - 1) * kPeriod_s;
  for (int d = sim::kArmJoints; d < kNodes; ++d) {
    const double a = t(d) / sim::kIndependentInertia_kgm2;
    const double q = q0(d) + v0(d) * T + 0.5 * a * Tt * Tt;
    const double v = v0(d) + a * Tt;
    double q_true = 0.0, v_true = 0.0;
    vd->joint_state(d, q_true, v_true);
    // The initial state travels as REAL32 (0x2F00): exact to its ~1e-7 relative rounding.
    EXPECT_NEAR(q_true, q, 1e-6) << d;
    EXPECT_NEAR(v_true, v, 1e-6) << d;
    // The master's sample: one position / velocity LSB (2 pi / 2^20).
    EXPECT_NEAR(s.q_rad(d), q, 1e-5) << d;
    EXPECT_NEAR(s.qdot_rad_s(d), v, 1e-5) << d;
  }
  // The arm's two joints moved too (under gravity, no torque): the same SYNCs drove them.
  double arm_q[2], arm_v[2];
  vd->plant_state(arm_q, arm_v);
  EXPECT_NE(arm_v[0], 0.0);
  EXPECT_NEAR(s.q_rad(0), arm_q[0], 1e-5);
  ASSERT_EQ(hal.deactivate(), Code::kOk) << testing::text(hal.fault());
  for (int i = 0; i < kNodes; ++i) EXPECT_EQ(vd->state(i), sim::DriveState::kSwitchOnDisabled) << i;
}

}  // namespace
}  // namespace aslpd::cia402
