// Five-bar dynamics. The library reduces the open-chain Lagrangian of the four
// links through the loop closure (two actuated angles). It is checked here
// against an independent formulation written from scratch in this file:
// maximal coordinates (x, y, phi of each link's centre of mass, 12 of them),
// Newton-Euler with a diagonal mass matrix, the five pin joints as 10
// constraints with Lagrange multipliers. The two share nothing but the
// parameters: no closed-chain Lagrangian, no passive Jacobian, no Christoffel
// terms on this side.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <vector>

#include "alloc_counter.hpp"  // tests/support: malloc and global new, counted while armed
#include "aslpd/sim/fivebar.hpp"
#include "aslpd/sim/fivebar_path.hpp"
#include "aslpd/sim/rk4.hpp"

namespace {

using aslpd::sim::FiveBarGravity;
using aslpd::sim::FiveBarModel;
using aslpd::sim::FiveBarParams;
using aslpd::sim::FiveBarPlant;
using aslpd::sim::FiveBarPose;
using Vec = Eigen::Vector2d;
using Mat = Eigen::Matrix2d;

// ---- independent maximal-coordinate model ----------------------------------
// Bodies 0..3 = links 1, 2, 3, 4. Each link's frame has its origin at the
// link's joint nearer the base along its chain and x along the link; the
// centre of mass sits at r (cos theta, sin theta) in that frame.
struct Body {
  double m, I, l, r, theta;
};

struct Maximal {
  FiveBarParams p;
  Body body[4];
  Vec o1, o2;
  double g;

  explicit Maximal(const FiveBarParams& prm)
      : p(prm),
        body{{prm.m1_kg, prm.I1_kgm2, prm.l1_m, prm.r1_m, prm.theta1_rad},
             {prm.m2_kg, prm.I2_kgm2, prm.l2_m, prm.r2_m, prm.theta2_rad},
             {prm.m3_kg, prm.I3_kgm2, prm.l3_m, prm.r3_m, prm.theta3_rad},
             {prm.m4_kg, prm.I4_kgm2, prm.l4_m, prm.r4_m, prm.theta4_rad}},
        o1(prm.base1_x_m, prm.base1_y_m),
        o2(prm.base2_x_m, prm.base2_y_m),
        g(prm.gravity == FiveBarGravity::in_plane ? prm.gravity_m_s2 : 0.0) {}

  static Mat rot(double a) {
    Mat r;
    r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    return r;
  }
  // Local point s of body k relative to its centre of mass.
  Vec arm(int k, const Vec& s) const {
    const Body& b = body[k];
    return s - b.r * Vec(std::cos(b.theta), std::sin(b.theta));
  }

  // Pin joints: (body, local point) pairs; body -1 is ground at a fixed point.
  struct Pin {
    int a;
    Vec sa;
    int b;
    Vec sb;
    Vec ground;
  };
  std::vector<Pin> pins() const {
    return {
        {0, Vec(0, 0), -1, Vec(0, 0), o1},                     // O1
        {0, Vec(body[0].l, 0), 1, Vec(0, 0), Vec::Zero()},     // B
        {1, Vec(body[1].l, 0), 2, Vec(body[2].l, 0), Vec::Zero()},  // P
        {2, Vec(0, 0), 3, Vec(body[3].l, 0), Vec::Zero()},     // D
        {3, Vec(0, 0), -1, Vec(0, 0), o2},                     // O2
    };
  }

  // z = (x, y, phi) per body. Link angles phi1..phi4 from the pose.
  Eigen::VectorXd positions(const FiveBarPose& pose) const {
    const double phi[4] = {pose.q_rad(0), pose.passive_rad(0), pose.passive_rad(1), pose.q_rad(1)};
    // Walk each chain from its base.
    const Vec b_pt = o1 + body[0].l * Vec(std::cos(phi[0]), std::sin(phi[0]));
    const Vec d_pt = o2 + body[3].l * Vec(std::cos(phi[3]), std::sin(phi[3]));
    const Vec origin[4] = {o1, b_pt, d_pt, o2};
    Eigen::VectorXd z(12);
    for (int k = 0; k < 4; ++k) {
      const Vec c = origin[k] + rot(phi[k]) * Vec(body[k].r * std::cos(body[k].theta),
                                                  body[k].r * std::sin(body[k].theta));
      z.segment<3>(3 * k) << c(0), c(1), phi[k];
    }
    return z;
  }

  // Constraint Jacobian C (10 x 12) and bias b with C z'' = b.
  void constraints(const Eigen::VectorXd& z, const Eigen::VectorXd& zd, Eigen::MatrixXd& c,
                   Eigen::VectorXd& bias) const {
    const auto ps = pins();
    c = Eigen::MatrixXd::Zero(10, 12);
    bias = Eigen::VectorXd::Zero(10);
    for (std::size_t j = 0; j < ps.size(); ++j) {
      const Eigen::Index row = static_cast<Eigen::Index>(2 * j);
      const auto add = [&](int k, const Vec& s, double sign) {
        const double phi = z(3 * k + 2);
        const double w = zd(3 * k + 2);
        const Vec rd = rot(phi) * arm(k, s);
        const Vec drd(-rd(1), rd(0));  // d(R d)/dphi
        c.block<2, 2>(row, 3 * k) += sign * Mat::Identity();
        c.block<2, 1>(row, 3 * k + 2) += sign * drd;
        // point'' = c'' + drd phi'' - rd phi'^2  ->  move -rd phi'^2 to the right
        bias.segment<2>(row) += sign * rd * (w * w);
      };
      add(ps[j].a, ps[j].sa, +1.0);
      if (ps[j].b >= 0) add(ps[j].b, ps[j].sb, -1.0);
    }
  }

  Eigen::VectorXd velocities(const Eigen::VectorXd& z, const Vec& qdot) const {
    Eigen::MatrixXd c;
    Eigen::VectorXd bias;
    constraints(z, Eigen::VectorXd::Zero(12), c, bias);
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(12, 12);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(12);
    a.topRows(10) = c;
    a(10, 2) = 1.0;   // phi1'
    a(11, 11) = 1.0;  // phi4'
    rhs(10) = qdot(0);
    rhs(11) = qdot(1);
    return a.fullPivLu().solve(rhs);
  }

  // (phi1'', phi4'') from Newton-Euler with multipliers.
  Vec actuated_acceleration(const FiveBarPose& pose, const Vec& qdot, const Vec& tau) const {
    const Eigen::VectorXd z = positions(pose);
    const Eigen::VectorXd zd = velocities(z, qdot);
    Eigen::MatrixXd c;
    Eigen::VectorXd bias;
    constraints(z, zd, c, bias);
    Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(22, 22);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(22);
    for (int k = 0; k < 4; ++k) {
      kkt(3 * k, 3 * k) = body[k].m;
      kkt(3 * k + 1, 3 * k + 1) = body[k].m;
      kkt(3 * k + 2, 3 * k + 2) = body[k].I;
      rhs(3 * k + 1) = -body[k].m * g;
    }
    rhs(2) += tau(0);   // motor 1 drives link 1 against the ground
    rhs(11) += tau(1);  // motor 2 drives link 4 against the ground
    kkt.block(0, 12, 12, 10) = -c.transpose();
    kkt.block(12, 0, 10, 12) = c;
    rhs.tail(10) = bias;
    const Eigen::VectorXd sol = kkt.fullPivLu().solve(rhs);
    return {sol(2), sol(11)};
  }

  double kinetic(const FiveBarPose& pose, const Vec& qdot) const {
    const Eigen::VectorXd zd = velocities(positions(pose), qdot);
    double t = 0.0;
    for (int k = 0; k < 4; ++k) {
      t += 0.5 * body[k].m * (zd(3 * k) * zd(3 * k) + zd(3 * k + 1) * zd(3 * k + 1)) +
           0.5 * body[k].I * zd(3 * k + 2) * zd(3 * k + 2);
    }
    return t;
  }
  double potential(const FiveBarPose& pose) const {
    const Eigen::VectorXd z = positions(pose);
    double v = 0.0;
    for (int k = 0; k < 4; ++k) v += body[k].m * g * z(3 * k + 1);
    return v;
  }
};

// Off-table parameters that light up every term Table 2 leaves at zero
// (offsets theta_i) and break the symmetries that could hide swapped indices.
FiveBarParams odd_params() {
  FiveBarParams p;
  p.m1_kg = 0.9;
  p.m2_kg = 1.3;
  p.m3_kg = 1.7;
  p.m4_kg = 1.1;
  p.r1_m = 0.15;
  p.r2_m = 0.35;
  p.r3_m = 0.45;
  p.r4_m = 0.25;
  p.I1_kgm2 = 0.05;
  p.I2_kgm2 = 0.08;
  p.I3_kgm2 = 0.11;
  p.I4_kgm2 = 0.03;
  p.theta1_rad = 0.2;
  p.theta2_rad = -0.3;
  p.theta3_rad = 0.4;
  p.theta4_rad = -0.15;
  p.base2_y_m = 0.05;
  return p;
}

std::vector<Vec> path_points() {
  std::vector<Vec> pts;
  for (int i = 0; i <= 10; ++i) pts.push_back(Vec(0.7, 0.3) + (i / 10.0) * Vec(-0.2, 0.2));
  return pts;
}

TEST(FiveBarDynamics, MatchesIndependentLagrangeMultiplierModel) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_rel = 0.0;
  for (const FiveBarParams& base : {FiveBarParams{}, odd_params()}) {
    for (FiveBarGravity grav : {FiveBarGravity::in_plane, FiveBarGravity::normal_to_plane}) {
      FiveBarParams p = base;
      p.gravity = grav;
      const FiveBarModel model(p);
      const Maximal ref(p);
      for (const Vec& x : path_points()) {
        FiveBarPose pose;
        ASSERT_TRUE(model.kinematics().inverse(x, pose));
        for (int trial = 0; trial < 4; ++trial) {
          const Vec qdot(3.0 * u(rng), 3.0 * u(rng));
          const Vec tau(5.0 * u(rng), 5.0 * u(rng));
          const Vec mine = model.acceleration(0.0, pose.q_rad, qdot, tau);
          const Vec theirs = ref.actuated_acceleration(pose, qdot, tau);
          const double rel = (mine - theirs).norm() / std::max(1.0, theirs.norm());
          worst_rel = std::max(worst_rel, rel);
          EXPECT_LT(rel, 1e-9) << "x " << x.transpose() << " mine " << mine.transpose()
                               << " ref " << theirs.transpose();
          // Energies from the independent body velocities.
          const double t_ref = ref.kinetic(pose, qdot);
          EXPECT_NEAR(model.kinetic_energy_J(pose.q_rad, qdot), t_ref, 1e-10 * std::max(1.0, t_ref));
          EXPECT_NEAR(model.potential_energy_J(pose.q_rad), ref.potential(pose), 1e-10);
        }
      }
    }
  }
  std::printf("[five-bar] reduced vs maximal-coordinate accelerations: worst relative %.2e\n",
              worst_rel);
}

TEST(FiveBarDynamics, TermsSplitAsAdvertised) {
  // D q'' + h + G = T: with q'' from acceleration(), the residual vanishes,
  // h is quadratic in q' and G is what holds the arm still.
  const FiveBarModel model;
  FiveBarPose pose;
  ASSERT_TRUE(model.kinematics().inverse(Vec(0.62, 0.38), pose));
  const Vec q = pose.q_rad, qd(1.3, -0.7), tau(0.4, -1.1);
  const Vec qdd = model.acceleration(0.0, q, qd, tau);
  const Vec res = model.inertia(q) * qdd + model.velocity_product_Nm(q, qd) + model.gravity_Nm(q) - tau;
  EXPECT_LT(res.norm(), 1e-12);
  EXPECT_LT((model.velocity_product_Nm(q, 2.0 * qd) - 4.0 * model.velocity_product_Nm(q, qd)).norm(),
            1e-12);
  EXPECT_LT(model.acceleration(0.0, q, Vec::Zero(), model.gravity_Nm(q)).norm(), 1e-12);
}

TEST(FiveBarDynamics, InertiaSymmetricPositiveDefiniteAlongThePath) {
  for (aslpd::sim::ViaMode via : {aslpd::sim::ViaMode::pass_through, aslpd::sim::ViaMode::stop_at_b,
                                  aslpd::sim::ViaMode::pass_at_mean_velocity}) {
    aslpd::sim::AbcTask task;  // the kept quintic profile
    task.via = via;
    aslpd::sim::SepticPath path;
    ASSERT_TRUE(aslpd::sim::make_abc_path(task, path));
    const FiveBarModel model;
    const aslpd::sim::FiveBarTrajectory traj(model.params(), path);
    double min_eig = 1e9, max_eig = 0.0;
    for (int i = 0; i <= 500; ++i) {
      Vec q, qd, qdd;
      ASSERT_TRUE(traj.sample(i * 1e-3, q, qd, qdd));
      const Mat d = model.inertia(q);
      EXPECT_NEAR(d(0, 1), d(1, 0), 1e-14 * d.norm());
      const Eigen::SelfAdjointEigenSolver<Mat> es(d);
      min_eig = std::min(min_eig, es.eigenvalues()(0));
      max_eig = std::max(max_eig, es.eigenvalues()(1));
      EXPECT_GT(es.eigenvalues()(0), 0.0);
    }
    std::printf("[five-bar] D eigenvalues along A-B-C: [%.4f, %.4f] kg m^2\n", min_eig, max_eig);
  }
}

struct EnergyRun {
  double rel_drift_kinetic0;  // max |E - E0| / T0
  double rel_drift_total;     // max |E - E0| / |E0|
  double worst_condition;     // over the run, all kinds
  bool healthy;
};

EnergyRun run_energy(const FiveBarParams& p, const Vec& x0, const Vec& qdot0, double dt_s) {
  FiveBarPlant plant(p, 1);
  const FiveBarModel& m = plant.model();
  FiveBarPose a;
  EXPECT_TRUE(m.kinematics().inverse(x0, a));
  const double q0[2] = {a.q_rad(0), a.q_rad(1)};
  const double v0[2] = {qdot0(0), qdot0(1)};
  plant.reset(q0, v0, 0.0);
  const double t0 = m.kinetic_energy_J(a.q_rad, qdot0);
  const double e0 = t0 + m.potential_energy_J(a.q_rad);
  double drift = 0.0, worst = 0.0;
  const double zero[2] = {0.0, 0.0};
  const long steps = std::lround(1.0 / dt_s);
  for (long i = 0; i < steps; ++i) {
    plant.step(zero, dt_s);
    double q[2], v[2];
    plant.state(q, v);
    const Vec qv(q[0], q[1]), vv(v[0], v[1]);
    const double e = m.kinetic_energy_J(qv, vv) + m.potential_energy_J(qv);
    drift = std::max(drift, std::abs(e - e0));
    FiveBarPose pose;
    if (m.kinematics().forward(qv, pose)) {
      const auto c = m.kinematics().conditioning(pose);
      worst = std::max({worst, c.serial1, c.serial2, c.parallel});
    }
  }
  return {drift / t0, drift / std::abs(e0), worst, plant.healthy()};
}

TEST(FiveBarDynamics, EnergyConservedWithoutTorqueOrFriction) {
  // Starting states found by a scan (x0 over the workspace, |q'| = 0.85 rad/s)
  // for free motions that keep every condition number low for the whole
  // second; with gravity the mechanism falls through ~1.5 rad, so most
  // starts run into a type I or type II configuration before 1 s.
  struct Start {
    FiveBarGravity grav;
    Vec x0_m, qdot0_rad_s;
  };
  const Start starts[] = {
      {FiveBarGravity::normal_to_plane, Vec(0.35, 0.75), Vec(0.6, 0.6)},
      {FiveBarGravity::in_plane, Vec(0.45, 0.80), Vec(-0.6, 0.6)},
  };
  for (const Start& st : starts) {
    FiveBarParams p;
    p.gravity = st.grav;
    const FiveBarGravity grav = st.grav;
    for (double dt : {1e-3, 2.5e-4}) {
      const EnergyRun r = run_energy(p, st.x0_m, st.qdot0_rad_s, dt);
      std::printf("[five-bar] energy over 1 s, gravity %s, RK4 dt %.2e s: max|dE|/T0 %.2e, "
                  "max|dE|/|E0| %.2e, worst condition %.2f\n",
                  grav == FiveBarGravity::in_plane ? "in plane" : "off", dt, r.rel_drift_kinetic0,
                  r.rel_drift_total, r.worst_condition);
      EXPECT_TRUE(r.healthy);
      EXPECT_LT(r.worst_condition, 10.0);  // stayed clear of both kinds of singularity
      // Relative to the initial kinetic energy: stricter than relative to
      // E0, whose gravity part depends on where y = 0 is.
      EXPECT_LT(r.rel_drift_kinetic0, 1e-6);
    }
  }
}

TEST(FiveBarPlant, StepDoesNotAllocateAndFollowsRk4) {
  FiveBarPlant plant(FiveBarParams{}, 4);
  FiveBarPose a;
  ASSERT_TRUE(plant.model().kinematics().inverse(Vec(0.7, 0.3), a));
  const double q0[2] = {a.q_rad(0), a.q_rad(1)};
  const double v0[2] = {0.2, -0.1};
  plant.reset(q0, v0, 0.0);
  const double tau[2] = {1.0, -0.5};
  using aslpd::test_support::g_allocations;
  using aslpd::test_support::g_counting;
  // The counter must be live, or zero proves nothing.
  ASSERT_TRUE(aslpd::test_support::counter_sees_an_allocation());
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 100; ++i) plant.step(tau, 1e-3);
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_NEAR(plant.time_s(), 0.1, 1e-12);

  // Same thing by hand with rk4_step.
  Vec q = a.q_rad, qd(0.2, -0.1);
  for (int i = 0; i < 400; ++i) aslpd::sim::rk4_step(plant.model(), 0.0, 2.5e-4, Vec(1.0, -0.5), q, qd);
  double qs[2], vs[2];
  plant.state(qs, vs);
  EXPECT_NEAR(qs[0], q(0), 1e-12);
  EXPECT_NEAR(qs[1], q(1), 1e-12);
  EXPECT_NEAR(vs[0], qd(0), 1e-12);
  EXPECT_NEAR(vs[1], qd(1), 1e-12);
  EXPECT_TRUE(plant.healthy());
}

TEST(FiveBarPlant, UnassemblableResetLatchesUnhealthy) {
  FiveBarPlant plant;
  const double q[2] = {std::numbers::pi, 0.0};
  const double v[2] = {0.0, 0.0};
  plant.reset(q, v, 0.0);
  EXPECT_FALSE(plant.healthy());
  const double tau[2] = {1.0, 1.0};
  plant.step(tau, 1e-3);
  double qs[2], vs[2];
  plant.state(qs, vs);
  EXPECT_EQ(qs[0], q[0]);
  EXPECT_EQ(plant.time_s(), 0.0);
}

}  // namespace

// ---- Table 2 readings (docs/fivebar.md, "Readings of Table 2") --------------
namespace {

using aslpd::sim::BasePlacement;
using aslpd::sim::ComOrigin;
using aslpd::sim::InertiaReference;
using aslpd::sim::LinkNumbering;
using aslpd::sim::Table2Reading;

// Table 2 as printed, written out here (not the library's copy): m, l, r, I.
constexpr double kTab[5][4] = {
    {0, 0, 0, 0}, {1.0, 0.4, 0.2, 0.5}, {1.25, 0.6, 0.3, 1.0}, {1.5, 0.8, 0.3, 1.0}, {1.0, 0.6, 0.2, 0.5}};

TEST(FiveBarTable2, DefaultReadingIsTheModelDefault) {
  const FiveBarParams a = aslpd::sim::table2_params({});
  const FiveBarParams b{};
  const double fa[] = {a.m1_kg, a.m2_kg, a.m3_kg, a.m4_kg, a.l1_m, a.l2_m, a.l3_m, a.l4_m, a.l5_m,
                       a.r1_m, a.r2_m, a.r3_m, a.r4_m, a.I1_kgm2, a.I2_kgm2, a.I3_kgm2, a.I4_kgm2,
                       a.theta1_rad, a.theta2_rad, a.theta3_rad, a.theta4_rad, a.base1_x_m,
                       a.base1_y_m, a.base2_x_m, a.base2_y_m};
  const double fb[] = {b.m1_kg, b.m2_kg, b.m3_kg, b.m4_kg, b.l1_m, b.l2_m, b.l3_m, b.l4_m, b.l5_m,
                       b.r1_m, b.r2_m, b.r3_m, b.r4_m, b.I1_kgm2, b.I2_kgm2, b.I3_kgm2, b.I4_kgm2,
                       b.theta1_rad, b.theta2_rad, b.theta3_rad, b.theta4_rad, b.base1_x_m,
                       b.base1_y_m, b.base2_x_m, b.base2_y_m};
  for (std::size_t i = 0; i < std::size(fa); ++i) EXPECT_EQ(fa[i], fb[i]) << "field " << i;
  // And both are Table 2 with link i in slot i (numbering around the loop).
  EXPECT_EQ(b.m3_kg, kTab[3][0]);
  EXPECT_EQ(b.l3_m, kTab[3][1]);
  EXPECT_EQ(b.r3_m, kTab[3][2]);
  EXPECT_EQ(b.I3_kgm2, kTab[3][3]);
}

// Moment of inertia of link `slot` about a point at distance d from its
// centre of mass, from the params (parallel-axis theorem).
double inertia_about(const FiveBarParams& p, int slot, double d_m) {
  const double m[] = {0, p.m1_kg, p.m2_kg, p.m3_kg, p.m4_kg};
  const double i[] = {0, p.I1_kgm2, p.I2_kgm2, p.I3_kgm2, p.I4_kgm2};
  return i[slot] + m[slot] * d_m * d_m;
}

TEST(FiveBarTable2, JointAxisReadingPutsTheTablesInertiaAboutTheJoint) {
  Table2Reading r;
  r.inertia = InertiaReference::joint_axis;
  const FiveBarParams p = aslpd::sim::table2_params(r);
  const double rr[] = {0, p.r1_m, p.r2_m, p.r3_m, p.r4_m};
  for (int k = 1; k <= 4; ++k) {
    // About the joint r_i is measured from: the table's I exactly.
    EXPECT_NEAR(inertia_about(p, k, rr[k]), kTab[k][3], 1e-15) << "link " << k;
  }
  // The default reading has the table's I about the centre of mass instead.
  const FiveBarParams c = aslpd::sim::table2_params({});
  EXPECT_NEAR(inertia_about(c, 1, 0.0), kTab[1][3], 1e-15);
  EXPECT_NEAR(inertia_about(c, 1, c.r1_m), kTab[1][3] + kTab[1][0] * 0.04, 1e-15);
}

TEST(FiveBarTable2, LoopOrderReadingMeasuresChainTwoFromTheEndEffectorSide) {
  Table2Reading r;
  r.com_origin = ComOrigin::loop_order;
  const FiveBarParams p = aslpd::sim::table2_params(r);
  FiveBarPose pose;
  ASSERT_TRUE(aslpd::sim::FiveBarKinematics(p).inverse(Vec(0.6, 0.4), pose));
  const Vec o2(p.base2_x_m, p.base2_y_m);
  const Vec d = o2 + p.l4_m * Vec(std::cos(pose.q_rad(1)), std::sin(pose.q_rad(1)));
  const Vec u3(std::cos(pose.passive_rad(1)), std::sin(pose.passive_rad(1)));
  const Vec u4(std::cos(pose.q_rad(1)), std::sin(pose.q_rad(1)));
  const Vec com3 = d + p.r3_m * u3, com4 = o2 + p.r4_m * u4;
  EXPECT_NEAR((com3 - pose.x_m).norm(), kTab[3][2], 1e-12);  // 0.3 m from P
  EXPECT_NEAR((com4 - d).norm(), kTab[4][2], 1e-12);         // 0.2 m from D
  // Chain 1 unchanged (walked from O1 either way).
  EXPECT_EQ(p.r1_m, kTab[1][2]);
  EXPECT_EQ(p.r2_m, kTab[2][2]);
}

TEST(FiveBarTable2, CranksOneTwoNumberingAndChainTwoBaseMoveTheRows) {
  Table2Reading r;
  r.numbering = LinkNumbering::cranks_1_2;
  const FiveBarParams p = aslpd::sim::table2_params(r);
  // Chain 1: link 1 then link 3; chain 2: link 2 (on O2) then link 4.
  EXPECT_EQ(p.l1_m, kTab[1][1]);
  EXPECT_EQ(p.l2_m, kTab[3][1]);
  EXPECT_EQ(p.m2_kg, kTab[3][0]);
  EXPECT_EQ(p.l4_m, kTab[2][1]);
  EXPECT_EQ(p.I4_kgm2, kTab[2][3]);
  EXPECT_EQ(p.l3_m, kTab[4][1]);
  r = {};
  r.base = BasePlacement::chain2_at_origin;
  const FiveBarParams q = aslpd::sim::table2_params(r);
  EXPECT_EQ(q.base2_x_m, 0.0);
  EXPECT_EQ(q.base1_x_m, 0.6);
}

}  // namespace
