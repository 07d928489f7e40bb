// Five-bar kinematics: FK/IK round trips, the working mode, analytic
// Jacobians against central finite differences, conditioning numbers.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <numbers>

#include "aslpd/sim/fivebar.hpp"

namespace {

using aslpd::sim::FiveBarConditioning;
using aslpd::sim::FiveBarKinematics;
using aslpd::sim::FiveBarParams;
using aslpd::sim::FiveBarPose;
using aslpd::sim::FiveBarSingularity;
using Vec = Eigen::Vector2d;
using Mat = Eigen::Matrix2d;

double wrap(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

// Points around the task (the A-B-C segment and a band around it).
std::vector<Vec> task_region() {
  std::vector<Vec> pts;
  for (int i = 0; i <= 8; ++i) {
    for (int j = -3; j <= 3; ++j) {
      const double s = i / 8.0;
      const Vec on_line = Vec(0.7, 0.3) + s * Vec(-0.2, 0.2);
      pts.push_back(on_line + 0.02 * j * Vec(1.0, 1.0).normalized());
    }
  }
  return pts;
}

// The end point built from the angles by each chain separately (test's own
// geometry, not the library's): both must give the same point.
Vec chain_point(const FiveBarParams& p, int chain, const FiveBarPose& pose) {
  if (chain == 1) {
    return Vec(p.base1_x_m, p.base1_y_m) +
           p.l1_m * Vec(std::cos(pose.q_rad(0)), std::sin(pose.q_rad(0))) +
           p.l2_m * Vec(std::cos(pose.passive_rad(0)), std::sin(pose.passive_rad(0)));
  }
  return Vec(p.base2_x_m, p.base2_y_m) +
         p.l4_m * Vec(std::cos(pose.q_rad(1)), std::sin(pose.q_rad(1))) +
         p.l3_m * Vec(std::cos(pose.passive_rad(1)), std::sin(pose.passive_rad(1)));
}

TEST(FiveBarKinematics, ForwardOfInverseIsIdentityAroundThePath) {
  const FiveBarParams p;
  const FiveBarKinematics kin(p);
  for (const Vec& x : task_region()) {
    FiveBarPose ik;
    ASSERT_TRUE(kin.inverse(x, ik)) << x.transpose();
    EXPECT_LT((chain_point(p, 1, ik) - x).norm(), 1e-14);
    EXPECT_LT((chain_point(p, 2, ik) - x).norm(), 1e-14);
    FiveBarPose fk;
    ASSERT_TRUE(kin.forward(ik.q_rad, fk));
    EXPECT_LT((fk.x_m - x).norm(), 1e-12) << x.transpose();
    EXPECT_NEAR(wrap(fk.passive_rad(0) - ik.passive_rad(0)), 0.0, 1e-12);
    EXPECT_NEAR(wrap(fk.passive_rad(1) - ik.passive_rad(1)), 0.0, 1e-12);
    EXPECT_LT((chain_point(p, 1, fk) - chain_point(p, 2, fk)).norm(), 1e-13);
  }
}

TEST(FiveBarKinematics, WorkingModeAtAIsElbowsOutAndAssemblyPlus) {
  const FiveBarParams p;
  const FiveBarKinematics kin(p);
  FiveBarPose a;
  ASSERT_TRUE(kin.inverse(Vec(0.7, 0.3), a));
  // elbow1 = +1: B counter-clockwise of O1->P, i.e. left of it.
  EXPECT_LT(std::sin(a.passive_rad(0) - a.q_rad(0)), 0.0);
  // elbow2 = -1: D clockwise of O2->P, i.e. right of it.
  EXPECT_GT(std::sin(a.passive_rad(1) - a.q_rad(1)), 0.0);
  EXPECT_GT(std::sin(a.passive_rad(1) - a.passive_rad(0)), 0.0);
  const Vec b = p.l1_m * Vec(std::cos(a.q_rad(0)), std::sin(a.q_rad(0)));
  const Vec d = Vec(0.6, 0.0) + p.l4_m * Vec(std::cos(a.q_rad(1)), std::sin(a.q_rad(1)));
  EXPECT_LT(b(0), 0.7);  // chain 1 elbow on the left of P
  EXPECT_GT(d(0), 0.7);  // chain 2 elbow on the right of P
}

TEST(FiveBarKinematics, OtherWorkingModesRoundTripToo) {
  for (int e1 : {-1, 1}) {
    for (int e2 : {-1, 1}) {
      FiveBarParams p;
      p.elbow1 = e1;
      p.elbow2 = e2;
      const FiveBarKinematics probe(p);
      FiveBarPose a;
      ASSERT_TRUE(probe.inverse(Vec(0.7, 0.3), a));
      p.assembly = std::sin(a.passive_rad(1) - a.passive_rad(0)) > 0.0 ? 1 : -1;
      const FiveBarKinematics kin(p);
      for (const Vec& x : task_region()) {
        FiveBarPose ik, fk;
        ASSERT_TRUE(kin.inverse(x, ik));
        ASSERT_TRUE(kin.forward(ik.q_rad, fk));
        EXPECT_LT((fk.x_m - x).norm(), 1e-12) << e1 << " " << e2 << " " << x.transpose();
      }
    }
  }
}

TEST(FiveBarKinematics, ForwardRefusesALoopThatCannotClose) {
  const FiveBarKinematics kin;
  FiveBarPose pose;
  // phi1 = pi, phi4 = 0: |BD| = 0.4 + 0.6 + 0.6 = 1.6 > l2 + l3 = 1.4.
  EXPECT_FALSE(kin.forward(Vec(std::numbers::pi, 0.0), pose));
  EXPECT_FALSE(kin.inverse(Vec(2.0, 2.0), pose));
}

// Central difference of f around x in direction e_k.
template <typename F>
Vec diff(F f, const Vec& x, int k, double h = 1e-6) {
  Vec xp = x, xm = x;
  xp(k) += h;
  xm(k) -= h;
  return (f(xp) - f(xm)) / (2.0 * h);
}

TEST(FiveBarKinematics, AnalyticJacobiansMatchFiniteDifferences) {
  const FiveBarParams p;
  const FiveBarKinematics kin(p);
  double worst = 0.0;
  for (const Vec& x : task_region()) {
    FiveBarPose pose;
    ASSERT_TRUE(kin.inverse(x, pose));
    const Vec q = pose.q_rad;
    const auto fk_x = [&](const Vec& qq) {
      FiveBarPose o;
      EXPECT_TRUE(kin.forward(qq, o));
      return Vec(o.x_m);
    };
    const auto fk_passive = [&](const Vec& qq) {
      FiveBarPose o;
      EXPECT_TRUE(kin.forward(qq, o));
      return Vec(o.passive_rad);
    };
    const auto closure_act = [&](const Vec& a) {
      return kin.closure_residual(Eigen::Vector4d(a(0), a(1), pose.passive_rad(0), pose.passive_rad(1)));
    };
    const auto closure_pas = [&](const Vec& a) {
      return kin.closure_residual(Eigen::Vector4d(q(0), q(1), a(0), a(1)));
    };
    Mat j_fd, s_fd, pa_fd, pp_fd, c1_fd, c2_fd;
    for (int k = 0; k < 2; ++k) {
      j_fd.col(k) = diff(fk_x, q, k);
      s_fd.col(k) = diff(fk_passive, q, k);
      pa_fd.col(k) = diff(closure_act, q, k);
      pp_fd.col(k) = diff(closure_pas, pose.passive_rad, k);
    }
    const auto chain1 = [&](const Vec& a) {
      return Vec(p.l1_m * Vec(std::cos(a(0)), std::sin(a(0))) + p.l2_m * Vec(std::cos(a(1)), std::sin(a(1))));
    };
    const auto chain2 = [&](const Vec& a) {
      return Vec(p.l4_m * Vec(std::cos(a(0)), std::sin(a(0))) + p.l3_m * Vec(std::cos(a(1)), std::sin(a(1))));
    };
    const Vec a1(q(0), pose.passive_rad(0)), a2(q(1), pose.passive_rad(1));
    for (int k = 0; k < 2; ++k) {
      c1_fd.col(k) = diff(chain1, a1, k);
      c2_fd.col(k) = diff(chain2, a2, k);
    }
    const double e[] = {
        (kin.jacobian(pose) - j_fd).norm(),
        (kin.passive_jacobian(pose) - s_fd).norm(),
        (kin.constraint_jacobian_actuated(pose) - pa_fd).norm(),
        (kin.constraint_jacobian_passive(pose) - pp_fd).norm(),
        (kin.chain_jacobian(1, pose) - c1_fd).norm(),
        (kin.chain_jacobian(2, pose) - c2_fd).norm(),
    };
    for (double v : e) {
      EXPECT_LT(v, 1e-8);
      worst = std::max(worst, v);
    }
    // Parallel-robot form A x' = B q' must agree with J.
    EXPECT_LT((kin.parallel_jacobian(pose) * kin.jacobian(pose) - kin.serial_jacobian(pose)).norm(),
              1e-12);
  }
  RecordProperty("worst_fd_jacobian_error", std::to_string(worst));
  std::printf("[five-bar] worst |analytic - central FD| over Jacobians: %.2e\n", worst);
}

TEST(FiveBarKinematics, ConditionNumberMatchesSvd) {
  const Mat ms[] = {(Mat() << 1, 2, 3, 4).finished(), (Mat() << 0.4, -0.1, 0.02, 0.6).finished(),
                    (Mat() << 1, 1, 1, 1.0001).finished(), Mat::Identity()};
  for (const Mat& m : ms) {
    const Eigen::JacobiSVD<Mat> svd(m);
    const double ref = svd.singularValues()(0) / svd.singularValues()(1);
    EXPECT_NEAR(aslpd::sim::condition_number(m), ref, 1e-9 * ref);
  }
  EXPECT_TRUE(std::isinf(aslpd::sim::condition_number((Mat() << 1, 2, 2, 4).finished())));
}

TEST(FiveBarKinematics, ConditioningFlagsEachKind) {
  const FiveBarKinematics kin;
  FiveBarPose pose;
  // Hand-made configurations (angles only matter for the numbers).
  pose.q_rad << 0.3, 2.0;
  pose.passive_rad << 0.3 + 1e-3, 1.0;  // link 2 in line with link 1
  double worst = 0.0;
  EXPECT_EQ(FiveBarKinematics::classify(kin.conditioning(pose), 100.0, worst),
            FiveBarSingularity::serial_chain1);
  pose.passive_rad << 1.0, 2.0 + std::numbers::pi - 1e-3;  // link 3 folded back on link 4
  EXPECT_EQ(FiveBarKinematics::classify(kin.conditioning(pose), 100.0, worst),
            FiveBarSingularity::serial_chain2);
  pose.q_rad << 0.0, 3.0;
  pose.passive_rad << 1.0, 1.0 + std::numbers::pi + 1e-3;  // distal links in line
  EXPECT_EQ(FiveBarKinematics::classify(kin.conditioning(pose), 100.0, worst),
            FiveBarSingularity::parallel);
  EXPECT_GT(worst, 1000.0);
  pose.passive_rad << 1.0, 2.5;
  EXPECT_EQ(FiveBarKinematics::classify(kin.conditioning(pose), 100.0, worst),
            FiveBarSingularity::none);
}

}  // namespace
