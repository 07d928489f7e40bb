#include "aslpd/sim/fivebar_path.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

namespace aslpd::sim {

namespace {

using Vec = Eigen::Vector2d;
using Mat = Eigen::Matrix2d;

// Rest-to-rest septic s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7 and
// its first three derivatives: zero velocity, acceleration and jerk at both ends.
struct Septic {
  double s, ds, d2s, d3s;
};
Septic rest_to_rest(double tau) {
  const double t2 = tau * tau, t3 = t2 * tau, t4 = t3 * tau, t5 = t4 * tau, t6 = t5 * tau,
               t7 = t6 * tau;
  return {35.0 * t4 - 84.0 * t5 + 70.0 * t6 - 20.0 * t7,
          140.0 * t3 - 420.0 * t4 + 420.0 * t5 - 140.0 * t6,
          420.0 * t2 - 1680.0 * t3 + 2100.0 * t4 - 840.0 * t5,
          840.0 * tau - 5040.0 * t2 + 8400.0 * t3 - 4200.0 * t4};
}

// Rest-to-rest quintic s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5: v = a = 0 at
// both ends, jerk 60 there. Degree 5 <= 7, so the septic Hermite segment given
// its value and first three derivatives at both ends reproduces it exactly.
Septic rest_to_rest_quintic(double tau) {
  const double t2 = tau * tau, t3 = t2 * tau, t4 = t3 * tau, t5 = t4 * tau;
  return {10.0 * t3 - 15.0 * t4 + 6.0 * t5, 30.0 * t2 - 60.0 * t3 + 30.0 * t4,
          60.0 * tau - 180.0 * t2 + 120.0 * t3, 60.0 - 360.0 * tau + 360.0 * t2};
}

Septic profile_at(PathProfile profile, double tau) {
  return profile == PathProfile::quintic ? rest_to_rest_quintic(tau) : rest_to_rest(tau);
}

double unwrap_near(double angle, double reference) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  return angle + two_pi * std::round((reference - angle) / two_pi);
}

// Chain rates from the end-effector motion: Jc phi' = x',
// Jc phi'' = x'' - Jc' phi' with Jc' phi' = -lp u_prox phi_prox'^2 - ld u_dist phi_dist'^2.
void chain_rates(const Mat& jc, double lp, double ld, double prox, double dist, const Vec& v,
                 const Vec& a, Vec& rate, Vec& accel) {
  const Mat jinv = jc.inverse();
  rate = jinv * v;
  const Vec bias = -lp * Vec(std::cos(prox), std::sin(prox)) * (rate(0) * rate(0)) -
                   ld * Vec(std::cos(dist), std::sin(dist)) * (rate(1) * rate(1));
  accel = jinv * (a - bias);
}

}  // namespace

bool SepticPath::configure(std::span<const PathKnot> knots) {
  segments_ = 0;
  t_.fill(0.0);
  const std::size_t n = knots.size();
  if (n < 2 || n > static_cast<std::size_t>(kMaxPathKnots)) return false;
  for (std::size_t i = 1; i < n; ++i) {
    if (!(knots[i].t_s > knots[i - 1].t_s)) return false;
  }
  // Conditions at tau = 1 on the coefficients of tau^4..tau^7, once the
  // tau^0..tau^3 ones are fixed by the start knot.
  Eigen::Matrix4d end_conditions;
  end_conditions << 1, 1, 1, 1, 4, 5, 6, 7, 12, 20, 30, 42, 24, 60, 120, 210;
  const Eigen::Matrix4d solve = end_conditions.inverse();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const PathKnot& k0 = knots[i];
    const PathKnot& k1 = knots[i + 1];
    const double h = k1.t_s - k0.t_s;
    Coeffs& c = c_[i];
    for (Eigen::Index d = 0; d < 2; ++d) {
      const double c0 = k0.x_m(d);
      const double c1 = h * k0.v_m_s(d);
      const double c2 = h * h * k0.a_m_s2(d) / 2.0;
      const double c3 = h * h * h * k0.j_m_s3(d) / 6.0;
      const Eigen::Vector4d r(k1.x_m(d) - (c0 + c1 + c2 + c3),
                              h * k1.v_m_s(d) - (c1 + 2.0 * c2 + 3.0 * c3),
                              h * h * k1.a_m_s2(d) - (2.0 * c2 + 6.0 * c3),
                              h * h * h * k1.j_m_s3(d) - 6.0 * c3);
      const Eigen::Vector4d high = solve * r;
      c(0, d) = c0;
      c(1, d) = c1;
      c(2, d) = c2;
      c(3, d) = c3;
      c.block<4, 1>(4, d) = high;
    }
    t_[i] = k0.t_s;
  }
  t_[n - 1] = knots[n - 1].t_s;
  segments_ = static_cast<int>(n - 1);
  return true;
}

void SepticPath::sample(double t_s, Vec& x_m, Vec& v_m_s, Vec& a_m_s2, Vec& j_m_s3) const {
  if (segments_ == 0) {
    x_m.setZero();
    v_m_s.setZero();
    a_m_s2.setZero();
    j_m_s3.setZero();
    return;
  }
  const bool before = t_s < start_s();
  const bool after = t_s > end_s();
  std::size_t seg = 0;
  const std::size_t last = static_cast<std::size_t>(segments_) - 1;
  while (seg < last && t_s > t_[seg + 1]) ++seg;
  const double h = t_[seg + 1] - t_[seg];
  double tau = (t_s - t_[seg]) / h;
  if (before) tau = 0.0;
  if (after) tau = 1.0;
  const Coeffs& c = c_[seg];
  // Horner on p and its first three tau-derivatives.
  Vec p = Vec::Zero(), d1 = Vec::Zero(), d2 = Vec::Zero(), d3 = Vec::Zero();
  for (Eigen::Index k = 7; k >= 0; --k) {
    const double kd = static_cast<double>(k);
    const Vec ck = c.row(k).transpose();
    p = p * tau + ck;
    if (k >= 1) d1 = d1 * tau + kd * ck;
    if (k >= 2) d2 = d2 * tau + kd * (kd - 1.0) * ck;
    if (k >= 3) d3 = d3 * tau + kd * (kd - 1.0) * (kd - 2.0) * ck;
  }
  x_m = p;
  if (before || after) {
    v_m_s.setZero();
    a_m_s2.setZero();
    j_m_s3.setZero();
    return;
  }
  v_m_s = d1 / h;
  a_m_s2 = d2 / (h * h);
  j_m_s3 = d3 / (h * h * h);
}

bool make_abc_path(const AbcTask& task, SepticPath& out) {
  if (!(task.segment_s > 0.0)) {
    out.configure({});
    return false;
  }
  std::array<PathKnot, 3> k{};
  k[0].t_s = 0.0;
  k[0].x_m = task.a_m;
  k[1].t_s = task.segment_s;
  k[1].x_m = task.b_m;
  k[2].t_s = 2.0 * task.segment_s;
  k[2].x_m = task.c_m;
  // Knot derivatives of one rest-to-rest motion over `span` in time h, read
  // off at tau (0, 0.5 or 1).
  const auto set = [&task](PathKnot& knot, const Vec& span, double h, double tau) {
    const Septic s = profile_at(task.profile, tau);
    knot.v_m_s = span * (s.ds / h);
    knot.a_m_s2 = span * (s.d2s / (h * h));
    knot.j_m_s3 = span * (s.d3s / (h * h * h));
  };
  if (task.via == ViaMode::pass_through) {
    // The single rest-to-rest motion A -> C over tf, read off at t_B; the
    // Hermite segments then reproduce it exactly (same 8 end conditions).
    const double tf = 2.0 * task.segment_s;
    const Vec span = task.c_m - task.a_m;
    if ((task.a_m + profile_at(task.profile, 0.5).s * span - task.b_m).norm() > 1e-6) {
      out.configure({});
      return false;
    }
    set(k[0], span, tf, 0.0);
    set(k[1], span, tf, 0.5);
    set(k[2], span, tf, 1.0);
  } else if (task.via == ViaMode::pass_at_mean_velocity) {
    // Segment quintic from rest at A to (v, a = 0) at B, in units of the
    // segment span d and time T, v = w d/T: p(tau) = c3 tau^3 + c4 tau^4 +
    // c5 tau^5 with c3 = 10 - 4w, c4 = 7w - 15, c5 = 6 - 3w (p(1) = 1,
    // p'(1) = w, p''(1) = 0), so jerk(0) = 60 - 24w, jerk(1) = 60 - 36w.
    // B -> C is the point reflection of A -> B about B run backwards, so the
    // velocity, acceleration (0) and jerk agree at B and C gets A's jerk;
    // needs B - A = C - B.
    const Vec d = task.b_m - task.a_m;
    if (task.profile != PathProfile::quintic || (d - (task.c_m - task.b_m)).norm() > 1e-6) {
      out.configure({});
      return false;
    }
    const double h = task.segment_s;
    constexpr double wb = 1.0;  // v_B = (C - A)/tf = 2d/(2T) = d/T
    k[0].j_m_s3 = d * ((60.0 - 24.0 * wb) / (h * h * h));
    k[1].v_m_s = d * (wb / h);
    k[1].j_m_s3 = d * ((60.0 - 36.0 * wb) / (h * h * h));
    k[2].j_m_s3 = k[0].j_m_s3;
  } else {
    // Each segment its own rest-to-rest motion. With the septic every knot
    // derivative is zero; with the quintic the end jerks of both segments
    // are 60 (segment span)/T^3 and agree at B only if B - A = C - B, which
    // the paper's points satisfy (otherwise the jerk steps at B).
    set(k[0], task.b_m - task.a_m, task.segment_s, 0.0);
    set(k[1], task.b_m - task.a_m, task.segment_s, 1.0);
    set(k[2], task.c_m - task.b_m, task.segment_s, 1.0);
    if (task.profile == PathProfile::quintic &&
        ((task.b_m - task.a_m) - (task.c_m - task.b_m)).norm() > 1e-6) {
      // A jerk step at B would break A1; refuse rather than hand out a C2 path.
      out.configure({});
      return false;
    }
  }
  return out.configure(k);
}

FiveBarTrajectory::FiveBarTrajectory(const FiveBarParams& params, const SepticPath& path)
    : kin_(params), path_(path) {
  Vec x, v, a, j;
  path_.sample(path_.start_s(), x, v, a, j);
  FiveBarPose pose;
  if (kin_.inverse(x, pose)) {
    q_start_ = pose.q_rad;
    passive_start_ = pose.passive_rad;
  }
}

bool FiveBarTrajectory::sample(double t_s, FiveBarPose& pose, Vec& qdot_rad_s,
                               Vec& qddot_rad_s2) const {
  Vec x, v, a, j;
  path_.sample(path_.start_s() + t_s, x, v, a, j);
  FiveBarPose p;
  if (!kin_.inverse(x, p)) return false;
  p.q_rad << unwrap_near(p.q_rad(0), q_start_(0)), unwrap_near(p.q_rad(1), q_start_(1));
  p.passive_rad << unwrap_near(p.passive_rad(0), passive_start_(0)),
      unwrap_near(p.passive_rad(1), passive_start_(1));
  const FiveBarParams& prm = kin_.params();
  Vec r1, a1, r2, a2;
  chain_rates(kin_.chain_jacobian(1, p), prm.l1_m, prm.l2_m, p.q_rad(0), p.passive_rad(0), v, a,
              r1, a1);
  chain_rates(kin_.chain_jacobian(2, p), prm.l4_m, prm.l3_m, p.q_rad(1), p.passive_rad(1), v, a,
              r2, a2);
  pose = p;
  qdot_rad_s << r1(0), r2(0);
  qddot_rad_s2 << a1(0), a2(0);
  return true;
}

bool FiveBarTrajectory::sample(double t_s, Vec& q_rad, Vec& qdot_rad_s, Vec& qddot_rad_s2) const {
  FiveBarPose pose;
  if (!sample(t_s, pose, qdot_rad_s, qddot_rad_s2)) return false;
  q_rad = pose.q_rad;
  return true;
}

std::optional<TrajectoryRefusal> FiveBarTrajectory::check_trajectory(double bound,
                                                                     double step_s) const {
  const double tf = duration_s();
  const double step = step_s > 0.0 ? step_s : 1e-4;
  const long n = static_cast<long>(std::ceil(tf / step));
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(tf, static_cast<double>(i) * step);
    FiveBarPose pose;
    Vec qd, qdd;
    if (!sample(t, pose, qd, qdd)) {
      TrajectoryRefusal r;
      r.t_s = t;
      r.kind = FiveBarSingularity::unreachable;
      r.condition = std::numeric_limits<double>::infinity();
      Vec v, a, j;
      path_.sample(path_.start_s() + t, r.x_m, v, a, j);
      return r;
    }
    double worst = 0.0;
    const FiveBarSingularity kind = FiveBarKinematics::classify(kin_.conditioning(pose), bound, worst);
    if (kind != FiveBarSingularity::none) {
      TrajectoryRefusal r;
      r.t_s = t;
      r.kind = kind;
      r.condition = worst;
      r.x_m = pose.x_m;
      r.pose = pose;
      return r;
    }
  }
  return std::nullopt;
}

FiveBarConditioning FiveBarTrajectory::worst_conditioning(double step_s) const {
  const double tf = duration_s();
  const double step = step_s > 0.0 ? step_s : 1e-4;
  const long n = static_cast<long>(std::ceil(tf / step));
  FiveBarConditioning w{0.0, 0.0, 0.0};
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(tf, static_cast<double>(i) * step);
    FiveBarPose pose;
    Vec qd, qdd;
    if (!sample(t, pose, qd, qdd)) {
      const double inf = std::numeric_limits<double>::infinity();
      return {inf, inf, inf};
    }
    const FiveBarConditioning c = kin_.conditioning(pose);
    w.serial1 = std::max(w.serial1, c.serial1);
    w.serial2 = std::max(w.serial2, c.serial2);
    w.parallel = std::max(w.parallel, c.parallel);
  }
  return w;
}

}  // namespace aslpd::sim
