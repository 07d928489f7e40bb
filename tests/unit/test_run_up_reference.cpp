// RunUpReference: the paper's sinusoid with a run-up from rest and a run-out to rest.
// Expected values are worked out by hand from q_d = (sin 3t, cos 3t) and the polynomial
// q(u) = p0 + c4 u^4 + c5 u^5 + c6 u^6 fixed by the four join conditions (see the header):
// with T = 1 s, x4 = 5/2 VT - AT^2 + JT^3/8, x5 = -3 VT + 7/5 AT^2 - JT^3/5,
// x6 = VT - AT^2/2 + JT^3/12 and p0 = P - VT/2 + AT^2/10 - JT^3/120.
//   joint 1 (P, V, A, J) = (0, 3, 0, -27): x4 = 4.125, x5 = -3.6, x6 = 0.75, p0 = -1.275
//   joint 2 (P, V, A, J) = (1, 0, -9, 0):  x4 = 9, x5 = -12.6, x6 = 4.5,    p0 = 0.1
#include <gtest/gtest.h>

#include <cmath>

#include "aslpd/run_up_reference.hpp"

namespace aslpd {
namespace {

struct Paper {
  SinusoidReference sin;
  RunUpReference task;
  Paper(double up_s, double out_s) {
    SinusoidReference::make_paper_serial(sin);
    EXPECT_EQ(task.configure(sin, up_s, out_s), Code::kOk);
  }
};

TEST(RunUpReference, StartsAtRestAtTheHandDerivedPosition) {
  Paper p(1.0, 1.0);
  EXPECT_DOUBLE_EQ(p.task.duration_s(), 7.0);
  ReferenceSample s;
  JointVector j;
  p.task.sample(0.0, s);
  ASSERT_TRUE(p.task.sample_jerk(0.0, j));
  EXPECT_NEAR(s.q_rad(0), -1.275, 1e-12);
  EXPECT_NEAR(s.q_rad(1), 0.1, 1e-12);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(s.qdot_rad_s(i), 0.0);
    EXPECT_EQ(s.qddot_rad_s2(i), 0.0);
    EXPECT_EQ(j(i), 0.0);
  }
  JointVector q0;
  p.task.start_position(q0);
  EXPECT_NEAR(q0(0), -1.275, 1e-12);
  EXPECT_NEAR(q0(1), 0.1, 1e-12);
}

TEST(RunUpReference, MidRunUpMatchesTheHandDerivedPolynomial) {
  Paper p(1.0, 1.0);
  ReferenceSample s;
  p.task.sample(0.5, s);
  // joint 1: -1.275 + 4.125/16 - 3.6/32 + 0.75/64; v = 16.5/8 - 18/16 + 4.5/32
  EXPECT_NEAR(s.q_rad(0), -1.11796875, 1e-12);
  EXPECT_NEAR(s.qdot_rad_s(0), 1.078125, 1e-12);
  // joint 2: 0.1 + 9/16 - 12.6/32 + 4.5/64; v = 9 s^3 (1 - s)(4 - 3 s) = 9/8 * 1/2 * 5/2
  EXPECT_NEAR(s.q_rad(1), 0.3390625, 1e-12);
  EXPECT_NEAR(s.qdot_rad_s(1), 1.40625, 1e-12);
}

TEST(RunUpReference, JoinsTheSinusoidWithMatchingPositionVelocityAccelerationAndJerk) {
  Paper p(1.0, 1.0);
  ReferenceSample l, r;
  JointVector jl, jr;
  const double eps = 1e-9;
  p.task.sample(1.0 - eps, l);
  p.task.sample(1.0, r);
  ASSERT_TRUE(p.task.sample_jerk(1.0 - eps, jl));
  ASSERT_TRUE(p.task.sample_jerk(1.0, jr));
  // sin 3t, cos 3t at t = 0: q = (0, 1), q' = (3, 0), q'' = (0, -9), q''' = (-27, 0).
  const double q[2] = {0.0, 1.0}, v[2] = {3.0, 0.0}, a[2] = {0.0, -9.0}, jk[2] = {-27.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(l.q_rad(i), q[i], 1e-8) << i;
    EXPECT_NEAR(r.q_rad(i), q[i], 1e-12) << i;
    EXPECT_NEAR(l.qdot_rad_s(i), v[i], 1e-7) << i;
    EXPECT_NEAR(r.qdot_rad_s(i), v[i], 1e-12) << i;
    EXPECT_NEAR(l.qddot_rad_s2(i), a[i], 1e-6) << i;
    EXPECT_NEAR(r.qddot_rad_s2(i), a[i], 1e-12) << i;
    EXPECT_NEAR(jl(i), jk[i], 1e-6) << i;
    EXPECT_NEAR(jr(i), jk[i], 1e-12) << i;
  }
}

TEST(RunUpReference, RunOutLeavesTheSinusoidSmoothlyAndEndsAtRest) {
  Paper p(1.0, 1.0);
  ReferenceSample l, r, e;
  JointVector jl, jr, je;
  const double eps = 1e-9;
  p.task.sample(6.0, l);
  p.task.sample(6.0 + eps, r);
  ASSERT_TRUE(p.task.sample_jerk(6.0, jl));
  ASSERT_TRUE(p.task.sample_jerk(6.0 + eps, jr));
  const double s15 = std::sin(15.0), c15 = std::cos(15.0);
  const double q[2] = {s15, c15}, v[2] = {3 * c15, -3 * s15}, a[2] = {-9 * s15, -9 * c15},
               jk[2] = {-27 * c15, 27 * s15};
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(l.q_rad(i), q[i], 1e-12) << i;
    EXPECT_NEAR(r.q_rad(i), q[i], 1e-8) << i;
    EXPECT_NEAR(r.qdot_rad_s(i), v[i], 1e-7) << i;
    EXPECT_NEAR(r.qddot_rad_s2(i), a[i], 1e-6) << i;
    EXPECT_NEAR(jr(i), jk[i], 1e-6) << i;
    EXPECT_NEAR(jl(i), jk[i], 1e-12) << i;
  }
  // End (t = 7 s) at rest at p_end = P + VT/2 + AT^2/10 + JT^3/120 (time-reversed join):
  // joint 1: 0.1 sin 15 + 1.275 cos 15, joint 2: 0.1 cos 15 - 1.275 sin 15.
  p.task.sample(7.0, e);
  ASSERT_TRUE(p.task.sample_jerk(7.0, je));
  EXPECT_NEAR(e.q_rad(0), 0.1 * s15 + 1.275 * c15, 1e-12);
  EXPECT_NEAR(e.q_rad(1), 0.1 * c15 - 1.275 * s15, 1e-12);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(e.qdot_rad_s(i), 0.0, 1e-12);
    EXPECT_NEAR(e.qddot_rad_s2(i), 0.0, 1e-12);
    EXPECT_NEAR(je(i), 0.0, 1e-12);
  }
  // And beyond the end it stays there.
  p.task.sample(9.0, r);
  EXPECT_NEAR(r.q_rad(0), e.q_rad(0), 1e-12);
  EXPECT_EQ(r.qdot_rad_s(0), 0.0);
}

TEST(RunUpReference, DerivativesAreConsistentInsideTheSegments) {
  Paper p(1.0, 1.0);
  ReferenceSample m, pl;
  const double h = 1e-6;
  for (double t : {0.3, 0.8, 6.2, 6.7}) {
    p.task.sample(t - h, m);
    p.task.sample(t + h, pl);
    ReferenceSample s;
    p.task.sample(t, s);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR((pl.q_rad(i) - m.q_rad(i)) / (2 * h), s.qdot_rad_s(i), 1e-6) << t;
      EXPECT_NEAR((pl.qdot_rad_s(i) - m.qdot_rad_s(i)) / (2 * h), s.qddot_rad_s2(i), 1e-5) << t;
    }
  }
}

// A base that does not know its jerk: the joins fall back to a numerical third derivative.
class NoJerk final : public Reference {
 public:
  NoJerk() { SinusoidReference::make_paper_serial(inner_); }
  int joints() const override { return 2; }
  double duration_s() const override { return 5.0; }
  void sample(double t_s, ReferenceSample& out) const override { inner_.sample(t_s, out); }

 private:
  SinusoidReference inner_;
};

TEST(RunUpReference, BaseWithoutJerkStillJoinsWithJerkContinuity) {
  NoJerk base;
  RunUpReference task;
  ASSERT_EQ(task.configure(base, 1.0, 1.0), Code::kOk);
  JointVector j0, j1;
  ASSERT_TRUE(task.sample_jerk(1.0 - 1e-9, j0));
  EXPECT_NEAR(j0(0), -27.0, 1e-5);
  EXPECT_NEAR(j0(1), 0.0, 1e-5);
  JointVector q0;
  task.start_position(q0);
  EXPECT_NEAR(q0(0), -1.275, 1e-6);
  ASSERT_TRUE(task.sample_jerk(6.0 + 1e-9, j1));
  EXPECT_NEAR(j1(0), -27.0 * std::cos(15.0), 1e-5);
  EXPECT_NEAR(j1(1), 27.0 * std::sin(15.0), 1e-5);
}

TEST(RunUpReference, RefusesBadDurationsAndAnEmptyBase) {
  SinusoidReference sin;
  SinusoidReference::make_paper_serial(sin);
  RunUpReference task;
  EXPECT_EQ(task.configure(sin, -1.0, 1.0), Code::kConfigReference);
  EXPECT_EQ(task.joints(), 0);
  EXPECT_EQ(task.configure(sin, 1.0, std::nan("")), Code::kConfigReference);
  EXPECT_EQ(task.configure(sin, 1.0, HUGE_VAL), Code::kConfigReference);
  SinusoidReference empty;
  EXPECT_EQ(task.configure(empty, 1.0, 1.0), Code::kConfigReference);
  // No segments: the base itself.
  ASSERT_EQ(task.configure(sin, 0.0, 0.0), Code::kOk);
  ReferenceSample s;
  task.sample(0.0, s);
  EXPECT_DOUBLE_EQ(s.qdot_rad_s(0), 3.0);
}

}  // namespace
}  // namespace aslpd
