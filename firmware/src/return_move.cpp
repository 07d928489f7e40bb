#include "aslpd/return_move.hpp"

#include <cmath>

namespace aslpd {

namespace {
bool all_positive(const JointVector& v, int n) {
  if (v.size() != n) return false;
  for (int i = 0; i < n; ++i) {
    if (!(v(i) > 0.0) || !std::isfinite(v(i))) return false;
  }
  return true;
}
bool positive(double v) {
  return v > 0.0 && std::isfinite(v);
}
// Minimum-jerk shape: peak of s' is 15/8, peak of |s''| is 10 / sqrt(3).
constexpr double kPeakVelocity = 1.875;
constexpr double kPeakAcceleration = 5.773502691896258;
}  // namespace

Code ReturnMove::configure(const ReturnMoveConfig& cfg, const hal::GravityModel* gravity) {
  n_ = 0;
  begun_ = false;
  const int n = cfg.joints;
  if (n < 1 || n > kMaxJoints) return Code::kConfigJointCount;
  if (cfg.kp_Nm_rad.size() != n || cfg.kd_Nms_rad.size() != n ||
      cfg.max_velocity_rad_s.size() != n || cfg.max_acceleration_rad_s2.size() != n ||
      cfg.max_torque_Nm.size() != n) {
    return Code::kConfigJointCount;
  }
  if (gravity != nullptr && gravity->joints() != n) return Code::kConfigJointCount;
  if (!all_positive(cfg.kp_Nm_rad, n) || !all_positive(cfg.kd_Nms_rad, n)) {
    return Code::kConfigGainNotPositive;
  }
  if (!all_positive(cfg.max_velocity_rad_s, n) || !all_positive(cfg.max_acceleration_rad_s2, n) ||
      !all_positive(cfg.max_torque_Nm, n) || !positive(cfg.position_tolerance_rad) ||
      !positive(cfg.velocity_tolerance_rad_s) || !positive(cfg.settle_s) ||
      !positive(cfg.timeout_s) || !positive(cfg.max_error_rad)) {
    return Code::kConfigLimitInvalid;
  }
  if (!positive(cfg.rate_hz)) return Code::kConfigRate;
  cfg_ = cfg;
  gravity_ = gravity;
  period_s_ = 1.0 / cfg.rate_hz;
  settle_ticks_ = static_cast<std::int64_t>(std::ceil(cfg.settle_s * cfg.rate_hz - 1e-9));
  if (settle_ticks_ < 1) settle_ticks_ = 1;
  timeout_ticks_ = static_cast<std::int64_t>(std::ceil(cfg.timeout_s * cfg.rate_hz - 1e-9));
  if (timeout_ticks_ <= settle_ticks_) return Code::kConfigLimitInvalid;
  q_a_.setZero(n);
  dq_.setZero(n);
  q_target_.setZero(n);
  hold_Nm_.setZero(n);
  g_Nm_.setZero(n);
  n_ = n;
  return Code::kOk;
}

Code ReturnMove::fail(Code c, int joint, double value) {
  fault_ = FaultDetail{c, tick_, joint, value};
  begun_ = false;
  return c;
}

Code ReturnMove::begin(const JointVector& q_now_rad, const JointVector& q_target_rad,
                       const JointVector* hold_Nm) {
  begun_ = false;
  fault_ = {};
  if (n_ == 0) return Code::kConfigNotConfigured;
  if (q_now_rad.size() != n_ || q_target_rad.size() != n_ ||
      (hold_Nm != nullptr && hold_Nm->size() != n_)) {
    return Code::kConfigJointCount;
  }
  move_s_ = period_s_;
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(q_now_rad(i)) || !std::isfinite(q_target_rad(i)) ||
        (hold_Nm != nullptr && !std::isfinite((*hold_Nm)(i)))) {
      return fail(Code::kNonFiniteState, i, 0.0);
    }
    const double d = std::fabs(q_target_rad(i) - q_now_rad(i));
    move_s_ = std::fmax(move_s_, kPeakVelocity * d / cfg_.max_velocity_rad_s(i));
    move_s_ =
        std::fmax(move_s_, std::sqrt(kPeakAcceleration * d / cfg_.max_acceleration_rad_s2(i)));
  }
  q_a_ = q_now_rad;
  q_target_ = q_target_rad;
  dq_ = q_target_rad - q_now_rad;
  if (hold_Nm != nullptr)
    hold_Nm_ = *hold_Nm;
  else
    hold_Nm_.setZero(n_);
  tick_ = 0;
  in_tolerance_ = 0;
  saturated_ = 0;
  worst_q_ = worst_v_ = 0.0;
  begun_ = true;
  return Code::kOk;
}

Code ReturnMove::step(const hal::JointState& state, JointVector& torque_Nm, bool& settled) {
  settled = false;
  if (!begun_) return Code::kConfigState;
  if (state.q_rad.size() != n_ || state.qdot_rad_s.size() != n_) return Code::kConfigJointCount;
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(state.q_rad(i)) || !std::isfinite(state.qdot_rad_s(i))) {
      return fail(Code::kNonFiniteState, i, state.q_rad(i));
    }
  }
  // Reference of the move at this tick.
  const double t_s = static_cast<double>(tick_) * period_s_;
  const double x = t_s >= move_s_ ? 1.0 : t_s / move_s_;
  const double x2 = x * x, x3 = x2 * x;
  const double s = x3 * (10.0 - 15.0 * x + 6.0 * x2);
  const double sdot = x >= 1.0 ? 0.0 : 30.0 * x2 * (1.0 - x) * (1.0 - x) / move_s_;
  if (gravity_ != nullptr)
    gravity_->holding_torque(state.q_rad, g_Nm_);
  else
    g_Nm_ = hold_Nm_;
  torque_Nm.resize(n_);
  bool any_saturated = false;
  worst_q_ = worst_v_ = 0.0;
  int worst_joint = 0;
  bool within = x >= 1.0;
  for (int i = 0; i < n_; ++i) {
    const double q_r = q_a_(i) + dq_(i) * s;
    const double qdot_r = dq_(i) * sdot;
    const double e = q_r - state.q_rad(i);
    if (!(std::fabs(e) <= cfg_.max_error_rad)) return fail(Code::kErrorBound, i, e);
    double tau =
        g_Nm_(i) + cfg_.kp_Nm_rad(i) * e + cfg_.kd_Nms_rad(i) * (qdot_r - state.qdot_rad_s(i));
    if (!std::isfinite(tau)) return fail(Code::kNonFiniteTorque, i, tau);
    const double lim = cfg_.max_torque_Nm(i);
    if (tau > lim || tau < -lim) {
      tau = tau > lim ? lim : -lim;
      any_saturated = true;
    }
    torque_Nm(i) = tau;
    const double eq = std::fabs(state.q_rad(i) - q_target_(i));
    const double ev = std::fabs(state.qdot_rad_s(i));
    if (eq > worst_q_) {
      worst_q_ = eq;
      worst_joint = i;
    }
    worst_v_ = std::fmax(worst_v_, ev);
    within = within && eq <= cfg_.position_tolerance_rad && ev <= cfg_.velocity_tolerance_rad_s;
  }
  if (any_saturated) ++saturated_;
  in_tolerance_ = within ? in_tolerance_ + 1 : 0;
  ++tick_;
  if (in_tolerance_ >= settle_ticks_) {
    settled = true;
    return Code::kOk;
  }
  if (tick_ >= timeout_ticks_) return fail(Code::kReturnTimeout, worst_joint, worst_q_);
  return Code::kOk;
}

}  // namespace aslpd
