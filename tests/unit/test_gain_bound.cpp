#include <gtest/gtest.h>

#include <cmath>

#include "aslpd/gain_bound.hpp"

namespace aslpd {
namespace {

// Independent check of a_max(d): simulate the scalar delayed loop
// v_{k+1} = v_k - a v_{k-d} and see it decay just below and grow just above.
double final_amplitude(double a, int d) {
  // history[k % 8] holds v_k; v_0 = 1, earlier samples 0.
  double history[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  history[0] = 1.0;
  double peak = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double vk = history[k % 8];
    const double vkd = k - d >= 0 ? history[(k - d) % 8] : 0.0;
    const double next = vk - a * vkd;
    history[(k + 1) % 8] = next;
    if (std::fabs(next) > 1e9) return 1e9;  // diverged (and before overflow makes NaN)
    if (k > 19000) peak = std::fmax(peak, std::fabs(next));
  }
  return peak;
}

TEST(GainBound, LoopGainLimitMatchesSimulatedDelayedLoop) {
  for (int d : {0, 1, 2, 3}) {
    const double a = loop_gain_limit(d);
    EXPECT_LT(final_amplitude(0.98 * a, d), 1e-3) << "d=" << d;
    EXPECT_GT(final_amplitude(1.02 * a, d), 1.0) << "d=" << d;
  }
  EXPECT_NEAR(loop_gain_limit(0), 2.0, 1e-12);
  EXPECT_NEAR(loop_gain_limit(1), 1.0, 1e-12);
}

// Constant reference and a constant diagonal inertia: the bound is analytic.
class FixedRef final : public Reference {
 public:
  int joints() const override { return 2; }
  double duration_s() const override { return 1.0; }
  void sample(double, ReferenceSample& out) const override {
    out.q_rad.setZero(2);
    out.qdot_rad_s.setZero(2);
    out.qddot_rad_s2.setZero(2);
  }
};
class DiagonalInertia final : public InertiaModel {
 public:
  int joints() const override { return 2; }
  void inertia(const JointVector&, JointMatrix& d) const override {
    d = JointMatrix::Zero(2, 2);
    d(0, 0) = 2.0;
    d(1, 1) = 0.5;
  }
};

TEST(GainBound, DiagonalPlantGivesPerJointFigureAndRotorInertiaRaisesIt) {
  FixedRef ref;
  DiagonalInertia model;
  JointVector kd0(2);
  kd0 << 20.0, 10.0;  // lambda = (10, 20): joint 2 binds
  GainBoundConfig cfg{};
  cfg.period_s = 1e-3;
  cfg.delay_ticks = 1;
  cfg.safety_factor = 1.0;
  cfg.samples = 3;
  GainBound b{};
  ASSERT_EQ(compute_gain_bound(cfg, kd0, ref, model, b), Code::kOk);
  EXPECT_NEAR(b.lambda_max_per_s, 20.0, 1e-9);
  EXPECT_NEAR(b.beta_limit, 1.0 / (1e-3 * 20.0), 1e-9);  // 50
  cfg.reflected_inertia_kgm2.resize(2);
  cfg.reflected_inertia_kgm2 << 0.0, 0.5;  // joint 2: 1.0 kg m^2 -> lambda 10
  ASSERT_EQ(compute_gain_bound(cfg, kd0, ref, model, b), Code::kOk);
  EXPECT_NEAR(b.beta_limit, 100.0, 1e-9);
  cfg.safety_factor = 0.5;
  ASSERT_EQ(compute_gain_bound(cfg, kd0, ref, model, b), Code::kOk);
  EXPECT_NEAR(b.beta_max, 50.0, 1e-9);
  cfg.safety_factor = 1.5;
  EXPECT_EQ(compute_gain_bound(cfg, kd0, ref, model, b), Code::kConfigLimitInvalid);
}

TEST(GainBound, CapOrRefuse) {
  ScheduleConfig s{};  // paper: beta(8) = 16
  bool capped = false;
  EXPECT_EQ(apply_gain_bound(s, 20.0, 9, GainBoundPolicy::kRefuse, capped), Code::kOk);
  EXPECT_FALSE(capped);
  EXPECT_EQ(apply_gain_bound(s, 12.0, 9, GainBoundPolicy::kRefuse, capped),
            Code::kConfigScheduleInvalid);
  ASSERT_EQ(apply_gain_bound(s, 12.0, 9, GainBoundPolicy::kCap, capped), Code::kOk);
  EXPECT_TRUE(capped);
  EXPECT_DOUBLE_EQ(s.cap, 12.0);
  GainSchedule g;
  ASSERT_EQ(g.configure(s), Code::kOk);
  EXPECT_DOUBLE_EQ(g.beta(8), 12.0);
  EXPECT_EQ(apply_gain_bound(s, 0.5, 9, GainBoundPolicy::kCap, capped),
            Code::kConfigScheduleInvalid);  // not even beta(0) = 1 is stable
}

}  // namespace
}  // namespace aslpd
