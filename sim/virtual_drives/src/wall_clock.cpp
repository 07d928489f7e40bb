// Wall-clock mode (issue 20): the arm behind the drives integrated in real time with a fixed
// internal step, independent of SYNC (header, "Wall-clock mode"). Every call into the drives
// first catches up with the wall clock (advance_wall); each step applies each node's actual
// torque (CST torque latched at the last SYNC, a reaction's ramp, or zero with the power
// stage off), holds the joints whose brake has gripped, advances the torque ramps and
// watches each stopped joint's fall and standstill. SYNC-locked mode never comes here.
// Cost: one RK4 step of the 2x2 arm (4 model evaluations) + O(nodes) per internal step; at
// most wall_max_steps_per_call steps per call; no heap.
#include <cmath>
#include <span>

#include "aslpd/sim/rk4.hpp"
#include "node.hpp"

namespace aslpd::sim {

namespace {

using Vec2 = SerialArmModel::Vec;

// The arm with some joints held by their brakes: a held joint has zero velocity and zero
// acceleration; the free one moves under its own row of D(q) q'' = T - C q' - G - d with the
// held joint's acceleration zero (the brake supplies whatever torque that takes; an ideal
// brake, it never slips). With no joint held this is the model itself.
struct BrakedArm {
  const SerialArmModel& m;
  bool held[kArmJoints];
  Vec2 acceleration(double t_s, const Vec2& q, const Vec2& qdot, const Vec2& torque_Nm) const {
    if (!held[0] && !held[1]) return m.acceleration(t_s, q, qdot, torque_Nm);
    Vec2 a = Vec2::Zero();
    if (held[0] && held[1]) return a;
    const int f = held[0] ? 1 : 0;
    const Vec2 rhs =
        torque_Nm - m.coriolis(q, qdot) * qdot - m.gravity(q) - m.disturbance(t_s);
    a(f) = rhs(f) / m.inertia(q)(f, f);
    return a;
  }
};

}  // namespace

bool VirtualDrives::brake_gripped(int i) const {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  return n.brake_applied() && now_ns_ >= n.brake_grip_ns;
}

double VirtualDrives::applied_torque_pm(int i) const {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  if (n.ramping) return n.ramp_torque_pm;
  const bool cst = n.state == DriveState::kOperationEnabled && n.get(0x6061, 0) == 10;
  return cst ? static_cast<double>(n.active_torque_pm) : 0.0;
}

// Integrates whole internal steps up to now_ns (the remainder, less than a step, waits for
// the next call); at most wall_max_steps_per_call of them, the rest carried over and counted.
// now_ns_ is each step's end while it runs, so a brake commanded or a state entered by a
// ramp's end carries the instant it happened, not the call's.
void VirtualDrives::advance_wall(std::int64_t now_ns) {
  if (!wall()) return;
  if (!wall_started_) {  // the clock starts with the first call (boot)
    wall_started_ = true;
    wall_t_ns_ = now_ns;
    return;
  }
  const std::int64_t lag_ns = now_ns - wall_t_ns_;
  if (lag_ns <= 0) return;
  if (lag_ns > counters_.wall_lag_max_ns) counters_.wall_lag_max_ns = lag_ns;
  std::int64_t steps = lag_ns / cfg_.wall_step_ns;
  if (steps > cfg_.wall_max_steps_per_call) {
    ++counters_.wall_overruns;
    steps = cfg_.wall_max_steps_per_call;
  }
  const std::int64_t call_ns = now_ns_;
  const double h_s = static_cast<double>(cfg_.wall_step_ns) * 1e-9;
  for (std::int64_t k = 0; k < steps; ++k) {
    now_ns_ = wall_t_ns_;  // the step's start: which brakes hold over it
    wall_step(h_s);
    wall_t_ns_ += cfg_.wall_step_ns;
    now_ns_ = wall_t_ns_;  // its end: ramps that end, stop monitors
    for (int i = 0; i < cfg_.count; ++i) {
      Node& n = nodes_[static_cast<std::size_t>(i)];
      if (n.ramping) {
        // 0x6087 per mille per second, toward zero; zero reached: the power stage goes off.
        const double d_pm = static_cast<double>(n.get(0x6087, 0)) * h_s;
        const double t = n.ramp_torque_pm;
        n.ramp_torque_pm = std::fabs(t) <= d_pm ? 0.0 : t - std::copysign(d_pm, t);
        if (n.ramp_torque_pm == 0.0) end_ramp(i);
      }
      if (n.stop_active) watch_stop(i, wall_t_ns_);
    }
    ++counters_.wall_steps;
  }
  now_ns_ = call_ns;
}

// One internal step of h_s: torques held over it (zero-order hold at 1 / h_s), the joints
// whose brakes grip at its start held; a joint whose brake just gripped stops dead.
void VirtualDrives::wall_step(double h_s) {
  BrakedArm arm{plant_->model(), {false, false}};
  Vec2 tau = Vec2::Zero();
  for (int i = 0; i < cfg_.count; ++i) {
    const Node& n = nodes_[static_cast<std::size_t>(i)];
    const bool held = brake_gripped(i);
    const double tau_Nm = applied_torque_pm(i) * n.torque_lsb_Nm();
    if (i < kArmJoints) {
      arm.held[i] = held;
      tau(i) = tau_Nm;
      continue;
    }
    if (held) {
      inertia_qdot_rad_s_[i] = 0.0;
      continue;
    }
    const double a = tau_Nm / kIndependentInertia_kgm2;  // exact for a free inertia
    inertia_q_rad_[i] += inertia_qdot_rad_s_[i] * h_s + 0.5 * a * h_s * h_s;
    inertia_qdot_rad_s_[i] += a * h_s;
  }
  double qa[kArmJoints], va[kArmJoints];
  plant_->state(std::span<double>(qa, kArmJoints), std::span<double>(va, kArmJoints));
  Vec2 q(qa[0], qa[1]), v(va[0], va[1]);
  const double t_s = plant_->time_s();
  if (!(arm.held[0] && arm.held[1])) {
    for (int j = 0; j < kArmJoints; ++j) {
      if (arm.held[j]) v(j) = 0.0;
    }
    rk4_step(arm, t_s, h_s, tau, q, v);
  } else {
    v = Vec2::Zero();
  }
  qa[0] = q(0);
  qa[1] = q(1);
  va[0] = v(0);
  va[1] = v(1);
  // The plant's own clock moves on with the wall clock (the disturbance d(t) depends on it).
  plant_->reset(std::span<const double>(qa, kArmJoints), std::span<const double>(va, kArmJoints),
                t_s + h_s);
}

// Node i's power stage left operation enabled (wall mode): watch its joint from here.
void VirtualDrives::begin_stop(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  double q = 0.0, v = 0.0;
  joint_state(i, q, v);
  n.stop_active = true;
  n.stop_still = false;
  n.stop_q_rad = q;
  n.stop_start_ns = now_ns_;
  n.still_since_ns = -1;
  ++counters_.stops[i];
  counters_.stop_moving[i] = true;
}

// The fall since the stop began, and standstill: the brake gripped, or |qdot| below
// kStandstill_rad_s for kStandstillHold_s with the power stage off (a ramp still running is
// not a standstill: the torque is still changing).
void VirtualDrives::watch_stop(int i, std::int64_t t_ns) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  double q = 0.0, v = 0.0;
  joint_state(i, q, v);
  const double fall = std::fabs(q - n.stop_q_rad);
  if (fall > counters_.stop_fall_max_rad[i]) counters_.stop_fall_max_rad[i] = fall;
  if (n.stop_still) return;
  std::int64_t still_at = -1;
  if (brake_gripped(i)) {
    still_at = t_ns;
  } else if (!n.ramping && std::fabs(v) < kStandstill_rad_s) {
    if (n.still_since_ns < 0) n.still_since_ns = t_ns;
    if (static_cast<double>(t_ns - n.still_since_ns) * 1e-9 >= kStandstillHold_s)
      still_at = n.still_since_ns;
  } else {
    n.still_since_ns = -1;
  }
  if (still_at < 0) return;
  n.stop_still = true;
  counters_.stop_moving[i] = false;
  const double s = static_cast<double>(still_at - n.stop_start_ns) * 1e-9;
  if (s > counters_.stop_standstill_max_s[i]) counters_.stop_standstill_max_s[i] = s;
}

}  // namespace aslpd::sim
