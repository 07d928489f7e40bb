// The serial arm against an independent formulation written here: inertia from
// the links' centre-of-mass Jacobians, gravity from the gradient of the
// potential energy of the centres of mass, Coriolis from the Lagrangian.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "aslpd/sim/serial_arm.hpp"

namespace aslpd::sim {
namespace {

using Vec = Eigen::Vector2d;
using Mat = Eigen::Matrix2d;

const SerialArmParams kP{};

// Independent: D = sum m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i (planar, angles from horizontal).
Mat inertia_from_jacobians(const Vec& q) {
  const double s1 = std::sin(q(0)), c1 = std::cos(q(0));
  const double s12 = std::sin(q(0) + q(1)), c12 = std::cos(q(0) + q(1));
  Eigen::Matrix2d jv1, jv2;
  jv1 << -kP.lc1_m * s1, 0.0, kP.lc1_m * c1, 0.0;
  jv2 << -kP.l1_m * s1 - kP.lc2_m * s12, -kP.lc2_m * s12, kP.l1_m * c1 + kP.lc2_m * c12,
      kP.lc2_m * c12;
  Eigen::RowVector2d jw1(1.0, 0.0), jw2(1.0, 1.0);
  return kP.m1_kg * jv1.transpose() * jv1 + kP.m2_kg * jv2.transpose() * jv2 +
         kP.I1_kgm2 * jw1.transpose() * jw1 + kP.I2_kgm2 * jw2.transpose() * jw2;
}

double potential_from_geometry(const Vec& q) {
  const double y1 = kP.lc1_m * std::sin(q(0));
  const double y2 = kP.l1_m * std::sin(q(0)) + kP.lc2_m * std::sin(q(0) + q(1));
  return kP.gravity_m_s2 * (kP.m1_kg * y1 + kP.m2_kg * y2);
}

// Coriolis/centrifugal vector from the Lagrangian: D' q' - 1/2 d/dq (q'^T D q').
Vec coriolis_vector_from_lagrangian(const Vec& q, const Vec& qd) {
  const double h = 1e-6;
  Mat ddot = Mat::Zero();
  Vec grad = Vec::Zero();
  for (int k = 0; k < 2; ++k) {
    Vec dq = Vec::Zero();
    dq(k) = h;
    const Mat dD = (inertia_from_jacobians(q + dq) - inertia_from_jacobians(q - dq)) / (2 * h);
    ddot += dD * qd(k);
    grad(k) = 0.5 * qd.dot(dD * qd);
  }
  return ddot * qd - grad;
}

class AlongPath : public ::testing::TestWithParam<double> {};

TEST_P(AlongPath, InertiaMatchesJacobianFormAndIsSpd) {
  const double t = GetParam();
  const Vec q(std::sin(3 * t), std::cos(3 * t));
  const SerialArmModel m;
  const Mat d = m.inertia(q);
  EXPECT_LT((d - inertia_from_jacobians(q)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(d(0, 1), d(1, 0));
  const Eigen::SelfAdjointEigenSolver<Mat> es(d);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0);
}

TEST_P(AlongPath, GravityIsGradientOfPotential) {
  const double t = GetParam();
  const Vec q(std::sin(3 * t), std::cos(3 * t));
  const SerialArmModel m;
  const double h = 1e-6;
  for (int k = 0; k < 2; ++k) {
    Vec dq = Vec::Zero();
    dq(k) = h;
    const double fd = (potential_from_geometry(q + dq) - potential_from_geometry(q - dq)) / (2 * h);
    EXPECT_NEAR(m.gravity(q)(k), fd, 1e-6);
  }
  EXPECT_NEAR(m.potential_energy_J(q), potential_from_geometry(q), 1e-12);
}

TEST_P(AlongPath, CoriolisMatchesLagrangianAndDdotMinus2CIsSkew) {
  const double t = GetParam();
  const Vec q(std::sin(3 * t), std::cos(3 * t));
  const Vec qd(3 * std::cos(3 * t), -3 * std::sin(3 * t));
  const SerialArmModel m;
  const Vec c = m.coriolis(q, qd) * qd;
  const Vec c_ref = coriolis_vector_from_lagrangian(q, qd);
  EXPECT_NEAR(c(0), c_ref(0), 1e-6);
  EXPECT_NEAR(c(1), c_ref(1), 1e-6);
  const Mat n = m.inertia_rate(q, qd) - 2.0 * m.coriolis(q, qd);
  EXPECT_LT((n + n.transpose()).norm(), 1e-12);
  // D' against a finite difference of D along the motion.
  const double h = 1e-6;
  const Mat ddot_fd = (m.inertia(q + h * qd) - m.inertia(q - h * qd)) / (2 * h);
  EXPECT_LT((m.inertia_rate(q, qd) - ddot_fd).norm(), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(PaperReference, AlongPath,
                         ::testing::Values(0.0, 0.3, 0.77, 1.2, 2.05, 2.9, 3.6, 4.4, 5.0));

TEST(SerialArm, EnergyConservedWithGravityAndZeroTorque) {
  SerialArmParams p{};
  p.disturbance_scale = 0.0;
  SerialArmPlant plant(p);
  const double q0[2] = {0.8, 0.3};
  const double v0[2] = {1.0, -2.0};
  plant.reset(q0, v0, 0.0);
  const SerialArmModel& m = plant.model();
  auto energy = [&] {
    double q[2], v[2];
    plant.state(q, v);
    const Vec qq(q[0], q[1]), vv(v[0], v[1]);
    return m.kinetic_energy_J(qq, vv) + m.potential_energy_J(qq);
  };
  const double e0 = energy();
  ASSERT_GT(std::fabs(e0), 10.0);
  const double tau[2] = {0.0, 0.0};
  double worst = 0.0;
  for (int i = 0; i < 10000; ++i) {  // 1 s at 0.1 ms
    plant.step(tau, 1e-4);
    worst = std::fmax(worst, std::fabs(energy() - e0) / std::fabs(e0));
  }
  EXPECT_LT(worst, 1e-6);
  double q[2], v[2];
  plant.state(q, v);
  EXPECT_GT(std::fabs(q[0] - q0[0]), 0.1);  // it really moved
}

TEST(SerialArm, DisturbanceIsThePapersRepetitiveTerm) {
  SerialArmParams p{};
  p.disturbance_scale = 10.0;
  const SerialArmModel m(p);
  const Vec d = m.disturbance(2.0);
  EXPECT_NEAR(d(0), 10.0 * 0.3 * std::sin(2.0), 1e-12);
  EXPECT_NEAR(d(1), 10.0 * 0.1 * (1.0 - std::exp(-2.0)), 1e-12);
}

TEST(SerialArm, HoldingTorqueEqualsGravityKeepsArmStill) {
  SerialArmParams p{};
  p.disturbance_scale = 0.0;
  SerialArmPlant plant(p);
  const double q0[2] = {0.4, -0.7};
  const double v0[2] = {0.0, 0.0};
  plant.reset(q0, v0, 0.0);
  const Vec g = plant.model().gravity(Vec(q0[0], q0[1]));
  const double tau[2] = {g(0), g(1)};
  for (int i = 0; i < 1000; ++i) plant.step(tau, 1e-3);
  double q[2], v[2];
  plant.state(q, v);
  EXPECT_NEAR(q[0], q0[0], 1e-9);
  EXPECT_NEAR(q[1], q0[1], 1e-9);
}

}  // namespace
}  // namespace aslpd::sim
