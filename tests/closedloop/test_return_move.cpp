// The return move between iterations on the in-process serial arm in gravity (no plant
// reset), its timeout fault, and the whole real-arm loop (run-up + return move, 9
// iterations) end to end. Hand-derived values: the serial arm's gravity
//   G2 = m2 lc2 g cos(q1 + q2),  G1 = (m1 lc1 + m2 l1) g cos q1 + G2   (98.1, 12.2625 N m)
// and the minimum-jerk move's duration T = 1.875 |dq| / v_max (peak velocity of
// s = 10x^3 - 15x^4 + 6x^5 is 15/8 |dq| / T).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "aslpd/executive.hpp"
#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/return_move.hpp"
#include "aslpd/sim/serial_arm.hpp"
#include "serial_arm_gravity.hpp"
#include "serial_study.hpp"

namespace aslpd {
namespace {

double g2(double q1, double q2) {
  return 12.2625 * std::cos(q1 + q2);
}
double g1(double q1, double q2) {
  return 98.1 * std::cos(q1) + g2(q1, q2);
}

ReturnMoveConfig move_config(double timeout_s) {
  ReturnMoveConfig c{};
  c.joints = 2;
  c.kp_Nm_rad.resize(2);
  c.kd_Nms_rad.resize(2);
  c.kp_Nm_rad << 400.0, 200.0;
  c.kd_Nms_rad << 80.0, 40.0;
  c.max_velocity_rad_s.setConstant(2, 1.0);
  c.max_acceleration_rad_s2.setConstant(2, 4.0);
  c.max_torque_Nm.setConstant(2, 500.0);
  c.position_tolerance_rad = 1e-3;
  c.velocity_tolerance_rad_s = 1e-2;
  c.settle_s = 0.2;
  c.timeout_s = timeout_s;
  c.rate_hz = 1000.0;
  return c;
}

// The arm on the in-process backend with the drives' one-period delay, never reset: it
// starts at rest with both links horizontal, held by the holding torque there.
struct Arm {
  sim::SerialArmPlant plant{sim::SerialArmParams{}};
  hal::InProcessHal hal{plant, 1};
  Arm() {
    hal.set_reset_on_prepare(false);
    JointVector hold(2);
    hold << g1(0.0, 0.0), g2(0.0, 0.0);
    hal.set_hold_torque(hold);
    EXPECT_EQ(hal.configure(1e-3), Code::kOk);
    EXPECT_EQ(hal.activate(), Code::kOk);
  }
  // Runs the move tick by tick like the executive; returns the code of the last step.
  Code run(ReturnMove& m, const JointVector& target, const JointVector* hold, Tick max_ticks,
           Tick& ticks, double& peak_speed) {
    JointVector zero = JointVector::Zero(2);
    EXPECT_EQ(hal.prepare_iteration(target, zero), Code::kOk);
    hal::JointState s{};
    JointVector tau;
    peak_speed = 0.0;
    for (Tick k = 0; k < max_ticks; ++k) {
      EXPECT_EQ(hal.read_state(k, s), Code::kOk);
      if (k == 0) {
        EXPECT_EQ(m.begin(s.q_rad, target, hold), Code::kOk);
      }
      bool settled = false;
      const Code c = m.step(s, tau, settled);
      ticks = k + 1;
      peak_speed = std::fmax(peak_speed, std::fabs(s.qdot_rad_s(0)));
      if (!ok(c)) return c;
      EXPECT_EQ(hal.write_torque(k, tau), Code::kOk);
      if (settled) return Code::kOk;
    }
    return Code::kConfigState;  // neither settled nor timed out: the test's own bound
  }
  void state(double* q, double* v) const {
    plant.state(std::span<double>(q, 2), std::span<double>(v, 2));
  }
};

JointVector start() {
  JointVector q(2);
  q << -1.275, 0.1;  // where the paper's task with a 1 s run-up starts (test_run_up_reference)
  return q;
}

TEST(ReturnMove, SettlesAtTheStartOnTheSerialArmInGravity) {
  Arm arm;
  const tools::SerialArmGravity gravity;
  ReturnMove m;
  ASSERT_EQ(m.configure(move_config(10.0), &gravity), Code::kOk);
  Tick ticks = 0;
  double peak = 0.0;
  ASSERT_EQ(arm.run(m, start(), nullptr, 20000, ticks, peak), Code::kOk) << m.position_error_rad();
  // From (0, 0): joint 1 moves 1.275 rad at 1 rad/s peak -> T = 1.875 * 1.275 = 2.390625 s
  // (the 4 rad/s^2 bound needs only sqrt(5.774 * 1.275 / 4) = 1.36 s).
  EXPECT_NEAR(m.move_duration_s(), 2.390625, 1e-12);
  EXPECT_GE(ticks, 2391 + 200);  // the move, then 0.2 s within tolerance
  EXPECT_EQ(m.saturated_ticks(), 0);
  EXPECT_LT(peak, 1.2);  // the arm follows the bounded reference (1 rad/s) closely
  double q[2], v[2];
  arm.state(q, v);
  EXPECT_NEAR(q[0], -1.275, 1e-3);
  EXPECT_NEAR(q[1], 0.1, 1e-3);
  EXPECT_LT(std::fabs(v[0]) + std::fabs(v[1]), 2e-2);
}

TEST(ReturnMove, WithoutGravityCompensationItSagsAndTimesOut) {
  Arm arm;
  ReturnMove m;
  ASSERT_EQ(m.configure(move_config(5.0), nullptr), Code::kOk);  // PD alone, no hold torque
  Tick ticks = 0;
  double peak = 0.0;
  EXPECT_EQ(arm.run(m, start(), nullptr, 20000, ticks, peak), Code::kReturnTimeout);
  EXPECT_EQ(ticks, 5000);  // 5 s at 1 kHz
  EXPECT_EQ(m.last_fault().code, Code::kReturnTimeout);
  // Joint 1 sags by about G1(q0) / Kp1 = 33.3 / 400 = 0.08 rad: far outside 1e-3.
  EXPECT_EQ(m.last_fault().joint, 0);
  EXPECT_GT(m.last_fault().value, 0.05);
  EXPECT_LT(m.last_fault().value, 0.12);
  EXPECT_EQ(std::string(to_string(Code::kReturnTimeout)),
            "return move did not settle at the start position within its timeout");
}

TEST(ReturnMove, ALearnedHoldTorqueServesWhenThereIsNoModel) {
  Arm arm;
  ReturnMove m;
  ASSERT_EQ(m.configure(move_config(10.0), nullptr), Code::kOk);
  JointVector hold(2);
  hold << g1(-1.275, 0.1), g2(-1.275, 0.1);  // 33.33, 4.74 N m: what holds the arm at q0
  Tick ticks = 0;
  double peak = 0.0;
  EXPECT_EQ(arm.run(m, start(), &hold, 20000, ticks, peak), Code::kOk) << m.position_error_rad();
}

TEST(ReturnMove, GuardsAndRefusals) {
  const tools::SerialArmGravity gravity;
  ReturnMove m;
  ReturnMoveConfig c = move_config(10.0);
  c.kp_Nm_rad(1) = 0.0;
  EXPECT_EQ(m.configure(c, &gravity), Code::kConfigGainNotPositive);
  c = move_config(10.0);
  c.max_velocity_rad_s(0) = -1.0;
  EXPECT_EQ(m.configure(c, &gravity), Code::kConfigLimitInvalid);
  c = move_config(0.1);  // timeout shorter than the settle time
  EXPECT_EQ(m.configure(c, &gravity), Code::kConfigLimitInvalid);
  c = move_config(10.0);
  c.joints = 3;
  EXPECT_EQ(m.configure(c, &gravity), Code::kConfigJointCount);
  c = move_config(10.0);
  c.rate_hz = 0.0;
  EXPECT_EQ(m.configure(c, &gravity), Code::kConfigRate);
  // A non-finite measurement is a fault, never a torque.
  ASSERT_EQ(m.configure(move_config(10.0), &gravity), Code::kOk);
  ASSERT_EQ(m.begin(start(), start(), nullptr), Code::kOk);
  hal::JointState s{};
  s.q_rad = start();
  s.qdot_rad_s = JointVector::Zero(2);
  s.q_rad(1) = std::nan("");
  JointVector tau;
  bool settled = true;
  EXPECT_EQ(m.step(s, tau, settled), Code::kNonFiniteState);
  EXPECT_FALSE(settled);
  // The arm far from the move's reference (it does not follow): kErrorBound.
  ASSERT_EQ(m.begin(start(), start(), nullptr), Code::kOk);
  s.q_rad = start();
  s.q_rad(0) += 0.6;
  EXPECT_EQ(m.step(s, tau, settled), Code::kErrorBound);
  EXPECT_EQ(m.last_fault().joint, 0);
}

TEST(ReturnMove, ExecutiveRefusesItForATaskThatStartsMoving) {
  tools::SerialStudyConfig c{};
  c.rate_hz = 1000.0;
  c.return_move = true;  // the paper's sinusoid starts at 3 rad/s: refused
  tools::SerialStudy s;
  EXPECT_NE(s.configure(c), "");
  c.run_up_s = 1.0;
  EXPECT_EQ(s.configure(c), "");
}

// The real-arm loop end to end: 1 s run-up and run-out around the paper's sinusoid,
// learned over the 7 s task; before every iteration the return move (PD + gravity) brings
// the never-reset arm back to the start and waits for it to settle; one-tick delay as on
// the drives. Figures (1 kHz, delay 1): iteration 0 max|e1| 1.62, max|e2| 0.58 rad; iteration
// 8 0.0020, 0.00023 rad; every iteration starts within 1.5e-3 rad of q0, below 1e-2 rad/s.
TEST(RealArmLoop, NineIterationsWithRunUpAndReturnMoveConverge) {
  tools::SerialStudyConfig c{};
  c.rate_hz = 1000.0;
  c.iterations = 9;
  c.run_up_s = 1.0;
  c.run_out_s = 1.0;
  c.return_move = true;
  c.actuation_delay_ticks = 1;
  c.trace_iterations.clear();
  tools::SerialStudy s;
  ASSERT_EQ(s.configure(c), "");
  EXPECT_DOUBLE_EQ(s.reference().duration_s(), 7.0);
  std::vector<IterationReport> r;
  for (int j = 0; j < 9; ++j) {
    r.push_back(s.run_iteration(j));
    ASSERT_EQ(r.back().result, Code::kOk) << "iteration " << j << " tick " << r.back().fault.tick;
    EXPECT_TRUE(r.back().return_move.ran);
    EXPECT_EQ(r.back().ticks_run, 7000);
    EXPECT_LE(r.back().return_move.start_error_rad, 2e-3) << j;
    EXPECT_LE(r.back().return_move.start_velocity_rad_s, 1e-2) << j;
  }
  // The arm really was not reset: the first move starts where the plant was made, (0, 0).
  EXPECT_NEAR(r[0].return_move.move_s, 2.390625, 1e-3);
  // Later moves start near the run-out's end: joint 2 travels
  // |0.1 - (0.1 cos 15 - 1.275 sin 15)| = 1.0051 rad -> 1.875 * 1.0051 = 1.8845 s.
  EXPECT_NEAR(r[8].return_move.move_s, 1.8845, 0.01);
  EXPECT_FALSE(s.inprocess_hal()->safe_stopped());
  // Learning converges over the whole task.
  EXPECT_GT(r[0].metrics.max_abs_e_rad[0], 1.0);
  EXPECT_LT(r[8].metrics.max_abs_e_rad[0], 4e-3);
  EXPECT_LT(r[8].metrics.max_abs_e_rad[1], 5e-4);
  EXPECT_LT(r[8].metrics.max_abs_edot_rad_s[0], 0.03);
  for (std::size_t j = 2; j < 9; ++j) {
    EXPECT_LT(r[j].metrics.max_abs_e_rad[1], r[j - 2].metrics.max_abs_e_rad[1]) << j;
  }
}

TEST(RealArmLoop, ReturnTimeoutFaultsSafeStopsAndKeepsNothingHalfLearned) {
  tools::SerialStudyConfig c{};
  c.rate_hz = 1000.0;
  c.iterations = 2;
  c.run_up_s = 1.0;
  c.run_out_s = 1.0;
  c.return_move = true;
  c.return_gravity = false;  // no model and nothing learned yet: PD alone sags
  c.return_timeout_s = 3.0;
  c.trace_iterations.clear();
  tools::SerialStudy s;
  ASSERT_EQ(s.configure(c), "");
  const IterationReport r = s.run_iteration(0);
  EXPECT_EQ(r.result, Code::kReturnTimeout);
  EXPECT_EQ(r.fault.code, Code::kReturnTimeout);
  EXPECT_EQ(r.fault.tick, 3000);
  EXPECT_EQ(r.ticks_run, 0);  // the task never started
  EXPECT_TRUE(s.inprocess_hal()->safe_stopped());
  EXPECT_EQ(s.inprocess_hal()->last_safe_stop_cause().code, Code::kReturnTimeout);
  EXPECT_EQ(s.controller().store().previous_profile().size(), 0u);
}

}  // namespace
}  // namespace aslpd
