#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include "aslpd/controller.hpp"

namespace aslpd {
namespace {

ControllerConfig base_config() {
  ControllerConfig c{};
  c.joints = 2;
  c.kp0.resize(2);
  c.kd0.resize(2);
  c.kp0 << 20.0, 10.0;
  c.kd0 << 20.0, 10.0;
  c.period_s = 1e-3;
  return c;
}

struct Fixture {
  std::vector<double> mem = std::vector<double>(FeedforwardStore::required_doubles(8, 2, 2));
  AslPdController ctl;
  ReferenceSample ref;
  hal::JointState state;
  StepOutput out;

  explicit Fixture(const ControllerConfig& c = base_config()) {
    EXPECT_EQ(ctl.configure(c, mem, 8), Code::kOk);
    ref.q_rad.resize(2);
    ref.qdot_rad_s.resize(2);
    ref.qddot_rad_s2.setZero(2);
    ref.q_rad << 0.3, 0.1;
    ref.qdot_rad_s << 1.0, -1.0;
    state.q_rad.resize(2);
    state.qdot_rad_s.resize(2);
    state.q_rad << 0.1, -0.2;
    state.qdot_rad_s << 0.5, 0.0;
  }
  Code step(Tick k) {
    state.sample_tick = k;
    return ctl.step(k, ref, state, out);
  }
};

TEST(Controller, IterationZeroIsPlainPdWithInitialGains) {
  Fixture f;
  ASSERT_EQ(f.ctl.begin_iteration(0, 2), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  // e = (0.2, 0.3), e' = (0.5, -1.0): T = (20*0.2 + 20*0.5, 10*0.3 + 10*(-1)) = (14, -7).
  EXPECT_NEAR(f.out.torque_Nm(0), 14.0, 1e-12);
  EXPECT_NEAR(f.out.torque_Nm(1), -7.0, 1e-12);
  EXPECT_EQ(f.out.feedforward_Nm(0), 0.0);
}

TEST(Controller, NextIterationAddsSwitchedFeedbackToStoredProfile) {
  Fixture f;
  ASSERT_EQ(f.ctl.begin_iteration(0, 2), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  f.state.q_rad << 0.3, 0.1;  // zero error at tick 1
  f.state.qdot_rad_s << 1.0, -1.0;
  ASSERT_EQ(f.step(1), Code::kOk);
  EXPECT_NEAR(f.out.torque_Nm(0), 0.0, 1e-12);
  ASSERT_EQ(f.ctl.end_iteration(), Code::kOk);

  // Iteration 1: beta = 2. Tick 0 with the first state: 2 * (14, -7) + (14, -7).
  ASSERT_EQ(f.ctl.begin_iteration(1, 2), Code::kOk);
  EXPECT_DOUBLE_EQ(f.ctl.beta(), 2.0);
  f.state.q_rad << 0.1, -0.2;
  f.state.qdot_rad_s << 0.5, 0.0;
  ASSERT_EQ(f.step(0), Code::kOk);
  EXPECT_NEAR(f.out.torque_Nm(0), 42.0, 1e-12);
  EXPECT_NEAR(f.out.torque_Nm(1), -21.0, 1e-12);
  EXPECT_NEAR(f.out.feedforward_Nm(0), 14.0, 1e-12);
}

TEST(Controller, StoresTheLimitedCommandNotTheRawLaw) {
  ControllerConfig c = base_config();
  c.limits[0].max_torque_Nm = 5.0;
  Fixture f(c);
  ASSERT_EQ(f.ctl.begin_iteration(0, 1), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  EXPECT_DOUBLE_EQ(f.out.torque_Nm(0), 5.0);  // 14 saturated to 5
  ASSERT_EQ(f.ctl.end_iteration(), Code::kOk);
  ASSERT_EQ(f.ctl.begin_iteration(1, 1), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  EXPECT_DOUBLE_EQ(f.out.feedforward_Nm(0), 5.0);  // what was really sent
}

TEST(Controller, SlewLimitBoundsChangePerTick) {
  ControllerConfig c = base_config();
  c.limits[0].max_slew_Nm_per_s = 2000.0;  // 2 N m per 1 ms tick
  Fixture f(c);
  JointVector initial(2);
  initial << 10.0, 0.0;
  ASSERT_EQ(f.ctl.begin_iteration(0, 3, &initial), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  EXPECT_DOUBLE_EQ(f.out.torque_Nm(0), 12.0);  // 14 wanted, 10 + 2 allowed
  EXPECT_DOUBLE_EQ(f.out.torque_Nm(1), -7.0);  // joint 2 unlimited
  ASSERT_EQ(f.step(1), Code::kOk);
  EXPECT_DOUBLE_EQ(f.out.torque_Nm(0), 14.0);
}

TEST(Controller, GuardsReportFaultsWithJointAndTick) {
  ControllerConfig c = base_config();
  c.limits[1].max_abs_error_rad = 0.25;  // e2 = 0.3 violates
  Fixture f(c);
  ASSERT_EQ(f.ctl.begin_iteration(0, 4), Code::kOk);
  EXPECT_EQ(f.step(0), Code::kErrorBound);
  EXPECT_EQ(f.ctl.last_fault().joint, 1);
  EXPECT_EQ(f.ctl.last_fault().tick, 0);
  EXPECT_NEAR(f.ctl.last_fault().value, 0.3, 1e-12);
}

TEST(Controller, VelocityAndPositionBounds) {
  ControllerConfig c = base_config();
  c.limits[0].max_abs_velocity_rad_s = 0.4;
  Fixture f(c);
  ASSERT_EQ(f.ctl.begin_iteration(0, 4), Code::kOk);
  EXPECT_EQ(f.step(0), Code::kVelocityBound);

  ControllerConfig c2 = base_config();
  c2.limits[1].min_position_rad = -0.1;
  Fixture g(c2);
  ASSERT_EQ(g.ctl.begin_iteration(0, 4), Code::kOk);
  EXPECT_EQ(g.step(0), Code::kPositionBound);
}

TEST(Controller, NonFiniteStateAndStaleFeedback) {
  Fixture f;
  ASSERT_EQ(f.ctl.begin_iteration(0, 4), Code::kOk);
  f.state.qdot_rad_s(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.step(0), Code::kNonFiniteState);
  f.state.qdot_rad_s(1) = 0.0;
  f.state.sample_tick = 0;  // state of tick 0 offered at tick 1
  EXPECT_EQ(f.ctl.step(1, f.ref, f.state, f.out), Code::kStaleFeedback);
}

TEST(Controller, NonFiniteTorqueFromReference) {
  Fixture f;
  ASSERT_EQ(f.ctl.begin_iteration(0, 4), Code::kOk);
  f.ref.qdot_rad_s(0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(f.step(0), Code::kNonFiniteTorque);
}

TEST(Controller, AbortKeepsPreviousProfile) {
  Fixture f;
  ASSERT_EQ(f.ctl.begin_iteration(0, 1), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  ASSERT_EQ(f.ctl.end_iteration(), Code::kOk);
  ASSERT_EQ(f.ctl.begin_iteration(1, 1), Code::kOk);
  f.state.q_rad << 0.0, 0.0;
  ASSERT_EQ(f.step(0), Code::kOk);
  f.ctl.abort_iteration();
  ASSERT_EQ(f.ctl.begin_iteration(2, 1), Code::kOk);
  f.state.q_rad << 0.3, 0.1;  // zero error: output is pure feedforward
  f.state.qdot_rad_s << 1.0, -1.0;
  ASSERT_EQ(f.step(0), Code::kOk);
  EXPECT_NEAR(f.out.torque_Nm(0), 14.0, 1e-12);  // iteration 0's profile, not 1's
}

TEST(Controller, PlainPdModeNeverFeedsForward) {
  ControllerConfig c = base_config();
  c.feedforward_enabled = false;
  Fixture f(c);
  ASSERT_EQ(f.ctl.begin_iteration(0, 1), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  ASSERT_EQ(f.ctl.end_iteration(), Code::kOk);
  ASSERT_EQ(f.ctl.begin_iteration(1, 1), Code::kOk);
  ASSERT_EQ(f.step(0), Code::kOk);
  EXPECT_NEAR(f.out.torque_Nm(0), 28.0, 1e-12);  // beta = 2 feedback only
}

TEST(Controller, ConfigureRejectsBadGainsLimitsAndPeriod) {
  std::vector<double> mem(FeedforwardStore::required_doubles(8, 2, 2));
  AslPdController ctl;
  ControllerConfig c = base_config();
  c.kd0(1) = 0.0;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigGainNotPositive);
  c = base_config();
  c.kp0(0) = -1.0;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigGainNotPositive);
  c = base_config();
  c.limits[0].max_torque_Nm = 0.0;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigLimitInvalid);
  c = base_config();
  c.limits[1].min_position_rad = 1.0;
  c.limits[1].max_position_rad = 1.0;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigLimitInvalid);
  c = base_config();
  c.period_s = 0.0;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigRate);
  c = base_config();
  c.schedule.kind = ScheduleKind::kConstant;
  c.schedule.a = 0.5;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigScheduleInvalid);
  c = base_config();
  c.joints = 3;
  EXPECT_EQ(ctl.configure(c, mem, 8), Code::kConfigJointCount);
  EXPECT_EQ(ctl.configure(base_config(), mem, 9), Code::kConfigCapacity);
  EXPECT_EQ(ctl.begin_iteration(0, 1), Code::kConfigNotConfigured);
}

}  // namespace
}  // namespace aslpd

namespace aslpd {
namespace {

TEST(Controller, RampInScalesFeedforwardOverOneIterationOnly) {
  Fixture f;
  const std::vector<double> profile = {8, 8, 8, 8, 8, 8, 8, 8};  // 4 ticks x 2 joints
  ASSERT_EQ(f.ctl.mutable_store().load_previous(profile, 4), Code::kOk);
  f.ctl.ramp_in_feedforward(4);
  f.state.q_rad << 0.3, 0.1;  // zero error: output is pure feedforward
  f.state.qdot_rad_s << 1.0, -1.0;
  ASSERT_EQ(f.ctl.begin_iteration(1, 4), Code::kOk);
  const double expected[4] = {0.0, 2.0, 4.0, 6.0};
  for (Tick k = 0; k < 4; ++k) {
    ASSERT_EQ(f.step(k), Code::kOk);
    EXPECT_NEAR(f.out.torque_Nm(0), expected[k], 1e-12) << k;
  }
  ASSERT_EQ(f.ctl.end_iteration(), Code::kOk);
  ASSERT_EQ(f.ctl.begin_iteration(2, 4), Code::kOk);
  // Next iteration: no ramp; the stored profile is what was sent (0, 2, 4, 6).
  for (Tick k = 0; k < 4; ++k) {
    ASSERT_EQ(f.step(k), Code::kOk);
    EXPECT_NEAR(f.out.torque_Nm(0), expected[k], 1e-12) << k;
  }
}

}  // namespace
}  // namespace aslpd
