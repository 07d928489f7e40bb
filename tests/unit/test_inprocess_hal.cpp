#include <gtest/gtest.h>

#include <vector>

#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/sim/serial_arm.hpp"

namespace aslpd {
namespace {

// Plant double: a unit mass per joint (q'' = tau) that records applied torque.
class RecordingPlant final : public sim::Plant {
 public:
  int dof() const override { return 2; }
  void reset(std::span<const double> q, std::span<const double> v, double t) override {
    q_[0] = q[0];
    q_[1] = q[1];
    v_[0] = v[0];
    v_[1] = v[1];
    t_ = t;
  }
  void step(std::span<const double> tau, double dt) override {
    applied.push_back(tau[0]);
    for (int i = 0; i < 2; ++i) {
      v_[i] += tau[static_cast<std::size_t>(i)] * dt;
      q_[i] += v_[i] * dt;
    }
    t_ += dt;
  }
  void state(std::span<double> q, std::span<double> v) const override {
    q[0] = q_[0];
    q[1] = q_[1];
    v[0] = v_[0];
    v[1] = v_[1];
  }
  double time_s() const override { return t_; }
  std::vector<double> applied;

 private:
  double q_[2]{}, v_[2]{}, t_ = 0.0;
};

JointVector v2(double a, double b) {
  JointVector v(2);
  v << a, b;
  return v;
}

TEST(InProcessHal, ZeroDelayAppliesTorqueAtItsOwnTick) {
  RecordingPlant plant;
  hal::InProcessHal h(plant, 0);
  ASSERT_EQ(h.configure(1e-3), Code::kOk);
  ASSERT_EQ(h.activate(), Code::kOk);
  ASSERT_EQ(h.prepare_iteration(v2(0, 0), v2(0, 0)), Code::kOk);
  for (Tick k = 0; k < 4; ++k) ASSERT_EQ(h.write_torque(k, v2(10.0 + static_cast<double>(k), 0)), Code::kOk);
  EXPECT_EQ(plant.applied, (std::vector<double>{10, 11, 12, 13}));
}

TEST(InProcessHal, OneTickDelayAppliesPreviousCommandAndHoldsFirst) {
  RecordingPlant plant;
  hal::InProcessHal h(plant, 1);
  h.set_hold_torque(v2(-5, 0));
  ASSERT_EQ(h.configure(1e-3), Code::kOk);
  ASSERT_EQ(h.activate(), Code::kOk);
  ASSERT_EQ(h.prepare_iteration(v2(0, 0), v2(0, 0)), Code::kOk);
  for (Tick k = 0; k < 4; ++k) ASSERT_EQ(h.write_torque(k, v2(10.0 + static_cast<double>(k), 0)), Code::kOk);
  EXPECT_EQ(plant.applied, (std::vector<double>{-5, 10, 11, 12}));
}

TEST(InProcessHal, ThreeTickDelay) {
  RecordingPlant plant;
  hal::InProcessHal h(plant, 3);
  ASSERT_EQ(h.configure(1e-3), Code::kOk);
  ASSERT_EQ(h.activate(), Code::kOk);
  ASSERT_EQ(h.prepare_iteration(v2(0, 0), v2(0, 0)), Code::kOk);
  for (Tick k = 0; k < 6; ++k) ASSERT_EQ(h.write_torque(k, v2(1.0 + static_cast<double>(k), 0)), Code::kOk);
  EXPECT_EQ(plant.applied, (std::vector<double>{0, 0, 0, 1, 2, 3}));
}

TEST(InProcessHal, StateCarriesItsTickAndOutOfOrderWriteRefused) {
  RecordingPlant plant;
  hal::InProcessHal h(plant);
  ASSERT_EQ(h.configure(1e-3), Code::kOk);
  ASSERT_EQ(h.activate(), Code::kOk);
  ASSERT_EQ(h.prepare_iteration(v2(0, 0), v2(0, 0)), Code::kOk);
  hal::JointState s;
  ASSERT_EQ(h.read_state(0, s), Code::kOk);
  EXPECT_EQ(s.sample_tick, 0);
  ASSERT_EQ(h.write_torque(0, v2(1, 1)), Code::kOk);
  ASSERT_EQ(h.read_state(5, s), Code::kOk);
  EXPECT_EQ(s.sample_tick, 1);  // the plant is at tick 1: asking for 5 reads stale
  EXPECT_EQ(h.write_torque(5, v2(1, 1)), Code::kHalWriteFailed);
  EXPECT_EQ(h.configure(0.0), Code::kConfigRate);
  hal::InProcessHal bad(plant, hal::InProcessHal::kMaxDelayTicks + 1);
  EXPECT_EQ(bad.configure(1e-3), Code::kConfigLimitInvalid);
}

TEST(InProcessHal, SafeStopIsABrakeNotZeroTorque) {
  // The real arm in gravity: with zero torque it would fall; the safe stop
  // must hold it where it was.
  sim::SerialArmParams p{};
  sim::SerialArmPlant arm(p);
  hal::InProcessHal h(arm);
  ASSERT_EQ(h.configure(1e-3), Code::kOk);
  ASSERT_EQ(h.activate(), Code::kOk);
  ASSERT_EQ(h.prepare_iteration(v2(0.2, 0.1), v2(1.0, 0.5)), Code::kOk);
  for (Tick k = 0; k < 10; ++k) ASSERT_EQ(h.write_torque(k, v2(50, 10)), Code::kOk);
  hal::JointState before;
  ASSERT_EQ(h.read_state(10, before), Code::kOk);
  ASSERT_EQ(h.request_safe_stop(FaultDetail{Code::kErrorBound, 10, 0, 1.0}), Code::kOk);
  EXPECT_TRUE(h.safe_stopped());
  EXPECT_EQ(h.write_torque(10, v2(0, 0)), Code::kHalSafeStopped);
  hal::JointState after;
  ASSERT_EQ(h.read_state(10, after), Code::kOk);
  EXPECT_DOUBLE_EQ(after.q_rad(0), before.q_rad(0));
  EXPECT_DOUBLE_EQ(after.q_rad(1), before.q_rad(1));
  EXPECT_EQ(after.qdot_rad_s(0), 0.0);
  EXPECT_EQ(h.last_safe_stop_cause().code, Code::kErrorBound);
  // prepare_iteration releases the brake by resetting the plant.
  ASSERT_EQ(h.prepare_iteration(v2(0, 1), v2(3, 0)), Code::kOk);
  EXPECT_FALSE(h.safe_stopped());
  EXPECT_EQ(h.write_torque(0, v2(0, 0)), Code::kOk);
}

}  // namespace
}  // namespace aslpd
