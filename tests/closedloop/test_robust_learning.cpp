// Learning past the paper's eight iterations on a sampled, delayed, noisy loop
// (issue 6), closed loop through the in-process serial arm at 1 kHz with a
// one-tick actuation delay (synchronous CANopen).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "serial_study.hpp"

namespace aslpd {
namespace {

tools::SerialStudyConfig delayed_1khz(int iterations) {
  tools::SerialStudyConfig c{};
  c.rate_hz = 1000.0;
  c.actuation_delay_ticks = 1;
  c.iterations = iterations;
  c.trace_iterations.clear();
  return c;
}

std::vector<IterationReport> run(const tools::SerialStudyConfig& cfg, tools::SerialStudy* out = nullptr) {
  tools::SerialStudy local;
  tools::SerialStudy& s = out != nullptr ? *out : local;
  EXPECT_EQ(s.configure(cfg), "");
  std::vector<IterationReport> reps;
  for (int j = 0; j < cfg.iterations; ++j) {
    reps.push_back(s.run_iteration(j));
    if (!ok(reps.back().result)) break;
  }
  return reps;
}

int first_iteration_with_torque_above(const std::vector<IterationReport>& reps, double limit_Nm) {
  for (const auto& r : reps) {
    if (r.metrics.max_abs_torque_Nm[0] > limit_Nm || r.metrics.max_abs_torque_Nm[1] > limit_Nm) {
      return r.iteration;
    }
  }
  return -1;
}

TEST(RobustLearning, PaperScheduleDivergesWithOneTickDelayAt1kHz) {
  const auto reps = run(delayed_1khz(30));
  ASSERT_EQ(reps.size(), 30u);
  // Errors bottom out, then the unbounded beta = 2j passes the loop's gain
  // margin (beta ~ 29 here) and joint-2 torque explodes. Measured: the error
  // minimum at iteration 13, 1091 N m at iteration 15.
  std::size_t best = 0;
  for (std::size_t j = 1; j < reps.size(); ++j) {
    if (reps[j].metrics.max_abs_e_rad[0] < reps[best].metrics.max_abs_e_rad[0]) best = j;
  }
  EXPECT_GE(best, 9u);
  EXPECT_LE(best, 15u);
  const int diverged = first_iteration_with_torque_above(reps, 1000.0);
  EXPECT_GE(diverged, 13);
  EXPECT_LE(diverged, 18);
  EXPECT_GT(reps.back().metrics.max_abs_edot_rad_s[1], 10.0 * reps[8].metrics.max_abs_edot_rad_s[1]);
}

TEST(RobustLearning, ACapAloneIsNotEnough) {
  // beta capped at 12, below the gain margin, no Q-filter: the band with
  // |S| > 1 still grows every iteration. Measured: 1109 N m at iteration 24.
  auto cfg = delayed_1khz(30);
  cfg.beta_cap = 12.0;
  const int diverged = first_iteration_with_torque_above(run(cfg), 1000.0);
  EXPECT_GE(diverged, 18);
  EXPECT_LE(diverged, 29);
}

TEST(RobustLearning, ComputedCapAndQFilterStayBoundedFor200Iterations) {
  auto cfg = delayed_1khz(200);
  cfg.robust = true;
  tools::SerialStudy study;
  const auto reps = run(cfg, &study);
  ASSERT_EQ(reps.size(), 200u) << "aborted: " << to_string(reps.back().result);
  EXPECT_TRUE(study.beta_capped());
  EXPECT_NEAR(study.gain_bound().beta_limit, 29.3, 0.1);  // T beta lambda_max(D^-1 Kd0) < 1
  const auto& it8 = reps[8].metrics;
  for (std::size_t j = 180; j < 200; ++j) {
    const auto& m = reps[j].metrics;
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(m.max_abs_e_rad[i], it8.max_abs_e_rad[i]) << "iteration " << j << " joint " << i + 1;
      EXPECT_LE(m.max_abs_torque_Nm[i], 1.5 * it8.max_abs_torque_Nm[i])
          << "iteration " << j << " joint " << i + 1;
    }
  }
}

TEST(RobustLearning, NoiseChatterStaysBoundedWithFilterAndGrowsWithout) {
  auto cfg = delayed_1khz(200);
  cfg.robust = true;
  cfg.sensor.sigma_q_rad = 1e-4;
  cfg.sensor.sigma_qdot_rad_s = 0.01;
  cfg.sensor.encoder_counts_per_rev = 262144;  // 18-bit encoder
  cfg.sensor.torque_lsb_Nm = 0.01;
  cfg.sensor.seed = 42;
  tools::SerialStudy study;
  const auto reps = run(cfg, &study);
  ASSERT_EQ(reps.size(), 200u);
  // The floor nothing can remove: this iteration's feedback on the noise,
  // RMS(dT) = beta sqrt(2) sqrt((Kd0 sigma_qdot)^2 + (Kp0 sigma_q)^2) for
  // joint 2 (Kp0 = Kd0 = 10). Bound: 1.5 x that floor, every iteration.
  const double beta = study.beta_cap();
  const double floor_Nm = beta * std::sqrt(2.0) * std::hypot(10.0 * 0.01, 10.0 * 1e-4);
  const double bound_Nm = 1.5 * floor_Nm;
  double worst = 0.0;
  for (const auto& r : reps) worst = std::max(worst, r.metrics.rms_dtorque_Nm(1));
  EXPECT_LT(worst, bound_Nm) << "floor " << floor_Nm;

  // Without the filter (cap only) the stored torque accumulates every past
  // beta-scaled noise sample and the chatter runs away.
  cfg.q_filter = false;
  cfg.iterations = 40;
  const auto raw = run(cfg);
  double raw_worst = 0.0;
  for (const auto& r : raw) raw_worst = std::max(raw_worst, r.metrics.rms_dtorque_Nm(1));
  EXPECT_GT(raw_worst, 10.0 * bound_Nm);
  EXPECT_GT(raw.back().metrics.rms_dtorque_Nm(1), 5.0 * raw[3].metrics.rms_dtorque_Nm(1));
}

}  // namespace
}  // namespace aslpd
