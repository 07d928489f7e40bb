// Between-iteration learning policy with scripted error sequences.
#include <gtest/gtest.h>

#include <vector>

#include "aslpd/learning_supervisor.hpp"

namespace aslpd {
namespace {

constexpr std::size_t kTicks = 4;

struct Rig {
  std::vector<double> mem = std::vector<double>(FeedforwardStore::required_doubles(kTicks, 2, 2));
  std::vector<double> scratch;
  AslPdController ctl;
  LearningSupervisor sup;

  explicit Rig(const LearningConfig& lc) {
    ControllerConfig c{};
    c.joints = 2;
    c.kp0.setConstant(2, 1.0);
    c.kd0.setConstant(2, 1.0);
    c.period_s = 1e-3;
    EXPECT_EQ(ctl.configure(c, mem, kTicks), Code::kOk);
    scratch.assign(LearningSupervisor::required_scratch(lc, kTicks, 2, 1000.0), 0.0);
    EXPECT_EQ(sup.configure(lc, 2, 1000.0, kTicks, scratch), Code::kOk);
    sup.apply_freeze(ctl);
  }
  // Commits profile value v on every sample and hands the supervisor max |e| = e.
  LearningEvent iteration(int j, double v, double e) {
    std::vector<double> p(kTicks * 2, v);
    EXPECT_EQ(ctl.mutable_store().load_previous(p, kTicks), Code::kOk);
    IterationMetrics m{};
    m.reset(2);
    m.max_abs_e_rad[0] = e;
    m.max_abs_e_rad[1] = e / 2;
    return sup.after_iteration(j, m, ctl);
  }
  double profile0() const { return ctl.store().previous_profile()[0]; }
};

TEST(LearningSupervisor, RollsBackToBestProfileWhenErrorGrowsPastFactor) {
  LearningConfig lc{};
  lc.rollback_factor = 2.0;
  Rig r(lc);
  EXPECT_FALSE(r.iteration(0, 10.0, 1.0).rolled_back);
  EXPECT_FALSE(r.iteration(1, 11.0, 0.5).rolled_back);  // new best (iteration 1, 11 N m)
  EXPECT_FALSE(r.iteration(2, 12.0, 0.9).rolled_back);  // worse but within 2x
  EXPECT_DOUBLE_EQ(r.profile0(), 12.0);
  const LearningEvent ev = r.iteration(3, 99.0, 1.2);  // > 2 x 0.5
  EXPECT_TRUE(ev.rolled_back);
  EXPECT_EQ(ev.best_iteration, 1);
  EXPECT_DOUBLE_EQ(ev.best_max_abs_e_rad, 0.5);
  EXPECT_DOUBLE_EQ(r.profile0(), 11.0);  // the next iteration starts from the best profile
}

TEST(LearningSupervisor, NoRollbackWhenDisabled) {
  Rig r(LearningConfig{});
  r.iteration(0, 1.0, 0.1);
  EXPECT_FALSE(r.iteration(1, 50.0, 100.0).rolled_back);
  EXPECT_DOUBLE_EQ(r.profile0(), 50.0);
}

TEST(LearningSupervisor, StopCriterionFreezesAllJointsAfterKIterationsBelowTolerance) {
  LearningConfig lc{};
  lc.stop_tolerance_rad = 0.01;
  lc.stop_iterations = 2;
  Rig r(lc);
  EXPECT_FALSE(r.iteration(0, 1.0, 0.005).learning_stopped);
  EXPECT_FALSE(r.iteration(1, 1.0, 0.02).learning_stopped);  // streak broken
  EXPECT_FALSE(r.iteration(2, 1.0, 0.004).learning_stopped);
  EXPECT_FALSE(r.ctl.learning_frozen(0));
  EXPECT_TRUE(r.iteration(3, 1.0, 0.003).learning_stopped);
  EXPECT_TRUE(r.sup.learning_stopped());
  EXPECT_TRUE(r.ctl.learning_frozen(0));
  EXPECT_TRUE(r.ctl.learning_frozen(1));
}

TEST(LearningSupervisor, ClampsLearnedTorquePerJoint) {
  LearningConfig lc{};
  lc.max_learned_torque_Nm[1] = 5.0;
  Rig r(lc);
  const LearningEvent ev = r.iteration(0, 8.0, 0.1);
  EXPECT_EQ(ev.clamped_samples, static_cast<long>(kTicks));  // joint 2 only
  const auto p = r.ctl.store().previous_profile();
  EXPECT_DOUBLE_EQ(p[0], 8.0);
  EXPECT_DOUBLE_EQ(p[1], 5.0);
}

TEST(LearningSupervisor, FrozenJointKeepsItsProfileThroughAnIteration) {
  LearningConfig lc{};
  lc.freeze[0] = true;
  Rig r(lc);
  std::vector<double> p = {3, 30, 3, 30, 3, 30, 3, 30};
  ASSERT_EQ(r.ctl.mutable_store().load_previous(p, kTicks), Code::kOk);
  ASSERT_EQ(r.ctl.begin_iteration(1, kTicks), Code::kOk);
  ReferenceSample ref;
  ref.q_rad.setConstant(2, 1.0);  // error 1 rad on both joints
  ref.qdot_rad_s.setZero(2);
  ref.qddot_rad_s2.setZero(2);
  hal::JointState st;
  st.q_rad.setZero(2);
  st.qdot_rad_s.setZero(2);
  StepOutput out;
  for (Tick k = 0; k < static_cast<Tick>(kTicks); ++k) {
    st.sample_tick = k;
    ASSERT_EQ(r.ctl.step(k, ref, st, out), Code::kOk);
    EXPECT_DOUBLE_EQ(out.torque_Nm(0), 2.0 * 1.0 + 3.0);  // feedback still acts (beta 2)
  }
  ASSERT_EQ(r.ctl.end_iteration(), Code::kOk);
  const auto q = r.ctl.store().previous_profile();
  EXPECT_DOUBLE_EQ(q[0], 3.0);         // frozen: unchanged
  EXPECT_DOUBLE_EQ(q[1], 2.0 + 30.0);  // joint 2 learned
}

TEST(LearningSupervisor, RejectsBadSettings) {
  std::vector<double> s(100);
  LearningSupervisor sup;
  LearningConfig lc{};
  lc.rollback_factor = 1.0;
  EXPECT_EQ(sup.configure(lc, 2, 1000.0, 4, s), Code::kConfigLimitInvalid);
  lc = LearningConfig{};
  lc.max_learned_torque_Nm[0] = 0.0;
  EXPECT_EQ(sup.configure(lc, 2, 1000.0, 4, s), Code::kConfigLimitInvalid);
  lc = LearningConfig{};
  EXPECT_EQ(sup.configure(lc, 2, 1000.0, 100, s), Code::kConfigCapacity);
}

}  // namespace
}  // namespace aslpd
