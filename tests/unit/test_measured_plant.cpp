#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "aslpd/sim/measured_plant.hpp"
#include "aslpd/sim/serial_arm.hpp"

namespace aslpd::sim {
namespace {

TEST(MeasuredPlant, SeededNoiseIsReproducibleAndHasTheStatedSigma) {
  SerialArmParams p{};
  SerialArmPlant a(p), b(p);
  SensorModel m{};
  m.sigma_q_rad = 1e-4;
  m.sigma_qdot_rad_s = 0.01;
  m.seed = 7;
  MeasuredPlant ma(a, m), mb(b, m);
  const double q0[2] = {0.0, 1.0}, v0[2] = {0.0, 0.0};
  ma.reset(q0, v0, 0.0);
  mb.reset(q0, v0, 0.0);
  double sum2 = 0.0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    double qa[2], va[2], qb[2], vb[2], qt[2], vt[2];
    ma.state(qa, va);
    mb.state(qb, vb);
    a.state(qt, vt);
    ASSERT_EQ(qa[0], qb[0]);  // same seed, same draws
    sum2 += (va[1] - vt[1]) * (va[1] - vt[1]);
    ma.reset(q0, v0, 0.0);  // new draw each reset, true state unchanged
    mb.reset(q0, v0, 0.0);
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.01, 0.0005);
}

TEST(MeasuredPlant, EncoderAndTorqueQuantisation) {
  SerialArmParams p{};
  p.gravity_m_s2 = 0.0;
  p.disturbance_scale = 0.0;
  SerialArmPlant arm(p);
  SensorModel m{};
  m.encoder_counts_per_rev = 4096;
  m.torque_lsb_Nm = 0.5;
  MeasuredPlant mp(arm, m);
  const double q0[2] = {0.1234, -0.5}, v0[2] = {0.0, 0.0};
  mp.reset(q0, v0, 0.0);
  double q[2], v[2];
  mp.state(q, v);
  const double lsb = 2.0 * std::numbers::pi / 4096;
  EXPECT_NEAR(std::remainder(q[0], lsb), 0.0, 1e-12);
  EXPECT_LE(std::fabs(q[0] - q0[0]), lsb / 2 + 1e-15);
  // 0.2 N m rounds to 0: no motion without gravity; 0.3 rounds to 0.5 and moves.
  const double small[2] = {0.2, 0.2};
  mp.step(small, 0.01);
  double qt[2], vt[2];
  arm.state(qt, vt);
  EXPECT_EQ(vt[0], 0.0);
  const double big[2] = {0.3, 0.0};
  mp.step(big, 0.01);
  arm.state(qt, vt);
  EXPECT_GT(std::fabs(vt[0]), 0.0);
}

}  // namespace
}  // namespace aslpd::sim
