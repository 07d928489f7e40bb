// The move back to the start between iterations on a real arm (issue 5, assumption A2):
// a smooth, bounded-velocity move from where the arm is to the task's start position, at
// rest, tracked with PD + gravity compensation, then a wait until position and velocity
// settle; a timeout faults. Driven by the executive one tick at a time through the HAL's
// ordinary read_state / write_torque at the loop rate (TickExecutive::set_return_move).
//
// Move: q_r(t) = q_a + (q_0 - q_a) s(t / T), s(x) = 10x^3 - 15x^4 + 6x^5 (minimum jerk:
// starts and ends with zero velocity and acceleration). Its peak velocity is 1.875 |dq| / T
// and its peak acceleration 5.774 |dq| / T^2, so T = max over joints of
// max(1.875 |dq_i| / v_max_i, sqrt(5.774 |dq_i| / a_max_i)): no joint's reference exceeds
// its bounds, and all joints arrive together.
// Torque: T = G(q) + Kp (q_r - q) + Kd (q_r' - q'), saturated at +-max_torque_Nm. G(q) is the
// holding torque of the gravity model at the measured q; without a model, the fallback
// hold torque given to begin() (the executive passes the learned feedforward at tick 0 of
// the last iteration, which holds the arm at the start once the task starts at rest; zero
// before the first iteration: PD alone then sags by G / Kp and may time out).
// No integral action, on purpose: it would hide a wrong gravity model behind a slow wind-up.
// Settled: once the move's time is over, every joint within position_tolerance_rad of q_0
// and velocity_tolerance_rad_s of rest for settle_s without a break.
// Faults (codes, detail in last_fault()): kNonFiniteState, kErrorBound (|q_r - q| beyond
// max_error_rad: the arm does not follow), kReturnTimeout (not settled within timeout_s of
// the start of the move; value = the worst position error, joint = its joint).
//
// Memory: the object (a dozen JointVectors, ~1.3 KiB). Cost of step(): O(n) arithmetic +
// one gravity-model call; no allocation, no exceptions.
#pragma once

#include <cstdint>

#include "aslpd/hal/fault.hpp"
#include "aslpd/hal/gravity_model.hpp"
#include "aslpd/hal/hal.hpp"

namespace aslpd {

struct ReturnMoveConfig {
  int joints = 0;
  JointVector kp_Nm_rad;                // each > 0
  JointVector kd_Nms_rad;               // each > 0
  JointVector max_velocity_rad_s;       // each > 0: bound on the move's reference velocity
  JointVector max_acceleration_rad_s2;  // each > 0
  JointVector max_torque_Nm;            // each > 0: the command is saturated here
  double position_tolerance_rad = 1e-3;
  double velocity_tolerance_rad_s = 1e-2;
  double settle_s = 0.1;       // within both tolerances this long, without a break
  double timeout_s = 10.0;     // from the first tick of the move to settled
  double max_error_rad = 0.5;  // |q_r - q| guard while moving and settling
  double rate_hz = 0.0;        // the loop rate
};

class ReturnMove {
 public:
  // Errors: kConfigJointCount (n outside 1..kMaxJoints, vector sizes, model joints),
  // kConfigGainNotPositive, kConfigLimitInvalid (bounds, tolerances, times), kConfigRate.
  // gravity may be nullptr (then the fallback hold torque of begin()); not owned.
  Code configure(const ReturnMoveConfig& cfg, const hal::GravityModel* gravity);

  // Plans a move from q_now_rad to q_target_rad (at rest). hold_Nm: the fallback holding
  // torque when there is no gravity model (nullptr: zero). kConfigNotConfigured,
  // kConfigJointCount, kNonFiniteState.
  Code begin(const JointVector& q_now_rad, const JointVector& q_target_rad,
             const JointVector* hold_Nm);
  // One tick with the state sampled now: torque_Nm to send; settled = true once the arm has
  // been at q_target at rest for settle_s (send torque_Nm anyway: it holds the arm there).
  Code step(const hal::JointState& state, JointVector& torque_Nm, bool& settled);

  double move_duration_s() const { return move_s_; }
  std::int64_t ticks() const { return tick_; }
  std::int64_t timeout_ticks() const { return timeout_ticks_; }
  // The last step's largest |q - q_target| and |q'| over the joints.
  double position_error_rad() const { return worst_q_; }
  double velocity_rad_s() const { return worst_v_; }
  // Ticks the command was saturated at max_torque_Nm since begin().
  std::int64_t saturated_ticks() const { return saturated_; }
  const FaultDetail& last_fault() const { return fault_; }
  int joints() const { return n_; }

 private:
  Code fail(Code c, int joint, double value);

  ReturnMoveConfig cfg_{};
  const hal::GravityModel* gravity_ = nullptr;
  int n_ = 0;
  double period_s_ = 0.0;
  std::int64_t settle_ticks_ = 1;
  std::int64_t timeout_ticks_ = 0;
  bool begun_ = false;
  double move_s_ = 0.0;
  std::int64_t tick_ = 0;
  std::int64_t in_tolerance_ = 0;
  std::int64_t saturated_ = 0;
  double worst_q_ = 0.0;
  double worst_v_ = 0.0;
  JointVector q_a_, dq_, q_target_, hold_Nm_, g_Nm_;
  FaultDetail fault_{};
};

}  // namespace aslpd
