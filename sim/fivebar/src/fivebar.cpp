#include "aslpd/sim/fivebar.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

#include "aslpd/sim/rk4.hpp"

namespace aslpd::sim {

namespace {

using Vec = Eigen::Vector2d;
using Mat = Eigen::Matrix2d;
using Mat4 = Eigen::Matrix4d;
using Vec4 = Eigen::Vector4d;
using Mat42 = Eigen::Matrix<double, 4, 2>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Vec unit(double phi) { return {std::cos(phi), std::sin(phi)}; }
// d unit(phi) / d phi.
Vec unit_perp(double phi) { return {-std::sin(phi), std::cos(phi)}; }

// Condition number of the 2x2 matrix whose columns are two unit vectors at
// angles a and b: sqrt((1 + |cos|) / (1 - |cos|)) of the angle between them.
double unit_pair_condition(double a, double b) {
  Mat m;
  m.col(0) = unit(a);
  m.col(1) = unit(b);
  return condition_number(m);
}

// Everything the dynamics needs at one (pose, q'), in the four open-chain
// coordinates theta = (phi1, phi4, phi2, phi3).
struct OpenChain {
  Mat4 M;       // open-chain inertia (block diagonal by chain)
  Vec4 c;       // open-chain velocity-product terms
  Vec4 g;       // open-chain gravity
  Mat42 W;      // theta' = W q'
  Vec4 w0;      // theta'' = W q'' + w0 (closure curvature)
};

struct Angles {
  double p1, p4, p2, p3;
};

Angles angles_of(const FiveBarPose& pose) {
  return {pose.q_rad(0), pose.q_rad(1), pose.passive_rad(0), pose.passive_rad(1)};
}

Mat4 open_inertia(const FiveBarParams& p, const Angles& a) {
  Mat4 m = Mat4::Zero();
  // Chain 1: link 1 about O1, link 2 hinged at B (Spong form, absolute angles).
  m(0, 0) = p.I1_kgm2 + p.m1_kg * p.r1_m * p.r1_m + p.m2_kg * p.l1_m * p.l1_m;
  m(2, 2) = p.I2_kgm2 + p.m2_kg * p.r2_m * p.r2_m;
  m(0, 2) = m(2, 0) = p.m2_kg * p.l1_m * p.r2_m * std::cos(a.p1 - a.p2 - p.theta2_rad);
  // Chain 2: link 4 about O2, link 3 hinged at D.
  m(1, 1) = p.I4_kgm2 + p.m4_kg * p.r4_m * p.r4_m + p.m3_kg * p.l4_m * p.l4_m;
  m(3, 3) = p.I3_kgm2 + p.m3_kg * p.r3_m * p.r3_m;
  m(1, 3) = m(3, 1) = p.m3_kg * p.l4_m * p.r3_m * std::cos(a.p4 - a.p3 - p.theta3_rad);
  return m;
}

double gravity_of(const FiveBarParams& p) {
  return p.gravity == FiveBarGravity::in_plane ? p.gravity_m_s2 : 0.0;
}

OpenChain open_chain(const FiveBarKinematics& kin, const FiveBarPose& pose, const Vec& qdot) {
  const FiveBarParams& p = kin.params();
  const Angles a = angles_of(pose);
  OpenChain oc;
  oc.M = open_inertia(p, a);

  const Mat phi_p = kin.constraint_jacobian_passive(pose);
  const Mat phi_p_inv = phi_p.inverse();  // closed-form 2x2; singular only at type II
  const Mat s = -phi_p_inv * kin.constraint_jacobian_actuated(pose);
  oc.W.topRows<2>() = Mat::Identity();
  oc.W.bottomRows<2>() = s;

  const Vec pdot = s * qdot;
  const double w1 = qdot(0), w4 = qdot(1), w2 = pdot(0), w3 = pdot(1);

  // Velocity products of each open chain: k sin(delta) times squared rates,
  // delta = phi_prox - phi_dist - theta_dist (from d/dt dT/dq' - dT/dq).
  const double k1 = p.m2_kg * p.l1_m * p.r2_m * std::sin(a.p1 - a.p2 - p.theta2_rad);
  const double k2 = p.m3_kg * p.l4_m * p.r3_m * std::sin(a.p4 - a.p3 - p.theta3_rad);
  oc.c << k1 * w2 * w2, k2 * w3 * w3, -k1 * w1 * w1, -k2 * w4 * w4;

  const double g = gravity_of(p);
  oc.g << g * (p.m1_kg * p.r1_m * std::cos(a.p1 + p.theta1_rad) + p.m2_kg * p.l1_m * std::cos(a.p1)),
      g * (p.m4_kg * p.r4_m * std::cos(a.p4 + p.theta4_rad) + p.m3_kg * p.l4_m * std::cos(a.p4)),
      g * p.m2_kg * p.r2_m * std::cos(a.p2 + p.theta2_rad),
      g * p.m3_kg * p.r3_m * std::cos(a.p3 + p.theta3_rad);

  // Closure at acceleration level: Phi_theta theta'' + gamma = 0 with
  // gamma = d(Phi_theta)/dt theta' = -l1 u1 w1^2 - l2 u2 w2^2 + l4 u4 w4^2 + l3 u3 w3^2.
  const Vec gamma = -p.l1_m * unit(a.p1) * (w1 * w1) - p.l2_m * unit(a.p2) * (w2 * w2) +
                    p.l4_m * unit(a.p4) * (w4 * w4) + p.l3_m * unit(a.p3) * (w3 * w3);
  oc.w0.head<2>().setZero();
  oc.w0.tail<2>() = -phi_p_inv * gamma;
  return oc;
}

}  // namespace

FiveBarParams table2_params(const Table2Reading& reading) {
  // Table 2 as printed, index = link number of the table.
  struct Row {
    double m_kg, l_m, r_m, I_kgm2, theta_rad;
  };
  constexpr Row kTable2[5] = {{0.0, 0.0, 0.0, 0.0, 0.0},  // unused (1-based)
                              {1.0, 0.4, 0.2, 0.5, 0.0},
                              {1.25, 0.6, 0.3, 1.0, 0.0},
                              {1.5, 0.8, 0.3, 1.0, 0.0},
                              {1.0, 0.6, 0.2, 0.5, 0.0}};
  constexpr double kL5_m = 0.6;

  // Which table row sits where in the model: (chain 1 proximal, chain 1
  // distal, chain 2 distal, chain 2 proximal) = params slots 1, 2, 3, 4.
  int row_of_slot[5] = {0, 1, 2, 3, 4};
  if (reading.numbering == LinkNumbering::cranks_1_2) {
    row_of_slot[1] = 1;  // chain 1: link 1 on O1, link 3 on it
    row_of_slot[2] = 3;
    row_of_slot[3] = 4;  // chain 2: link 2 on O2, link 4 on it
    row_of_slot[4] = 2;
  }
  // Is the table's r of this slot measured from the slot's far end (the
  // joint away from its chain's base)? Walking O1 -> P -> O2 (loop_order)
  // meets chain 2's links from the P side: slots 3 and 4.
  const bool far_end[5] = {false, false, false, reading.com_origin == ComOrigin::loop_order,
                           reading.com_origin == ComOrigin::loop_order};

  double m[5], l[5], r[5], inertia[5], theta[5];
  for (int slot = 1; slot <= 4; ++slot) {
    const Row& row = kTable2[row_of_slot[slot]];
    m[slot] = row.m_kg;
    l[slot] = row.l_m;
    if (far_end[slot]) {
      // Centre of mass at r (cos theta, sin theta) from the far joint, x
      // pointing back along the link; seen from the near joint. (Table 2 has
      // theta = 0 throughout, so the side convention of theta is moot here.)
      const Eigen::Vector2d c(row.l_m - row.r_m * std::cos(row.theta_rad),
                              row.r_m * std::sin(row.theta_rad));
      r[slot] = c.norm();
      theta[slot] = std::atan2(c.y(), c.x());
    } else {
      r[slot] = row.r_m;
      theta[slot] = row.theta_rad;
    }
    // The model wants I about the centre of mass. Under the joint-axis
    // reading the table's I is about the joint the table's r is measured
    // from, so subtract m r_table^2 (parallel-axis theorem) once.
    inertia[slot] = reading.inertia == InertiaReference::joint_axis
                        ? row.I_kgm2 - row.m_kg * row.r_m * row.r_m
                        : row.I_kgm2;
  }
  FiveBarParams p{};
  p.m1_kg = m[1];
  p.m2_kg = m[2];
  p.m3_kg = m[3];
  p.m4_kg = m[4];
  p.l1_m = l[1];
  p.l2_m = l[2];
  p.l3_m = l[3];
  p.l4_m = l[4];
  p.l5_m = kL5_m;
  p.r1_m = r[1];
  p.r2_m = r[2];
  p.r3_m = r[3];
  p.r4_m = r[4];
  p.I1_kgm2 = inertia[1];
  p.I2_kgm2 = inertia[2];
  p.I3_kgm2 = inertia[3];
  p.I4_kgm2 = inertia[4];
  p.theta1_rad = theta[1];
  p.theta2_rad = theta[2];
  p.theta3_rad = theta[3];
  p.theta4_rad = theta[4];
  if (reading.base == BasePlacement::chain2_at_origin) {
    p.base1_x_m = kL5_m;
    p.base2_x_m = 0.0;
  } else {
    p.base1_x_m = 0.0;
    p.base2_x_m = kL5_m;
  }
  p.base1_y_m = 0.0;
  p.base2_y_m = 0.0;
  return p;
}

const char* to_string(FiveBarSingularity s) {
  switch (s) {
    case FiveBarSingularity::none:
      return "none";
    case FiveBarSingularity::serial_chain1:
      return "type I (serial), chain 1 stretched out or folded";
    case FiveBarSingularity::serial_chain2:
      return "type I (serial), chain 2 stretched out or folded";
    case FiveBarSingularity::parallel:
      return "type II (parallel), distal links in line";
    case FiveBarSingularity::unreachable:
      return "out of reach (inverse kinematics has no solution)";
  }
  return "?";
}

double condition_number(const Mat& m) {
  // Singular values of a 2x2: s1^2 + s2^2 = |m|_F^2, s1 s2 = |det m|,
  // so kappa = s1 / s2 = s1^2 / |det m|.
  const double fro2 = m.squaredNorm();
  const double det = std::abs(m.determinant());
  if (det <= std::numeric_limits<double>::min() * fro2 || det == 0.0) {
    return std::numeric_limits<double>::infinity();
  }
  const double disc = std::sqrt(std::max(0.0, fro2 * fro2 - 4.0 * det * det));
  const double s1sq = 0.5 * (fro2 + disc);
  return s1sq / det;
}

bool FiveBarKinematics::forward(const Vec& q_rad, FiveBarPose& out) const {
  const Vec o1(p_.base1_x_m, p_.base1_y_m);
  const Vec o2(p_.base2_x_m, p_.base2_y_m);
  const Vec b = o1 + p_.l1_m * unit(q_rad(0));
  const Vec d = o2 + p_.l4_m * unit(q_rad(1));
  const Vec bd = d - b;
  const double dist = bd.norm();
  // The two distal links must span |BD|: circle of radius l2 about B meets
  // circle of radius l3 about D.
  if (!(dist > 0.0) || dist > p_.l2_m + p_.l3_m || dist < std::abs(p_.l2_m - p_.l3_m)) {
    return false;
  }
  const double along = (p_.l2_m * p_.l2_m - p_.l3_m * p_.l3_m + dist * dist) / (2.0 * dist);
  const double h = std::sqrt(std::max(0.0, p_.l2_m * p_.l2_m - along * along));
  const Vec e = bd / dist;
  const Vec e_perp(-e(1), e(0));
  // cross(P - B, P - D) = assembly * h * |BD|, so sin(phi3 - phi2) has the
  // sign of `assembly`.
  const double side = p_.assembly >= 0 ? 1.0 : -1.0;
  const Vec x = b + along * e + side * h * e_perp;
  out.q_rad = q_rad;
  out.passive_rad << std::atan2(x(1) - b(1), x(0) - b(0)), std::atan2(x(1) - d(1), x(0) - d(0));
  out.x_m = x;
  return true;
}

bool FiveBarKinematics::inverse(const Vec& x_m, FiveBarPose& out) const {
  const Vec o[2] = {Vec(p_.base1_x_m, p_.base1_y_m), Vec(p_.base2_x_m, p_.base2_y_m)};
  const double lp[2] = {p_.l1_m, p_.l4_m};
  const double ld[2] = {p_.l2_m, p_.l3_m};
  const int elbow[2] = {p_.elbow1, p_.elbow2};
  double prox[2] = {0.0, 0.0};
  double dist_angle[2] = {0.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    const Vec r = x_m - o[i];
    const double dist = r.norm();
    if (!(dist > 0.0)) return false;
    const double c = (lp[i] * lp[i] + dist * dist - ld[i] * ld[i]) / (2.0 * lp[i] * dist);
    if (c > 1.0 || c < -1.0) return false;
    const double sign = elbow[i] >= 0 ? 1.0 : -1.0;
    prox[i] = std::atan2(r(1), r(0)) + sign * std::acos(c);
    const Vec knee = o[i] + lp[i] * unit(prox[i]);
    dist_angle[i] = std::atan2(x_m(1) - knee(1), x_m(0) - knee(0));
  }
  out.q_rad << prox[0], prox[1];
  out.passive_rad << dist_angle[0], dist_angle[1];
  out.x_m = x_m;
  return true;
}

Vec FiveBarKinematics::closure_residual(const Vec4& a) const {
  const Vec o1(p_.base1_x_m, p_.base1_y_m);
  const Vec o2(p_.base2_x_m, p_.base2_y_m);
  return (o1 + p_.l1_m * unit(a(0)) + p_.l2_m * unit(a(2))) -
         (o2 + p_.l4_m * unit(a(1)) + p_.l3_m * unit(a(3)));
}

Mat FiveBarKinematics::constraint_jacobian_actuated(const FiveBarPose& pose) const {
  Mat m;
  m.col(0) = p_.l1_m * unit_perp(pose.q_rad(0));
  m.col(1) = -p_.l4_m * unit_perp(pose.q_rad(1));
  return m;
}

Mat FiveBarKinematics::constraint_jacobian_passive(const FiveBarPose& pose) const {
  Mat m;
  m.col(0) = p_.l2_m * unit_perp(pose.passive_rad(0));
  m.col(1) = -p_.l3_m * unit_perp(pose.passive_rad(1));
  return m;
}

Mat FiveBarKinematics::passive_jacobian(const FiveBarPose& pose) const {
  return -constraint_jacobian_passive(pose).inverse() * constraint_jacobian_actuated(pose);
}

Mat FiveBarKinematics::parallel_jacobian(const FiveBarPose& pose) const {
  Mat a;
  a.row(0) = p_.l2_m * unit(pose.passive_rad(0)).transpose();
  a.row(1) = p_.l3_m * unit(pose.passive_rad(1)).transpose();
  return a;
}

Mat FiveBarKinematics::serial_jacobian(const FiveBarPose& pose) const {
  const double phi1 = pose.q_rad(0), phi4 = pose.q_rad(1);
  const double phi2 = pose.passive_rad(0), phi3 = pose.passive_rad(1);
  Mat b = Mat::Zero();
  b(0, 0) = p_.l1_m * p_.l2_m * std::sin(phi2 - phi1);
  b(1, 1) = p_.l4_m * p_.l3_m * std::sin(phi3 - phi4);
  return b;
}

Mat FiveBarKinematics::jacobian(const FiveBarPose& pose) const {
  // Through chain 1: x' = l1 u1perp phi1' + l2 u2perp phi2', phi2' = S_row0 q'.
  const Mat s = passive_jacobian(pose);
  Mat j;
  j.col(0) = p_.l1_m * unit_perp(pose.q_rad(0));
  j.col(1) = Vec::Zero();
  j += p_.l2_m * unit_perp(pose.passive_rad(0)) * s.row(0);
  return j;
}

Mat FiveBarKinematics::chain_jacobian(int chain, const FiveBarPose& pose) const {
  Mat j;
  if (chain == 1) {
    j.col(0) = p_.l1_m * unit_perp(pose.q_rad(0));
    j.col(1) = p_.l2_m * unit_perp(pose.passive_rad(0));
  } else {
    j.col(0) = p_.l4_m * unit_perp(pose.q_rad(1));
    j.col(1) = p_.l3_m * unit_perp(pose.passive_rad(1));
  }
  return j;
}

FiveBarConditioning FiveBarKinematics::conditioning(const FiveBarPose& pose) const {
  // Unit directions rather than the raw Jacobians: the numbers then measure
  // geometry alone (how far from in line), not the ratio of link lengths.
  FiveBarConditioning c;
  c.serial1 = unit_pair_condition(pose.q_rad(0), pose.passive_rad(0));
  c.serial2 = unit_pair_condition(pose.q_rad(1), pose.passive_rad(1));
  c.parallel = unit_pair_condition(pose.passive_rad(0), pose.passive_rad(1));
  return c;
}

FiveBarSingularity FiveBarKinematics::classify(const FiveBarConditioning& c, double bound,
                                               double& worst) {
  FiveBarSingularity kind = FiveBarSingularity::serial_chain1;
  worst = c.serial1;
  if (c.serial2 > worst) {
    worst = c.serial2;
    kind = FiveBarSingularity::serial_chain2;
  }
  if (c.parallel > worst) {
    worst = c.parallel;
    kind = FiveBarSingularity::parallel;
  }
  return worst > bound ? kind : FiveBarSingularity::none;
}

// ---- dynamics -------------------------------------------------------------

Mat FiveBarModel::inertia(const FiveBarPose& pose) const {
  const OpenChain oc = open_chain(kin_, pose, Vec::Zero());
  return oc.W.transpose() * oc.M * oc.W;
}

Vec FiveBarModel::velocity_product_Nm(const FiveBarPose& pose, const Vec& qdot) const {
  const OpenChain oc = open_chain(kin_, pose, qdot);
  return oc.W.transpose() * (oc.M * oc.w0 + oc.c);
}

Vec FiveBarModel::gravity_Nm(const FiveBarPose& pose) const {
  const OpenChain oc = open_chain(kin_, pose, Vec::Zero());
  return oc.W.transpose() * oc.g;
}

double FiveBarModel::potential_energy_J(const FiveBarPose& pose) const {
  const FiveBarParams& p = kin_.params();
  const Angles a = angles_of(pose);
  const double y1 = p.base1_y_m + p.r1_m * std::sin(a.p1 + p.theta1_rad);
  const double y2 = p.base1_y_m + p.l1_m * std::sin(a.p1) + p.r2_m * std::sin(a.p2 + p.theta2_rad);
  const double y4 = p.base2_y_m + p.r4_m * std::sin(a.p4 + p.theta4_rad);
  const double y3 = p.base2_y_m + p.l4_m * std::sin(a.p4) + p.r3_m * std::sin(a.p3 + p.theta3_rad);
  return gravity_of(p) * (p.m1_kg * y1 + p.m2_kg * y2 + p.m3_kg * y3 + p.m4_kg * y4);
}

Mat FiveBarModel::inertia(const Vec& q) const {
  FiveBarPose pose;
  if (!kin_.forward(q, pose)) return Mat::Constant(kNaN);
  return inertia(pose);
}

Vec FiveBarModel::velocity_product_Nm(const Vec& q, const Vec& qdot) const {
  FiveBarPose pose;
  if (!kin_.forward(q, pose)) return Vec::Constant(kNaN);
  return velocity_product_Nm(pose, qdot);
}

Vec FiveBarModel::gravity_Nm(const Vec& q) const {
  FiveBarPose pose;
  if (!kin_.forward(q, pose)) return Vec::Constant(kNaN);
  return gravity_Nm(pose);
}

double FiveBarModel::potential_energy_J(const Vec& q) const {
  FiveBarPose pose;
  if (!kin_.forward(q, pose)) return kNaN;
  return potential_energy_J(pose);
}

double FiveBarModel::kinetic_energy_J(const Vec& q, const Vec& qdot) const {
  return 0.5 * qdot.dot(inertia(q) * qdot);
}

Vec FiveBarModel::acceleration(double /*t_s*/, const Vec& q, const Vec& qdot,
                               const Vec& torque_Nm) const {
  FiveBarPose pose;
  if (!kin_.forward(q, pose)) return Vec::Constant(kNaN);
  // One pass over the open chain gives D, h and G together.
  const OpenChain oc = open_chain(kin_, pose, qdot);
  const Mat d = oc.W.transpose() * oc.M * oc.W;
  const Vec rhs = torque_Nm - oc.W.transpose() * (oc.M * oc.w0 + oc.c + oc.g);
  return d.inverse() * rhs;  // 2x2 SPD: closed-form inverse, no allocation
}

// ---- plant ----------------------------------------------------------------

FiveBarPlant::FiveBarPlant(const FiveBarParams& p, int substeps)
    : model_(p), substeps_(substeps < 1 ? 1 : substeps) {}

void FiveBarPlant::reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
                         double t_s) {
  q_ << q_rad[0], q_rad[1];
  qdot_ << qdot_rad_s[0], qdot_rad_s[1];
  t_s_ = t_s;
  FiveBarPose pose;
  healthy_ = model_.kinematics().forward(q_, pose);
}

void FiveBarPlant::step(std::span<const double> torque_Nm, double dt_s) {
  if (!healthy_) return;
  const Vec2 tau(torque_Nm[0], torque_Nm[1]);
  const double h = dt_s / substeps_;
  for (int i = 0; i < substeps_; ++i) {
    Vec2 q = q_;
    Vec2 qdot = qdot_;
    rk4_step(model_, t_s_, h, tau, q, qdot);
    if (!q.allFinite() || !qdot.allFinite()) {
      // The loop could not close somewhere inside the step: a type II
      // crossing. Keep the last good state and say so.
      healthy_ = false;
      return;
    }
    q_ = q;
    qdot_ = qdot;
    t_s_ += h;
  }
}

void FiveBarPlant::state(std::span<double> q_rad, std::span<double> qdot_rad_s) const {
  q_rad[0] = q_(0);
  q_rad[1] = q_(1);
  qdot_rad_s[0] = qdot_(0);
  qdot_rad_s[1] = qdot_(1);
}

}  // namespace aslpd::sim
