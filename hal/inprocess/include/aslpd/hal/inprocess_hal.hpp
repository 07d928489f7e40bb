// In-process backend: couples the HAL directly to a sim/ plant, for fast
// tests and the in-process reproduction.
//  - Zero-order hold: the torque written at tick k is held over one period.
//  - Optional actuation delay of d ticks (d <= kMaxDelayTicks), to model
//    synchronous CANopen: the torque of tick k acts over [t_{k+d}, t_{k+d+1}).
//    Before the first command reaches the plant it holds hold_torque_Nm
//    (zero unless set: what the drive held before the iteration).
//  - Safe stop: a modelled brake. The plant is frozen where it is (position
//    held, velocity zero) and no further torque is accepted until the next
//    prepare_iteration() resets it. Never "zero torque and let it fall".
// Memory: fixed arrays, (kMaxDelayTicks + 1) torque vectors. Cost per tick:
// one plant step (RK4), O(n) copies; no allocation.
#pragma once

#include "aslpd/hal/hal.hpp"
#include "aslpd/sim/plant.hpp"

namespace aslpd::hal {

class InProcessHal final : public Hal {
 public:
  static constexpr int kMaxDelayTicks = 8;

  // delay outside 0..kMaxDelayTicks is refused by configure().
  explicit InProcessHal(sim::Plant& plant, int actuation_delay_ticks = 0);

  int joints() const override { return plant_.dof(); }
  Code configure(double period_s) override;
  Code activate() override;
  Code prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) override;
  Code read_state(Tick k, JointState& out) override;
  Code write_torque(Tick k, const JointVector& torque_Nm) override;
  Code request_safe_stop(const FaultDetail& why) override;
  Code deactivate() override;

  void set_hold_torque(const JointVector& torque_Nm) { hold_torque_Nm_ = torque_Nm; }
  // false: prepare_iteration() leaves the plant where it is, moving or not, with the torque
  // in force still acting (the delay line runs on), and only restarts the tick count - a
  // real arm, brought back by the executive's return move. The plant's clock runs on too
  // (its disturbance d(t) is then not repeated exactly from one iteration to the next).
  // true (default): reset to the iteration's initial state (assumption A2, Table 1).
  void set_reset_on_prepare(bool reset) { reset_on_prepare_ = reset; }
  bool safe_stopped() const { return safe_stopped_; }
  int safe_stop_count() const { return safe_stops_; }
  const FaultDetail& last_safe_stop_cause() const { return last_cause_; }
  Tick current_tick() const { return tick_; }

 private:
  sim::Plant& plant_;
  int delay_ticks_;
  double period_s_ = 0.0;
  bool configured_ = false;
  bool active_ = false;
  bool prepared_ = false;
  bool safe_stopped_ = false;
  int safe_stops_ = 0;
  FaultDetail last_cause_{};
  Tick tick_ = 0;
  bool reset_on_prepare_ = true;
  std::int64_t writes_ = 0;  // delay-line position: torque writes since the last reset
  JointVector hold_torque_Nm_;
  JointVector delay_line_[kMaxDelayTicks + 1];
  double q_[sim::kMaxPlantDof]{};
  double qdot_[sim::kMaxPlantDof]{};
  double tau_[sim::kMaxPlantDof]{};
};

}  // namespace aslpd::hal
