// The A -> B -> C path and its joint references: points, boundary conditions,
// C3 continuity (Cartesian and joint), derivatives against finite
// differences, and the configure-time singularity refusal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "aslpd/sim/fivebar.hpp"
#include "aslpd/sim/fivebar_path.hpp"

namespace {

using aslpd::sim::AbcTask;
using aslpd::sim::FiveBarParams;
using aslpd::sim::FiveBarPose;
using aslpd::sim::FiveBarSingularity;
using aslpd::sim::FiveBarTrajectory;
using aslpd::sim::PathKnot;
using aslpd::sim::PathProfile;
using aslpd::sim::SepticPath;
using aslpd::sim::ViaMode;
using Vec = Eigen::Vector2d;

const Vec kA(0.7, 0.3), kB(0.6, 0.4), kC(0.5, 0.5);

SepticPath abc(ViaMode via, PathProfile profile) {
  AbcTask task;
  task.via = via;
  task.profile = profile;
  SepticPath path;
  EXPECT_TRUE(aslpd::sim::make_abc_path(task, path));
  return path;
}

// Every path make_abc_path builds for the paper's points, for the checks that
// hold for all of them (C3, derivatives, joint references, conditioning).
struct Variant {
  ViaMode via;
  PathProfile profile;
  const char* name;
};
constexpr Variant kVariants[] = {
    {ViaMode::stop_at_b, PathProfile::quintic, "quintic, stop at B (kept)"},
    {ViaMode::pass_through, PathProfile::quintic, "quintic, pass through B"},
    {ViaMode::pass_at_mean_velocity, PathProfile::quintic, "quintic, B at mean velocity"},
    {ViaMode::pass_through, PathProfile::septic, "septic, pass through B"},
    {ViaMode::stop_at_b, PathProfile::septic, "septic, stop at B"},
};

struct State {
  Vec x, v, a, j;
};
State at(const SepticPath& p, double t) {
  State s;
  p.sample(t, s.x, s.v, s.a, s.j);
  return s;
}

TEST(AbcPath, DefaultIsTheKeptReadingQuinticAtRestAtB) {
  const AbcTask task;
  EXPECT_EQ(task.via, ViaMode::stop_at_b);
  EXPECT_EQ(task.profile, PathProfile::quintic);
}

TEST(AbcPath, PassesThroughThePointsWithTheStatedBoundaryConditions) {
  const SepticPath pass = abc(ViaMode::pass_through, PathProfile::septic);
  const SepticPath stop = abc(ViaMode::stop_at_b, PathProfile::septic);
  for (const SepticPath* p : {&pass, &stop}) {
    EXPECT_DOUBLE_EQ(p->start_s(), 0.0);
    EXPECT_DOUBLE_EQ(p->end_s(), 0.5);
    const State a = at(*p, 0.0), b = at(*p, 0.25), c = at(*p, 0.5);
    EXPECT_LT((a.x - kA).norm(), 1e-14);
    EXPECT_LT((b.x - kB).norm(), 1e-14);
    EXPECT_LT((c.x - kC).norm(), 1e-14);
    for (const State* s : {&a, &c}) {  // rest at A and C, jerk included
      EXPECT_LT(s->v.norm(), 1e-12);
      EXPECT_LT(s->a.norm(), 1e-10);
      EXPECT_LT(s->j.norm(), 1e-8);
    }
  }
  // Pass-through: B at 35/16 |AC| / tf along A->C, no acceleration.
  const State b = at(pass, 0.25);
  EXPECT_LT((b.v - Vec(-0.875, 0.875)).norm(), 1e-12);
  EXPECT_LT(b.a.norm(), 1e-9);
  // Stop at B: at rest there.
  const State bs = at(stop, 0.25);
  EXPECT_LT(bs.v.norm(), 1e-12);
  EXPECT_LT(bs.a.norm(), 1e-9);
  EXPECT_LT(bs.j.norm(), 1e-7);
}

TEST(AbcPath, PassThroughIsTheSingleRestToRestSepticFromAToC) {
  // The septic alternative: x(t) = A + (C - A) s(t / tf),
  // s = 35 u^4 - 84 u^5 + 70 u^6 - 20 u^7, evaluated here on its own.
  const SepticPath p = abc(ViaMode::pass_through, PathProfile::septic);
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.0025 * i, u = t / 0.5;
    const double s = u * u * u * u * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u * u * u);
    const double ds = 140.0 * u * u * u * (1.0 - u) * (1.0 - u) * (1.0 - u) / 0.5;
    const double d3s = (840.0 * u - 5040.0 * u * u + 8400.0 * u * u * u - 4200.0 * u * u * u * u) /
                       (0.5 * 0.5 * 0.5);
    const State st = at(p, t);
    EXPECT_LT((st.x - (kA + s * (kC - kA))).norm(), 1e-14) << t;
    EXPECT_LT((st.v - ds * (kC - kA)).norm(), 1e-12) << t;
    EXPECT_LT((st.j - d3s * (kC - kA)).norm(), 1e-8 * std::max(1.0, st.j.norm())) << t;
  }
}

TEST(AbcPath, StaysOnTheLineAndHoldsOutsideTheTask) {
  for (const Variant& var : kVariants) {
    const SepticPath p = abc(var.via, var.profile);
    for (int i = 0; i <= 100; ++i) {
      const State s = at(p, 0.005 * i);
      EXPECT_NEAR(s.x.sum(), 1.0, 1e-13) << var.name;  // x + y = 1 (to rounding of the Hermite solve)
    }
    const State before = at(p, -0.1), after = at(p, 0.7);
    EXPECT_LT((before.x - kA).norm(), 1e-14) << var.name;
    EXPECT_LT((after.x - kC).norm(), 1e-14) << var.name;
    EXPECT_EQ(after.v.norm(), 0.0) << var.name;
  }
}

// The rest-to-rest quintic 10u^3 - 15u^4 + 6u^5 and its derivatives, written
// out here on its own (not the library's).
struct Q5 {
  double s, ds, d2s, d3s;
};
Q5 quintic(double u) {
  return {u * u * u * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) * (1.0 - u),
          60.0 * u * (1.0 - u) * (1.0 - 2.0 * u), 60.0 - 360.0 * u + 360.0 * u * u};
}

TEST(AbcPath, KeptPathIsOneRestToRestQuinticPerSegment) {
  // Section 4.2: positions, velocities and accelerations met at A, B and C
  // (rest at each), 0.25 s between points: x = P0 + (P1 - P0) s(tau) per
  // segment. Checked at 101 points per segment, position to jerk.
  const SepticPath p = abc(ViaMode::stop_at_b, PathProfile::quintic);
  const double T = 0.25;
  for (int seg = 0; seg < 2; ++seg) {
    const Vec p0 = seg == 0 ? kA : kB, p1 = seg == 0 ? kB : kC;
    for (int i = 0; i <= 100; ++i) {
      const double u = 0.01 * i, t = seg * T + u * T;
      const Q5 q = quintic(u);
      const State st = at(p, t);
      EXPECT_LT((st.x - (p0 + q.s * (p1 - p0))).norm(), 1e-13) << t;
      EXPECT_LT((st.v - (q.ds / T) * (p1 - p0)).norm(), 1e-12) << t;
      EXPECT_LT((st.a - (q.d2s / (T * T)) * (p1 - p0)).norm(), 1e-10) << t;
      EXPECT_LT((st.j - (q.d3s / (T * T * T)) * (p1 - p0)).norm(), 1e-8) << t;
    }
  }
  // At rest at all three points; the jerk 60 (B - A)/T^3 on both sides of B.
  for (double t : {0.0, 0.25, 0.5}) {
    const State st = at(p, t);
    EXPECT_LT(st.v.norm(), 1e-12) << t;
    EXPECT_LT(st.a.norm(), 1e-10) << t;
  }
  const Vec jerk_b = 60.0 / (T * T * T) * (kB - kA);
  EXPECT_LT((at(p, 0.25 - 1e-12).j - jerk_b).norm(), 1e-6);
  EXPECT_LT((at(p, 0.25 + 1e-12).j - jerk_b).norm(), 1e-6);
}

TEST(AbcPath, QuinticPassThroughIsTheSingleQuinticFromAToC) {
  const SepticPath p = abc(ViaMode::pass_through, PathProfile::quintic);
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.0025 * i;
    const Q5 q = quintic(t / 0.5);
    const State st = at(p, t);
    EXPECT_LT((st.x - (kA + q.s * (kC - kA))).norm(), 1e-13) << t;
    EXPECT_LT((st.v - (q.ds / 0.5) * (kC - kA)).norm(), 1e-12) << t;
    EXPECT_LT((st.j - (q.d3s / 0.125) * (kC - kA)).norm(), 1e-8) << t;
  }
  // B passed at 1.875 |AC| / tf.
  EXPECT_LT((at(p, 0.25).v - 1.875 / 0.5 * (kC - kA)).norm(), 1e-12);
}

TEST(AbcPath, MeanVelocityViaPassesBAtTheMeanVelocityWithNoAcceleration) {
  const SepticPath p = abc(ViaMode::pass_at_mean_velocity, PathProfile::quintic);
  const State b = at(p, 0.25);
  EXPECT_LT((b.x - kB).norm(), 1e-13);
  EXPECT_LT((b.v - (kC - kA) / 0.5).norm(), 1e-12);
  EXPECT_LT(b.a.norm(), 1e-9);
  for (double t : {0.0, 0.5}) {
    const State st = at(p, t);
    EXPECT_LT(st.v.norm() + st.a.norm(), 1e-10) << t;
  }
  // A -> B is the quintic with p(1) = 1, p'(1) = 1, p''(1) = 0 in units of
  // (B - A) and T = 0.25 s: p = 6 tau^3 - 8 tau^4 + 3 tau^5 (solved by hand);
  // B -> C its point reflection about B, run backwards.
  const double T = 0.25;
  for (int i = 0; i <= 100; ++i) {
    const double u = 0.01 * i;
    const double s1 = u * u * u * (6.0 - 8.0 * u + 3.0 * u * u);
    const double j1 = (36.0 - 192.0 * u + 180.0 * u * u) / (T * T * T);
    const State l = at(p, u * T), r = at(p, 2.0 * T - u * T);
    EXPECT_LT((l.x - (kA + s1 * (kB - kA))).norm(), 1e-13) << u;
    EXPECT_LT((l.j - j1 * (kB - kA)).norm(), 1e-8 * std::max(1.0, l.j.norm())) << u;
    EXPECT_LT((r.x - (kC - s1 * (kB - kA))).norm(), 1e-13) << u;
  }
  // Only defined for the quintic.
  AbcTask task;
  task.via = ViaMode::pass_at_mean_velocity;
  task.profile = PathProfile::septic;
  SepticPath q;
  EXPECT_FALSE(aslpd::sim::make_abc_path(task, q));
}

TEST(AbcPath, RefusesBOffTheMidpointWhereTheJerkWouldStepOrBBeMissed) {
  AbcTask task;
  task.b_m = Vec(0.62, 0.4);
  SepticPath p;
  for (PathProfile profile : {PathProfile::septic, PathProfile::quintic}) {
    task.profile = profile;
    task.via = ViaMode::pass_through;  // B would not be on the A -> C motion at t_B
    EXPECT_FALSE(aslpd::sim::make_abc_path(task, p));
    EXPECT_TRUE(p.empty());
  }
  // Quintic segments end with jerk 60 (span)/T^3: unequal spans would make
  // the jerk step at B (C2, not A1's C3), so those are refused too.
  task.profile = PathProfile::quintic;
  task.via = ViaMode::stop_at_b;
  EXPECT_FALSE(aslpd::sim::make_abc_path(task, p));
  task.via = ViaMode::pass_at_mean_velocity;
  EXPECT_FALSE(aslpd::sim::make_abc_path(task, p));
  // The septic at rest at B has zero jerk there whatever the spans.
  task.profile = PathProfile::septic;
  task.via = ViaMode::stop_at_b;
  EXPECT_TRUE(aslpd::sim::make_abc_path(task, p));
}

TEST(AbcPath, DerivativesMatchFiniteDifferencesAndJerkIsContinuous) {
  for (const Variant& var : kVariants) {
    SCOPED_TRACE(var.name);
    const SepticPath p = abc(var.via, var.profile);
    // Step 1e-5 s: central-difference truncation ~ h^2 |x^(5)| / 6 stays
    // below the tolerances; smaller steps lose to rounding on the jerk.
    const double h = 1e-5;
    for (int i = 1; i < 100; ++i) {
      // Not across the knot B: the snap may jump there (stop_at_b is C3,
      // not C4), which a central difference of a sees as O(h) error.
      if (i == 50) continue;
      const double t = 0.005 * i;
      const State m = at(p, t - h), c = at(p, t), pl = at(p, t + h);
      EXPECT_LT(((pl.x - m.x) / (2 * h) - c.v).norm(), 1e-7);
      EXPECT_LT(((pl.v - m.v) / (2 * h) - c.a).norm(), 1e-5);
      EXPECT_LT(((pl.a - m.a) / (2 * h) - c.j).norm(), 1e-3 * std::max(1.0, c.j.norm()));
    }
    // C3 at the knot B: one-sided limits of x..j agree, and the jerk the
    // acceleration differences show on either side agrees too.
    const double e = 1e-9;
    const State l = at(p, 0.25 - e), r = at(p, 0.25 + e);
    EXPECT_LT((l.x - r.x).norm(), 1e-8);
    EXPECT_LT((l.v - r.v).norm(), 1e-7);
    EXPECT_LT((l.a - r.a).norm(), 1e-5);
    EXPECT_LT((l.j - r.j).norm(), 1e-3);
    const double d = 1e-4;
    const Vec jerk_left = (at(p, 0.25).a - at(p, 0.25 - d).a) / d;
    const Vec jerk_right = (at(p, 0.25 + d).a - at(p, 0.25).a) / d;
    const double snap_scale = 2e4;  // |snap| here is O(1e4) m/s^4
    EXPECT_LT((jerk_left - jerk_right).norm(), 2.0 * snap_scale * d);
  }
}

TEST(AbcPath, HermiteSegmentsBreakC3IfAKnotJerkIsWrong) {
  // Guard for the test above: a path whose middle knot carries different
  // jerks on each side cannot be built, so build two and splice them to show
  // the continuity check would notice a jump.
  PathKnot k[3];
  k[0].t_s = 0.0;
  k[0].x_m = kA;
  k[1].t_s = 0.25;
  k[1].x_m = kB;
  k[1].j_m_s3 = Vec(5.0, 0.0);
  k[2].t_s = 0.5;
  k[2].x_m = kC;
  SepticPath left, right;
  ASSERT_TRUE(left.configure(std::span<const PathKnot>(k, 2)));
  k[1].j_m_s3 = Vec(-5.0, 0.0);
  ASSERT_TRUE(right.configure(std::span<const PathKnot>(k + 1, 2)));
  EXPECT_GT((at(left, 0.25).j - at(right, 0.25).j).norm(), 9.0);
}

TEST(FiveBarReference, JointReferencesAreConsistentWithThePath) {
  const FiveBarParams prm;
  for (const Variant& var : kVariants) {
    SCOPED_TRACE(var.name);
    const SepticPath p = abc(var.via, var.profile);
    const FiveBarTrajectory traj(prm, p);
    EXPECT_DOUBLE_EQ(traj.duration_s(), 0.5);
    const double h = 1e-6;
    double worst_v = 0.0, worst_a = 0.0;
    for (int i = 1; i < 100; ++i) {
      const double t = 0.005 * i;
      FiveBarPose pose;
      Vec qd, qdd;
      ASSERT_TRUE(traj.sample(t, pose, qd, qdd));
      const State s = at(p, t);
      // FK of the joint reference is the path, and J q' is the path velocity.
      FiveBarPose fk;
      ASSERT_TRUE(traj.kinematics().forward(pose.q_rad, fk));
      EXPECT_LT((fk.x_m - s.x).norm(), 1e-12);
      EXPECT_LT((traj.kinematics().jacobian(pose) * qd - s.v).norm(), 1e-12);
      // Velocities and accelerations against differences of the reference.
      Vec qm, qp, qdm, qdp, tmp;
      ASSERT_TRUE(traj.sample(t - h, qm, qdm, tmp));
      ASSERT_TRUE(traj.sample(t + h, qp, qdp, tmp));
      worst_v = std::max(worst_v, ((qp - qm) / (2 * h) - qd).norm());
      worst_a = std::max(worst_a, ((qdp - qdm) / (2 * h) - qdd).norm());
    }
    EXPECT_LT(worst_v, 1e-6);
    EXPECT_LT(worst_a, 1e-4);
    std::printf("[five-bar] joint reference (%s): |q' - FD| %.1e rad/s, |q'' - FD| %.1e rad/s^2\n",
                var.name, worst_v, worst_a);
    // Rest at both ends in joint space too.
    Vec q, qd, qdd;
    ASSERT_TRUE(traj.sample(0.0, q, qd, qdd));
    EXPECT_LT(qd.norm() + qdd.norm(), 1e-9);
    ASSERT_TRUE(traj.sample(0.5, q, qd, qdd));
    EXPECT_LT(qd.norm() + qdd.norm(), 1e-9);
  }
}

TEST(FiveBarReference, JointJerkIsContinuousAtB) {
  const FiveBarParams prm;
  for (const Variant& var : kVariants) {
    SCOPED_TRACE(var.name);
    const FiveBarTrajectory traj(prm, abc(var.via, var.profile));
    Vec q, qdd_l, qdd_0, qdd_r, qd;
    const double d = 1e-4;
    ASSERT_TRUE(traj.sample(0.25 - d, q, qd, qdd_l));
    ASSERT_TRUE(traj.sample(0.25, q, qd, qdd_0));
    ASSERT_TRUE(traj.sample(0.25 + d, q, qd, qdd_r));
    const Vec jerk_left = (qdd_0 - qdd_l) / d, jerk_right = (qdd_r - qdd_0) / d;
    // Jerk itself is O(1e3) rad/s^3 here; a jump would show at that scale, a
    // smooth curve differs by ~ snap * d = O(1e5) * 1e-4.
    EXPECT_LT((jerk_left - jerk_right).norm(), 30.0)
        << "left " << jerk_left.transpose() << " right " << jerk_right.transpose();
    std::printf("[five-bar] joint jerk at B (%s): left (%.1f, %.1f) right (%.1f, %.1f) rad/s^3\n",
                var.name, jerk_left(0), jerk_left(1),
                jerk_right(0), jerk_right(1));
  }
}

TEST(FiveBarReference, AbcPathIsAcceptedWellClearOfSingularities) {
  const FiveBarParams prm;
  for (const Variant& var : kVariants) {
    SCOPED_TRACE(var.name);
    const FiveBarTrajectory traj(prm, abc(var.via, var.profile));
    EXPECT_FALSE(traj.check_trajectory(20.0).has_value());
    const auto w = traj.worst_conditioning();
    std::printf("[five-bar] A-B-C worst condition: serial chain 1 %.2f, chain 2 %.2f, parallel %.2f\n",
                w.serial1, w.serial2, w.parallel);
    EXPECT_LT(w.serial1, 2.0);
    EXPECT_LT(w.serial2, 6.0);
    EXPECT_LT(w.parallel, 3.0);
    // A bound tighter than the path's worst is refused at A, where chain 2
    // is most folded (|O2 A| = 0.316 m against a fold limit of 0.2 m).
    const auto r = traj.check_trajectory(5.0);
    ASSERT_TRUE(r.has_value());
    EXPECT_EQ(r->kind, FiveBarSingularity::serial_chain2);
    EXPECT_DOUBLE_EQ(r->t_s, 0.0);
    EXPECT_GT(r->condition, 5.0);
    EXPECT_LT((r->x_m - kA).norm(), 1e-12);
  }
}

// A rest-to-rest path from A to `to` over 0.5 s.
FiveBarTrajectory line_to(const Vec& to) {
  PathKnot k[2];
  k[0].t_s = 0.0;
  k[0].x_m = kA;
  k[1].t_s = 0.5;
  k[1].x_m = to;
  SepticPath p;
  EXPECT_TRUE(p.configure(k));
  return FiveBarTrajectory(FiveBarParams{}, p);
}

TEST(FiveBarReference, RefusesAPathDrivenNearATypeOneSingularity) {
  // Toward |O1 P| = 0.99999 m: chain 1 (0.4 + 0.6 m) almost stretched out.
  const Vec end = 0.99999 * Vec(0.4, 0.9165).normalized();
  const auto r = line_to(end).check_trajectory(20.0);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->kind, FiveBarSingularity::serial_chain1);
  EXPECT_GT(r->t_s, 0.0);
  EXPECT_GT(r->condition, 20.0);
  EXPECT_NEAR(r->pose.q_rad(0), r->pose.passive_rad(0), 0.2);  // links 1 and 2 nearly in line
  std::printf("[five-bar] type I refusal: t %.4f s, x (%.4f, %.4f), q (%.4f, %.4f), kappa %.1f\n",
              r->t_s, r->x_m(0), r->x_m(1), r->pose.q_rad(0), r->pose.q_rad(1), r->condition);
}

TEST(FiveBarReference, RefusesAPathDrivenNearATypeTwoSingularity) {
  // Toward (0.42, 0.27), where the distal links 2 and 3 line up in this mode.
  const auto r = line_to(Vec(0.42, 0.27)).check_trajectory(20.0);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->kind, FiveBarSingularity::parallel);
  EXPECT_GT(r->t_s, 0.0);
  std::printf("[five-bar] type II refusal: t %.4f s, x (%.4f, %.4f), q (%.4f, %.4f), kappa %.1f\n",
              r->t_s, r->x_m(0), r->x_m(1), r->pose.q_rad(0), r->pose.q_rad(1), r->condition);
  // And the model's inertia blows up there: the reason type II is refused.
  const aslpd::sim::FiveBarModel model;
  EXPECT_GT(model.inertia(r->pose).norm(), 10.0 * model.inertia(Vec(1.3022, -0.8160)).norm());
}

TEST(FiveBarReference, RefusesAnUnreachablePath) {
  const auto r = line_to(Vec(1.5, 1.5)).check_trajectory(1e9);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->kind, FiveBarSingularity::unreachable);
  EXPECT_TRUE(std::isinf(r->condition));
}

}  // namespace
