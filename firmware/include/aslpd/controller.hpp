// The ASL-PD law, eq. (2)-(3), for n <= kMaxJoints joints:
//   T^j(t_k) = beta(j) (Kp0 e + Kd0 e') + T^{j-1}(t_k),  T^{-1} = 0,
// then slew limit and saturation; the limited command is what is stored as
// T^j(t_k) (what the plant was really sent, indexed by k).
// With feedforward disabled it is plain PD with the same guards and limits.
//
// Memory: the object itself (about 1 KiB for kMaxJoints = 12) plus the store
// storage handed in at configure. Cost of step(): O(n), no allocation, no
// branches on the heap, no exceptions.
#pragma once

#include <span>

#include "aslpd/feedforward_store.hpp"
#include "aslpd/gain_schedule.hpp"
#include "aslpd/hal/hal.hpp"
#include "aslpd/limits.hpp"
#include "aslpd/reference.hpp"

namespace aslpd {

struct ControllerConfig {
  int joints = 0;
  JointVector kp0;  // diagonal of Kp^0, N m / rad, each > 0
  JointVector kd0;  // diagonal of Kd^0, N m s / rad, each > 0
  ScheduleConfig schedule{};
  JointLimits limits[kMaxJoints]{};
  double period_s = 0.0;
  bool feedforward_enabled = true;
  // Ticks k < learn_from_tick carry the previous profile unchanged into the
  // store (their feedback still acts). Why: with d ticks of actuation delay
  // the errors at ticks 0..d cannot respond to any command of the iteration;
  // learning from them integrates the same error every iteration and the
  // profile drifts near t = 0. d + 1 for a delayed backend; 0 is the paper.
  Tick learn_from_tick = 0;
};

// What one tick produced, for metrics and traces.
struct StepOutput {
  JointVector torque_Nm;    // command after limits (sent and stored)
  JointVector e_rad;        // q_d - q
  JointVector edot_rad_s;   // q_d' - q'
  JointVector feedforward_Nm;
};

class AslPdController {
 public:
  // Validates gains, schedule, limits and period, and configures the store on
  // `storage` (banks * capacity_ticks * joints doubles). Nothing is kept from
  // a previous configuration when this fails.
  Code configure(const ControllerConfig& cfg, std::span<double> storage,
                 std::size_t capacity_ticks, int banks = 2);

  // Sets beta(j) and starts writing the store for an iteration of
  // length_ticks. The slew limit at tick 0 is taken against
  // initial_torque_Nm when given (what the actuators hold), else unlimited.
  Code begin_iteration(int iteration, std::size_t length_ticks,
                       const JointVector* initial_torque_Nm = nullptr);

  // One tick: guards, law, limits, store. On a guard violation returns its
  // code (detail in last_fault()) and the output torque is not to be sent;
  // the caller requests a safe stop and calls abort_iteration().
  Code step(Tick k, const ReferenceSample& ref, const hal::JointState& state, StepOutput& out);

  // A tick without fresh feedback (the executive's stale-hold policy): the previous command
  // is held (out.torque_Nm = the last command sent: tick k-1's, or the initial torque at
  // tick 0) and tick k is not learned from: the store receives the previous iteration's
  // feedforward for k (unramped), so the profile keeps its value there. e and e' in `out`
  // are left as they were (no feedback to compute them from). kStaleFeedback when there is
  // no previous command to hold (tick 0 without an initial torque). Cost O(n), no
  // allocation.
  Code hold_tick(Tick k, StepOutput& out);

  // Scales the feedforward of the next iteration by min(1, k / ramp_ticks)
  // (a profile loaded from disk is ramped in, not applied at full scale at
  // t = 0). Applies to one iteration; 0 turns it off.
  void ramp_in_feedforward(std::size_t ramp_ticks) { ramp_ticks_next_ = ramp_ticks; }

  // Per-joint learning freeze: a frozen joint's profile is carried over
  // unchanged (the store receives its feedforward, not its command), so its
  // learned torque stops changing while its feedback still acts.
  void set_learning_frozen(int joint, bool frozen);
  bool learning_frozen(int joint) const { return joint >= 0 && joint < n_ && frozen_[joint]; }

  // Iteration completed: commit (the written profile becomes T^{j}).
  Code end_iteration();
  // Iteration aborted: the store keeps the last complete profile.
  void abort_iteration();

  double beta() const { return beta_; }
  int joints() const { return n_; }
  const FaultDetail& last_fault() const { return fault_; }
  const FeedforwardStore& store() const { return store_; }
  // For loading a saved profile between iterations (never during one).
  FeedforwardStore& mutable_store() { return store_; }
  const ControllerConfig& config() const { return cfg_; }

 private:
  Code fail(Code code, Tick k, int joint, double value);

  ControllerConfig cfg_{};
  GainSchedule schedule_{};
  FeedforwardStore store_{};
  int n_ = 0;
  double beta_ = 1.0;
  JointVector kp_;  // beta * kp0 for the iteration in progress
  JointVector kd_;
  JointVector max_step_Nm_;  // slew limit per tick
  JointVector prev_cmd_Nm_;
  bool have_prev_cmd_ = false;
  bool any_frozen_ = false;
  bool frozen_[kMaxJoints]{};
  JointVector store_row_;
  std::size_t ramp_ticks_next_ = 0;
  std::size_t ramp_ticks_ = 0;
  bool in_iteration_ = false;
  FaultDetail fault_{};
};

}  // namespace aslpd
