#include "aslpd/hal/inprocess_hal.hpp"

#include <cmath>
#include <span>

namespace aslpd::hal {

namespace {
std::size_t usize(int n) { return static_cast<std::size_t>(n); }
}  // namespace

InProcessHal::InProcessHal(sim::Plant& plant, int actuation_delay_ticks)
    : plant_(plant), delay_ticks_(actuation_delay_ticks) {}

Code InProcessHal::configure(double period_s) {
  configured_ = false;
  const int n = plant_.dof();
  if (n < 1 || n > kMaxJoints || n > sim::kMaxPlantDof) return Code::kConfigJointCount;
  if (!(period_s > 0.0) || !std::isfinite(period_s)) return Code::kConfigRate;
  if (delay_ticks_ < 0 || delay_ticks_ > kMaxDelayTicks) return Code::kConfigLimitInvalid;
  period_s_ = period_s;
  if (hold_torque_Nm_.size() != n) hold_torque_Nm_.setZero(n);
  for (auto& v : delay_line_) v.setZero(n);
  configured_ = true;
  return Code::kOk;
}

Code InProcessHal::activate() {
  if (!configured_) return Code::kConfigNotConfigured;
  active_ = true;
  return Code::kOk;
}

Code InProcessHal::prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) {
  if (!configured_) return Code::kConfigNotConfigured;
  if (!active_) return Code::kConfigState;
  const int n = plant_.dof();
  if (q0_rad.size() != n || qdot0_rad_s.size() != n) return Code::kConfigJointCount;
  if (reset_on_prepare_ || !prepared_) {
    if (reset_on_prepare_) {
      plant_.reset(std::span<const double>(q0_rad.data(), usize(n)),
                   std::span<const double>(qdot0_rad_s.data(), usize(n)), 0.0);
    }
    for (auto& v : delay_line_) v = hold_torque_Nm_;
    writes_ = 0;
  }
  tick_ = 0;
  safe_stopped_ = false;
  prepared_ = true;
  return Code::kOk;
}

Code InProcessHal::read_state(Tick k, JointState& out) {
  if (!prepared_) return Code::kConfigState;
  const int n = plant_.dof();
  plant_.state(std::span<double>(q_, usize(n)), std::span<double>(qdot_, usize(n)));
  out.q_rad.resize(n);
  out.qdot_rad_s.resize(n);
  for (int i = 0; i < n; ++i) {
    out.q_rad(i) = q_[i];
    out.qdot_rad_s(i) = qdot_[i];
  }
  // The plant holds the state of tick_; asking for another tick gets that
  // state labelled with its true tick, which the controller rejects as stale.
  (void)k;
  out.sample_tick = tick_;
  return Code::kOk;
}

Code InProcessHal::write_torque(Tick k, const JointVector& torque_Nm) {
  if (!prepared_) return Code::kConfigState;
  if (safe_stopped_) return Code::kHalSafeStopped;
  const int n = plant_.dof();
  if (torque_Nm.size() != n) return Code::kConfigJointCount;
  if (k != tick_) return Code::kHalWriteFailed;
  // Delay line: slot (k mod (d+1)) receives tick k's command; the plant gets
  // the command written d ticks ago.
  const int slots = delay_ticks_ + 1;
  const auto slot_in = static_cast<int>(writes_ % slots);
  delay_line_[slot_in] = torque_Nm;
  const auto slot_out = static_cast<int>((writes_ + 1) % slots);
  ++writes_;
  const JointVector& applied = delay_ticks_ == 0 ? torque_Nm : delay_line_[slot_out];
  for (int i = 0; i < n; ++i) tau_[i] = applied(i);
  plant_.step(std::span<const double>(tau_, usize(n)), period_s_);
  ++tick_;
  return Code::kOk;
}

Code InProcessHal::request_safe_stop(const FaultDetail& why) {
  // Modelled brake: hold the current position, velocity zero.
  if (prepared_) {
    const int n = plant_.dof();
    plant_.state(std::span<double>(q_, usize(n)), std::span<double>(qdot_, usize(n)));
    for (int i = 0; i < n; ++i) qdot_[i] = 0.0;
    plant_.reset(std::span<const double>(q_, usize(n)), std::span<const double>(qdot_, usize(n)),
                 plant_.time_s());
  }
  if (!safe_stopped_) ++safe_stops_;
  safe_stopped_ = true;
  last_cause_ = why;
  return Code::kOk;
}

Code InProcessHal::deactivate() {
  active_ = false;
  prepared_ = false;
  return Code::kOk;
}

}  // namespace aslpd::hal
