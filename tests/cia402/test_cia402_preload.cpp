// The holding torque preloaded before "enable operation" (hal/cia402 + a gravity model), the
// torque that goes with the safe stop, against the virtual drives in memory. Expected values
// are written out from the serial arm's gravity formula (Section 4.1 parameters):
//   G2 = m2 lc2 g cos(q1 + q2),  G1 = (m1 lc1 + m2 l1) g cos q1 + G2
// with m1 = 10, m2 = 5, l1 = 1, lc1 = 0.5, lc2 = 0.25, g = 9.81, and 0.2 N m per 0x6071 step.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"
#include "serial_arm_gravity.hpp"
#include "serial_study.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::text;

constexpr double kLsbNm = 0.2;  // 200 N m rated, 0.1 % steps

double g2(double q1, double q2) {
  return 5.0 * 0.25 * 9.81 * std::cos(q1 + q2);
}
double g1(double q1, double q2) {
  return (10.0 * 0.5 + 5.0 * 1.0) * 9.81 * std::cos(q1) + g2(q1, q2);
}

TEST(Cia402Preload, PowerStageComesOnHoldingTheArmAtItsBootPosition) {
  Rig r;
  const tools::SerialArmGravity gravity;
  Cia402Hal hal(*r.bus, r.cfg);
  hal.set_gravity_model(&gravity);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  // Booted with both links horizontal (q = 0, 0): G1 = 98.1 + 12.2625 = 110.3625 N m
  // (551.8 steps -> 552), G2 = 12.2625 N m (61.3 steps -> 61).
  ASSERT_EQ(r.vd->enables(0), 1u);
  ASSERT_EQ(r.vd->enables(1), 1u);
  EXPECT_EQ(r.vd->enable_torque_pm(0), 552);
  EXPECT_EQ(r.vd->enable_torque_pm(1), 61);
  EXPECT_NEAR(r.vd->enable_torque_pm(0) * kLsbNm, 110.3625, kLsbNm / 2);
  EXPECT_NEAR(r.vd->enable_torque_pm(1) * kLsbNm, 12.2625, kLsbNm / 2);
  EXPECT_EQ(hal.preload_pm(0), 552);
  // The preload is the last 0x6071 write before the enable-operation controlword, per node.
  for (std::uint32_t node = 1; node <= 2; ++node) {
    int last_6071 = -100000;
    bool enabled = false;
    for (const auto& f : r.bus->log) {
      if (f.id != 0x600 + node || f.data[0] != 0x2B) continue;
      const int index = f.data[1] | (f.data[2] << 8);
      const int value = static_cast<std::int16_t>(f.data[4] | (f.data[5] << 8));
      if (index == 0x6071) last_6071 = value;
      if (index == 0x6040 && value == 0x000F) {
        enabled = true;
        break;
      }
    }
    ASSERT_TRUE(enabled);
    EXPECT_EQ(last_6071, node == 1 ? 552 : 61) << "node " << node;
  }
}

TEST(Cia402Preload, WithoutAModelTheOldZeroPreloadRemains) {
  Rig r;
  Cia402Hal hal(*r.bus, r.cfg);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  EXPECT_EQ(r.vd->enable_torque_pm(0), 0);
  EXPECT_EQ(r.vd->enable_torque_pm(1), 0);
}

TEST(Cia402Preload, ReEnableAfterASafeStopPreloadsAtTheHeldPositionAndStopCarriesHoldTorque) {
  Rig r;
  r.cfg.simulation_reset = true;
  const tools::SerialArmGravity gravity;
  Cia402Hal hal(*r.bus, r.cfg);
  hal.set_gravity_model(&gravity);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  JointVector q0(2), v0(2), t(2);
  q0 << 0.4, 1.0;
  v0 << 0.0, 0.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk) << text(hal.fault());
  hal::JointState s{};
  for (Tick k = 0; k < 50; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << text(hal.fault());
    t << 20.0, 5.0;  // not the holding torque: the arm moves
    ASSERT_EQ(hal.write_torque(k, t), Code::kOk) << text(hal.fault());
  }
  ASSERT_EQ(hal.read_state(50, s), Code::kOk);
  const std::size_t before = r.bus->log.size();
  ASSERT_EQ(hal.request_safe_stop(FaultDetail{Code::kErrorBound, 50, 0, 0.0}), Code::kOk);
  // The quick stop goes with the holding torque at the last measured position, not 0.
  const double q1 = s.q_rad(0), q2 = s.q_rad(1);
  int stops = 0;
  for (std::size_t i = before; i < r.bus->log.size(); ++i) {
    const auto& f = r.bus->log[i];
    if (f.id != 0x201 && f.id != 0x202) continue;
    ++stops;
    EXPECT_EQ(f.data[0] | (f.data[1] << 8), 0x0002);
    const int pm = static_cast<std::int16_t>(f.data[2] | (f.data[3] << 8));
    const double want = f.id == 0x201 ? g1(q1, q2) : g2(q1, q2);
    EXPECT_NEAR(pm * kLsbNm, want, kLsbNm / 2) << std::hex << f.id;
  }
  EXPECT_EQ(stops, 2);
  // Held where it stopped (the brakes); the re-enable preloads the torque for that position.
  double q[2]{}, v[2]{};
  r.vd->plant_state(q, v);
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk) << text(hal.fault());
  ASSERT_EQ(r.vd->enables(0), 2u);
  EXPECT_NEAR(r.vd->enable_torque_pm(0) * kLsbNm, g1(q[0], q[1]), kLsbNm / 2 + 1e-4);
  EXPECT_NEAR(r.vd->enable_torque_pm(1) * kLsbNm, g2(q[0], q[1]), kLsbNm / 2 + 1e-4);
  // Far from the boot preload: the position really was measured.
  EXPECT_GT(std::fabs(r.vd->enable_torque_pm(0) - 552), 10);
}

TEST(Cia402Preload, HoldingTorqueBeyondTheLimitIsRefusedAndNamed) {
  Rig r;
  r.cfg.drive[0].max_torque_Nm = 100.0;  // G1 at boot is 110.4 N m
  const tools::SerialArmGravity gravity;
  Cia402Hal hal(*r.bus, r.cfg);
  hal.set_gravity_model(&gravity);
  ASSERT_EQ(hal.configure(1e-3), Code::kOk);
  EXPECT_EQ(hal.activate(), Code::kHalWriteFailed);
  EXPECT_EQ(hal.fault().error, Error::kTorqueLimit);
  EXPECT_NE(r.vd->state(0), sim::DriveState::kOperationEnabled);
  EXPECT_EQ(
      text(hal.fault()).rfind("drive 1 (node 1, joint 1): torque beyond the configured limit", 0),
      0u)
      << text(hal.fault());
}

// The real-arm path over the drives in memory: no simulation reset (0x2F00 never written),
// the power stage came on holding the arm, and every iteration starts settled at q0.
TEST(Cia402Preload, RunUpAndReturnMoveOverTheDrivesWithoutAnyReset) {
  Rig r;
  tools::SerialStudyConfig c{};
  c.backend = tools::Backend::kCia402;
  c.cia402 = r.cfg;
  c.cia402_bus = r.bus.get();
  c.rate_hz = 1000.0;
  c.iterations = 3;
  c.run_up_s = 1.0;
  c.run_out_s = 1.0;
  c.return_move = true;
  c.trace_iterations.clear();
  tools::SerialStudy s;
  ASSERT_EQ(s.configure(c), "");
  EXPECT_EQ(r.vd->enable_torque_pm(0), 552);
  EXPECT_EQ(r.vd->enable_torque_pm(1), 61);
  for (int j = 0; j < 3; ++j) {
    const IterationReport rep = s.run_iteration(j);
    ASSERT_EQ(rep.result, Code::kOk) << j << ": " << text(s.cia402_hal()->fault());
    EXPECT_LE(rep.return_move.start_error_rad, 2e-3) << j;
    EXPECT_LE(rep.return_move.start_velocity_rad_s, 1e-2) << j;
    if (j == 0) {
      EXPECT_NEAR(rep.return_move.move_s, 2.390625, 1e-4);  // from the boot position (0, 0)
    }
  }
  EXPECT_EQ(r.vd->counters().resets, 0u);
  EXPECT_EQ(r.vd->enables(0), 1u);  // enabled once, never dropped
  EXPECT_EQ(s.cia402_hal()->counters().stale_or_duplicate, 0u);
  EXPECT_EQ(s.cia402_hal()->deactivate(), Code::kOk);
}

}  // namespace
}  // namespace aslpd::cia402
