// Physics coupling: the simulated mechanics behind the drives, slaved to SYNC. Nodes 1 and 2
// (the first kArmJoints) drive the paper's serial arm (SerialArmPlant, RK4); every further
// node drives an independent 1-DOF inertia of kIndependentInertia_kgm2 (no gravity, no
// friction), so a bus of up to kMaxVirtualDrives nodes is served without a 12-joint arm
// model. The hold rule covers all of them: while any node is not in operation enabled in
// CST, or has its brake applied, every joint is held (position frozen, velocity zero).
// That is SYNC-locked mode; in wall-clock mode (wall_clock.cpp) nothing is frozen here.
// Cost of a step: one arm step (RK4 x substeps) + O(nodes) for the inertias; no heap.
#include <cmath>
#include <span>

#include "node.hpp"

namespace aslpd::sim {

void VirtualDrives::joint_state(int i, double& q_rad, double& qdot_rad_s) const {
  if (i < kArmJoints) {
    double q[kArmJoints]{}, v[kArmJoints]{};
    plant_->state(std::span<double>(q, kArmJoints), std::span<double>(v, kArmJoints));
    q_rad = q[i];
    qdot_rad_s = v[i];
    return;
  }
  q_rad = inertia_q_rad_[i];
  qdot_rad_s = inertia_qdot_rad_s_[i];
}

void VirtualDrives::plant_state(double* q, double* v) const {
  plant_->state(std::span<double>(q, kArmJoints), std::span<double>(v, kArmJoints));
}

// The period that ends now, with the torques latched at the previous SYNC.
void VirtualDrives::step_physics() {
  const std::uint32_t us = nodes_[0].cycle_period_us();
  if (us == 0) return;
  const double period_s = static_cast<double>(us) / 1e6;
  double tau[kArmJoints]{};
  for (int i = 0; i < cfg_.count; ++i) {
    const Node& n = nodes_[static_cast<std::size_t>(i)];
    const double tau_Nm = static_cast<double>(n.active_torque_pm) * n.torque_lsb_Nm();
    if (i < kArmJoints) {
      tau[i] = tau_Nm;
      continue;
    }
    // Constant torque over the period: exact for a free inertia.
    const double a = tau_Nm / kIndependentInertia_kgm2;
    inertia_q_rad_[i] += inertia_qdot_rad_s_[i] * period_s + 0.5 * a * period_s * period_s;
    inertia_qdot_rad_s_[i] += a * period_s;
  }
  plant_->step(std::span<const double>(tau, kArmJoints), period_s);
  ++counters_.steps;
}

// Sample at the SYNC: 0x6064, 0x606C, 0x6077 of every node.
void VirtualDrives::sample_physics() {
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    double q = 0.0, v = 0.0;
    joint_state(i, q, v);
    n.set(0x6064, 0,
          static_cast<std::uint32_t>(
              static_cast<std::int32_t>(std::llround(q / n.position_lsb_rad()))));
    n.set(0x606C, 0,
          static_cast<std::uint32_t>(
              static_cast<std::int32_t>(std::llround(v / n.velocity_lsb_rad_s()))));
    // Wall mode: the torque the power stage applies now (a reaction's ramp included).
    const auto torque_pm =
        wall() ? static_cast<std::int16_t>(std::lround(applied_torque_pm(i))) : n.active_torque_pm;
    n.set(0x6077, 0, static_cast<std::uint16_t>(torque_pm));
  }
}

void VirtualDrives::update_hold() {
  bool run = true;
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    run = run && n.state == DriveState::kOperationEnabled && n.get(0x6061, 0) == 10 &&
          !n.brake_applied();
  }
  // Wall mode: nothing is frozen; only brakes that have gripped hold (wall_clock.cpp).
  if (!run && !held_ && !wall()) {
    // Modelled brakes: every joint stops where it is.
    double q[kArmJoints], v[kArmJoints];
    plant_->state(std::span<double>(q, kArmJoints), std::span<double>(v, kArmJoints));
    for (double& x : v) x = 0.0;
    plant_->reset(std::span<const double>(q, kArmJoints), std::span<const double>(v, kArmJoints),
                  plant_->time_s());
    for (double& x : inertia_qdot_rad_s_) x = 0.0;
  }
  held_ = !run;
}

void VirtualDrives::reset_plant() {
  double q[kArmJoints]{}, v[kArmJoints]{};
  for (int i = 0; i < cfg_.count; ++i) {
    const Node& n = nodes_[static_cast<std::size_t>(i)];
    if (i < kArmJoints) {
      q[i] = static_cast<double>(n.q0);
      v[i] = static_cast<double>(n.qdot0);
    } else {
      inertia_q_rad_[i] = static_cast<double>(n.q0);
      inertia_qdot_rad_s_[i] = static_cast<double>(n.qdot0);
    }
  }
  plant_->reset(std::span<const double>(q, kArmJoints), std::span<const double>(v, kArmJoints),
                0.0);
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    // The drive holds no torque from the last iteration (the in-process hold torque is
    // zero too); otherwise 0x6071 would keep the last RPDO's value and act at SYNC 0.
    n.active_torque_pm = 0;
    n.set(0x6071, 0, 0);
    for (int k = 0; k < kPdos; ++k) n.rpdo_pending[k] = false;
  }
  sample_only_ = true;
  held_ = true;
  update_hold();
  ++counters_.resets;
}

}  // namespace aslpd::sim
