#include "aslpd/controller.hpp"

#include <cmath>

namespace aslpd {

Code AslPdController::configure(const ControllerConfig& cfg, std::span<double> storage,
                                std::size_t capacity_ticks, int banks) {
  n_ = 0;
  in_iteration_ = false;
  const int n = cfg.joints;
  if (n < 1 || n > kMaxJoints || cfg.kp0.size() != n || cfg.kd0.size() != n) {
    return Code::kConfigJointCount;
  }
  for (int i = 0; i < n; ++i) {
    if (!(cfg.kp0(i) > 0.0) || !(cfg.kd0(i) > 0.0) || !std::isfinite(cfg.kp0(i)) ||
        !std::isfinite(cfg.kd0(i))) {
      return Code::kConfigGainNotPositive;
    }
    if (const Code c = validate(cfg.limits[i]); !ok(c)) return c;
  }
  if (!(cfg.period_s > 0.0) || !std::isfinite(cfg.period_s)) return Code::kConfigRate;
  if (cfg.learn_from_tick < 0) return Code::kConfigLimitInvalid;
  if (const Code c = schedule_.configure(cfg.schedule); !ok(c)) return c;
  if (const Code c = store_.configure(storage, capacity_ticks, n, banks); !ok(c)) return c;

  cfg_ = cfg;
  max_step_Nm_.resize(n);
  for (int i = 0; i < n; ++i) max_step_Nm_(i) = cfg.limits[i].max_slew_Nm_per_s * cfg.period_s;
  kp_ = cfg.kp0;
  kd_ = cfg.kd0;
  prev_cmd_Nm_.setZero(n);
  store_row_.setZero(n);
  for (bool& f : frozen_) f = false;
  any_frozen_ = false;
  n_ = n;
  fault_ = {};
  return Code::kOk;
}

Code AslPdController::begin_iteration(int iteration, std::size_t length_ticks,
                                      const JointVector* initial_torque_Nm) {
  if (n_ == 0) return Code::kConfigNotConfigured;
  if (cfg_.feedforward_enabled) {
    if (const Code c = store_.begin_iteration(length_ticks); !ok(c)) return c;
  }
  beta_ = schedule_.beta(iteration);
  kp_ = beta_ * cfg_.kp0;
  kd_ = beta_ * cfg_.kd0;
  have_prev_cmd_ = initial_torque_Nm != nullptr && initial_torque_Nm->size() == n_;
  if (have_prev_cmd_) prev_cmd_Nm_ = *initial_torque_Nm;
  ramp_ticks_ = ramp_ticks_next_;
  ramp_ticks_next_ = 0;
  in_iteration_ = true;
  fault_ = {};
  return Code::kOk;
}

Code AslPdController::fail(Code code, Tick k, int joint, double value) {
  fault_ = FaultDetail{code, k, joint, value};
  return code;
}

Code AslPdController::step(Tick k, const ReferenceSample& ref, const hal::JointState& state,
                           StepOutput& out) {
  if (!in_iteration_) return fail(Code::kConfigState, k, -1, 0.0);
  if (state.q_rad.size() != n_ || state.qdot_rad_s.size() != n_ || ref.q_rad.size() != n_) {
    return fail(Code::kConfigJointCount, k, -1, 0.0);
  }
  // Stale feedback is never used silently: the state must be this tick's.
  if (state.sample_tick != k) {
    return fail(Code::kStaleFeedback, k, -1, static_cast<double>(state.sample_tick));
  }
  for (int i = 0; i < n_; ++i) {
    const double q = state.q_rad(i);
    const double qd = state.qdot_rad_s(i);
    if (!std::isfinite(q) || !std::isfinite(qd)) return fail(Code::kNonFiniteState, k, i, q);
    const JointLimits& l = cfg_.limits[i];
    if (q < l.min_position_rad || q > l.max_position_rad) {
      return fail(Code::kPositionBound, k, i, q);
    }
    if (std::fabs(qd) > l.max_abs_velocity_rad_s) return fail(Code::kVelocityBound, k, i, qd);
  }

  out.e_rad = ref.q_rad - state.q_rad;
  out.edot_rad_s = ref.qdot_rad_s - state.qdot_rad_s;
  for (int i = 0; i < n_; ++i) {
    if (std::fabs(out.e_rad(i)) > cfg_.limits[i].max_abs_error_rad) {
      return fail(Code::kErrorBound, k, i, out.e_rad(i));
    }
  }

  if (cfg_.feedforward_enabled) {
    store_.read(k, out.feedforward_Nm);
    if (static_cast<std::size_t>(k) < ramp_ticks_) {
      out.feedforward_Nm *= static_cast<double>(k) / static_cast<double>(ramp_ticks_);
    }
  } else {
    out.feedforward_Nm.setZero(n_);
  }
  out.torque_Nm = kp_.cwiseProduct(out.e_rad) + kd_.cwiseProduct(out.edot_rad_s) +
                  out.feedforward_Nm;

  for (int i = 0; i < n_; ++i) {
    double t = out.torque_Nm(i);
    if (!std::isfinite(t)) return fail(Code::kNonFiniteTorque, k, i, t);
    if (have_prev_cmd_) {
      const double lo = prev_cmd_Nm_(i) - max_step_Nm_(i);
      const double hi = prev_cmd_Nm_(i) + max_step_Nm_(i);
      t = t < lo ? lo : (t > hi ? hi : t);
    }
    const double m = cfg_.limits[i].max_torque_Nm;
    t = t < -m ? -m : (t > m ? m : t);
    out.torque_Nm(i) = t;
  }

  if (cfg_.feedforward_enabled) {
    const JointVector* row = &out.torque_Nm;
    if (k < cfg_.learn_from_tick) {
      row = &out.feedforward_Nm;
    } else if (any_frozen_) {
      store_row_ = out.torque_Nm;
      for (int i = 0; i < n_; ++i) {
        if (frozen_[i]) store_row_(i) = out.feedforward_Nm(i);
      }
      row = &store_row_;
    }
    if (const Code c = store_.write(k, *row); !ok(c)) return fail(c, k, -1, 0.0);
  }
  prev_cmd_Nm_ = out.torque_Nm;
  have_prev_cmd_ = true;
  return Code::kOk;
}

Code AslPdController::hold_tick(Tick k, StepOutput& out) {
  if (!in_iteration_) return fail(Code::kConfigState, k, -1, 0.0);
  if (!have_prev_cmd_) return fail(Code::kStaleFeedback, k, -1, 0.0);
  out.torque_Nm = prev_cmd_Nm_;
  if (cfg_.feedforward_enabled) {
    // Last iteration's value, not the ramped one: a hold must not change the profile.
    store_.read(k, out.feedforward_Nm);
    if (const Code c = store_.write(k, out.feedforward_Nm); !ok(c)) return fail(c, k, -1, 0.0);
  } else {
    out.feedforward_Nm.setZero(n_);
  }
  return Code::kOk;
}

void AslPdController::set_learning_frozen(int joint, bool frozen) {
  if (joint < 0 || joint >= n_) return;
  frozen_[joint] = frozen;
  any_frozen_ = false;
  for (int i = 0; i < n_; ++i) any_frozen_ = any_frozen_ || frozen_[i];
}

Code AslPdController::end_iteration() {
  if (!in_iteration_) return Code::kConfigState;
  in_iteration_ = false;
  return cfg_.feedforward_enabled ? store_.commit() : Code::kOk;
}

void AslPdController::abort_iteration() {
  in_iteration_ = false;
  if (cfg_.feedforward_enabled) store_.abort();
}

}  // namespace aslpd
