// The controller-step benchmark's set-up, shared by aslpd_bench
// (tools/bench/bench_controller.cpp) and aslpd_timing's compute suite
// (tools/timing/compute_bench.cpp), so both time exactly the same step.
// A controller with one committed iteration, so the ASL-PD step really reads a
// stored profile; the state is off the reference so every term is live.
// Set-up allocates (the store); step() and next() do not.
#pragma once

#include <cstdlib>
#include <vector>

#include "aslpd/controller.hpp"

namespace aslpd::bench {

class StepRig {
 public:
  static constexpr std::size_t kTicks = 4096;  // a power of two: the tick index wraps cheaply

  StepRig(int joints, bool feedforward, double period_s) : feedforward_(feedforward) {
    ControllerConfig c{};
    c.joints = joints;
    c.kp0.setConstant(joints, 20.0);
    c.kd0.setConstant(joints, 10.0);
    c.period_s = period_s;
    c.feedforward_enabled = feedforward;
    for (int i = 0; i < joints; ++i) {
      c.limits[i].max_torque_Nm = 500.0;
      c.limits[i].max_slew_Nm_per_s = 1e6;
      c.limits[i].max_abs_error_rad = 3.0;
      c.limits[i].max_abs_velocity_rad_s = 50.0;
    }
    mem_.assign(FeedforwardStore::required_doubles(kTicks, joints, 2), 0.0);
    if (!ok(ctl_.configure(c, mem_, kTicks))) std::abort();
    ref_.q_rad.setConstant(joints, 0.3);
    ref_.qdot_rad_s.setConstant(joints, 0.1);
    ref_.qddot_rad_s2.setZero(joints);
    state_.q_rad.setConstant(joints, 0.29);
    state_.qdot_rad_s.setConstant(joints, 0.05);
    if (!ok(ctl_.begin_iteration(0, kTicks))) std::abort();
    for (std::size_t k = 0; k < kTicks; ++k) (void)step_at(static_cast<Tick>(k));
    if (!ok(ctl_.end_iteration())) std::abort();
    if (!ok(ctl_.begin_iteration(1, kTicks))) std::abort();
  }

  // One controller step at the next tick; at the end of the stored iteration
  // an O(1) commit + begin (once per kTicks steps, inside the timed loop).
  Code next() {
    if (k_ == static_cast<Tick>(kTicks)) {
      const Code e = ctl_.end_iteration();
      if (feedforward_ && !ok(e)) std::abort();
      if (!ok(ctl_.begin_iteration(1, kTicks))) std::abort();
      k_ = 0;
    }
    return step_at(k_++);
  }
  const StepOutput& out() const { return out_; }

 private:
  Code step_at(Tick k) {
    state_.sample_tick = k;
    return ctl_.step(k, ref_, state_, out_);
  }

  bool feedforward_;
  std::vector<double> mem_;
  AslPdController ctl_;
  ReferenceSample ref_;
  hal::JointState state_;
  StepOutput out_;
  Tick k_ = 0;
};

}  // namespace aslpd::bench
