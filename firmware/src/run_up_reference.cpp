#include "aslpd/run_up_reference.hpp"

#include <cmath>

namespace aslpd {

namespace {
bool finite_non_negative(double v) {
  return v >= 0.0 && std::isfinite(v);
}
}  // namespace

// With a = V T, b = A T^2, c = J T^3 (all in position units) the join conditions at u = T
// are 4 x4 + 5 x5 + 6 x6 = a, 12 x4 + 20 x5 + 30 x6 = b, 24 x4 + 60 x5 + 120 x6 = c for
// x_k = c_k T^k; the inverse of that matrix is written out below.
RunUpReference::Poly RunUpReference::join(double p, double v, double a, double j, double T) {
  Poly out{{p, 0.0, 0.0, 0.0}};
  if (!(T > 0.0)) return out;
  const double A = v * T, B = a * T * T, C = j * T * T * T;
  const double x4 = 2.5 * A - B + C / 8.0;
  const double x5 = -3.0 * A + 1.4 * B - C / 5.0;
  const double x6 = A - 0.5 * B + C / 12.0;
  const double T2 = T * T, T4 = T2 * T2;
  out.c[0] = p - (x4 + x5 + x6);
  out.c[1] = x4 / T4;
  out.c[2] = x5 / (T4 * T);
  out.c[3] = x6 / (T4 * T2);
  return out;
}

void RunUpReference::eval(const Poly& p, double u, double& q, double& v, double& a, double& jerk) {
  const double u2 = u * u, u3 = u2 * u;
  const double c4 = p.c[1], c5 = p.c[2], c6 = p.c[3];
  q = p.c[0] + u3 * u * (c4 + u * (c5 + u * c6));
  v = u3 * (4.0 * c4 + u * (5.0 * c5 + u * 6.0 * c6));
  a = u2 * (12.0 * c4 + u * (20.0 * c5 + u * 30.0 * c6));
  jerk = u * (24.0 * c4 + u * (60.0 * c5 + u * 120.0 * c6));
}

void RunUpReference::join_state(double t_s, ReferenceSample& s, JointVector& jerk) const {
  base_->sample(t_s, s);
  if (base_->sample_jerk(t_s, jerk)) return;
  // Second-order one-sided difference of q'' from inside the base's interval.
  const double h = 1e-4;
  const double dir = t_s > 0.5 * base_tf_s_ ? -1.0 : 1.0;
  ReferenceSample s1{}, s2{};
  base_->sample(t_s + dir * h, s1);
  base_->sample(t_s + 2.0 * dir * h, s2);
  jerk = dir * (-3.0 * s.qddot_rad_s2 + 4.0 * s1.qddot_rad_s2 - s2.qddot_rad_s2) / (2.0 * h);
}

Code RunUpReference::configure(const Reference& base, double run_up_s, double run_out_s) {
  base_ = nullptr;
  const int n = base.joints();
  if (n < 1 || n > kMaxJoints || !(base.duration_s() > 0.0) || !std::isfinite(base.duration_s()) ||
      !finite_non_negative(run_up_s) || !finite_non_negative(run_out_s)) {
    return Code::kConfigReference;
  }
  base_ = &base;
  base_tf_s_ = base.duration_s();
  run_up_s_ = run_up_s;
  run_out_s_ = run_out_s;
  ReferenceSample s{};
  JointVector jerk;
  join_state(0.0, s, jerk);
  for (int i = 0; i < n; ++i) {
    up_[i] = join(s.q_rad(i), s.qdot_rad_s(i), s.qddot_rad_s2(i), jerk(i), run_up_s);
  }
  join_state(base_tf_s_, s, jerk);
  for (int i = 0; i < n; ++i) {
    // Time-reversed: u = To - tau runs backwards, so odd derivatives change sign.
    out_[i] = join(s.q_rad(i), -s.qdot_rad_s(i), s.qddot_rad_s2(i), -jerk(i), run_out_s);
  }
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    for (int c = 0; c < 4; ++c)
      finite = finite && std::isfinite(up_[i].c[c]) && std::isfinite(out_[i].c[c]);
  }
  if (!finite) {
    base_ = nullptr;
    return Code::kConfigReference;
  }
  return Code::kOk;
}

void RunUpReference::sample(double t_s, ReferenceSample& out) const {
  const int n = joints();
  const double t_out = run_up_s_ + base_tf_s_;
  if (t_s >= run_up_s_ && t_s <= t_out && n > 0) {
    base_->sample(t_s - run_up_s_, out);
    return;
  }
  out.q_rad.resize(n);
  out.qdot_rad_s.resize(n);
  out.qddot_rad_s2.resize(n);
  const bool up = t_s < run_up_s_;
  double u = up ? t_s : run_out_s_ - (t_s - t_out);
  if (u < 0.0) u = 0.0;  // before the start / after the end: at rest there
  const double sign = up ? 1.0 : -1.0;
  for (int i = 0; i < n; ++i) {
    double q = 0.0, v = 0.0, a = 0.0, j = 0.0;
    eval(up ? up_[i] : out_[i], u, q, v, a, j);
    out.q_rad(i) = q;
    out.qdot_rad_s(i) = sign * v;
    out.qddot_rad_s2(i) = a;
  }
}

bool RunUpReference::sample_jerk(double t_s, JointVector& out_rad_s3) const {
  const int n = joints();
  const double t_out = run_up_s_ + base_tf_s_;
  if (t_s >= run_up_s_ && t_s <= t_out && n > 0)
    return base_->sample_jerk(t_s - run_up_s_, out_rad_s3);
  out_rad_s3.resize(n);
  const bool up = t_s < run_up_s_;
  double u = up ? t_s : run_out_s_ - (t_s - t_out);
  if (u < 0.0) u = 0.0;
  for (int i = 0; i < n; ++i) {
    double q = 0.0, v = 0.0, a = 0.0, j = 0.0;
    eval(up ? up_[i] : out_[i], u, q, v, a, j);
    out_rad_s3(i) = up ? j : -j;
  }
  return true;
}

void RunUpReference::start_position(JointVector& q_rad) const {
  q_rad.resize(joints());
  for (int i = 0; i < joints(); ++i) q_rad(i) = up_[i].c[0];
}

void RunUpReference::end_position(JointVector& q_rad) const {
  q_rad.resize(joints());
  for (int i = 0; i < joints(); ++i) q_rad(i) = out_[i].c[0];
}

}  // namespace aslpd
