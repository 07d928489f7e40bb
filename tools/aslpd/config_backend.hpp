// From a validated configuration file to the backend description `run` opens
// (BackendSpec, shared with `reproduce serial`): the virtual plant's settings on sim-can,
// the master and every drive on cia402 (brakes included), and the real arm's return move
// (task.between_iterations). Units: the file gives the motor's rated torque
// in N m, hal/cia402 wants mN m (0x6076); velocity units 0 mean increments/s.
#pragma once

#include <cmath>

#include "aslpd/config/config.hpp"
#include "backend_study.hpp"

namespace aslpd::cli {

inline tools::BackendSpec backend_spec(const config::Config& c) {
  tools::BackendSpec s{};
  const config::BackendConfig& b = c.backend;
  switch (b.kind) {
    case config::BackendKind::kInProcess:
      s.backend = tools::Backend::kInProcess;
      break;
    case config::BackendKind::kSimCan:
      s.backend = tools::Backend::kSimCan;
      break;
    case config::BackendKind::kCia402:
      s.backend = tools::Backend::kCia402;
      break;
  }
  s.iface = b.bus.interface;
  s.actuation_delay_ticks = b.kind == config::BackendKind::kInProcess ? b.actuation_delay_ticks : 0;
  s.sim_can.joints = c.joint_count();
  s.sim_can.robot = b.plant == config::PlantModel::kSerialArm ? simproto::Robot::kSerialArm
                                                              : simproto::Robot::kFiveBar;
  s.sim_can.disturbance = b.disturbance_scale;
  s.sim_can.substeps = b.substeps;
  s.sim_can.reply_timeout_s = b.bus.reply_timeout_s;

  cia402::Cia402Config& k = s.cia402;
  k.drives = c.joint_count();
  k.master_node_id = static_cast<std::uint8_t>(b.bus.master_node_id);
  k.master_heartbeat_period_s = b.bus.master_heartbeat_period_s;
  k.master_heartbeat_timeout_s = b.bus.master_heartbeat_timeout_s;
  k.drive_heartbeat_period_s = b.bus.drive_heartbeat_period_s;
  k.rpdo_timeout_s = b.bus.rpdo_timeout_s;
  k.tpdo_timeout_s = b.bus.tpdo_timeout_s;
  k.tpdo_window_s = b.bus.tpdo_window_s;
  k.stale_limit_cycles = b.bus.stale_limit_cycles;
  // SYNC-locked virtual drives are driven in lockstep (no TPDO window, no held cycle): the
  // run is then the same whatever the host's speed. Real drives never are.
  k.lockstep_tpdo_wait = b.bus.lockstep_set ? b.bus.lockstep : b.virtual_drives;
  k.safe_stop_confirm_s = b.bus.safe_stop_confirm_s;
  k.statusword_cyclic = b.bus.pdo_layout == config::PdoLayout::kStatuswordCyclic;
  k.bitrate_bps = b.bus.bitrate_bit_s;
  k.max_bus_load = b.bus.max_load;
  // Only `aslpd plant --protocol cia402` has the simulation-reset object 0x2F00 (a return
  // move clears it again in BackendHolder::open).
  k.simulation_reset = b.virtual_drives;
  k.clear_faults = b.clear_faults;
  k.follows_command_syncs = b.follows_command_syncs;
  for (int i = 0; i < c.joint_count() && i < cia402::kMaxDrives; ++i) {
    const config::JointConfig& j = c.joints[static_cast<std::size_t>(i)];
    cia402::DriveConfig& d = k.drive[i];
    d.node_id = static_cast<std::uint8_t>(j.node_id);
    d.scale.increments_per_rev = static_cast<double>(j.encoder_counts_per_rev);
    d.scale.velocity_units_per_rev_s = static_cast<double>(
        j.velocity_units_per_rev_s != 0 ? j.velocity_units_per_rev_s : j.encoder_counts_per_rev);
    d.scale.gear_ratio = j.gear_ratio;
    d.scale.rated_torque_mNm = 1e3 * j.motor_rated_torque_Nm;
    d.scale.sign = j.sign;
    d.scale.position_offset_rad = j.offset_rad;
    d.max_torque_Nm = j.max_torque_Nm;
    d.max_velocity_rad_s = j.max_velocity_rad_s;
    // The drive checks positions against the controller's position guards where given.
    if (std::isfinite(j.limits.min_position_rad)) d.min_position_rad = j.limits.min_position_rad;
    if (std::isfinite(j.limits.max_position_rad)) d.max_position_rad = j.limits.max_position_rad;
    d.sdo_timeout_s = j.sdo_timeout_s;
    d.sdo_retries = j.sdo_retries;
    d.boot_timeout_s = j.boot_timeout_s;
    d.heartbeat_timeout_s = j.heartbeat_timeout_s;
    d.state_timeout_s = j.state_timeout_s;
    d.reaction = j.safe_stop == config::SafeStop::kQuickStop
                     ? cia402::SafeStopReaction::kQuickStop
                     : cia402::SafeStopReaction::kDisableVoltage;
    d.quick_stop_option = static_cast<std::int16_t>(j.quick_stop_option);
    d.abort_connection_option = static_cast<std::int16_t>(j.abort_connection_option);
    d.shutdown_option = static_cast<std::int16_t>(j.shutdown_option);
    d.disable_operation_option = static_cast<std::int16_t>(j.disable_operation_option);
    d.fault_reaction_option = static_cast<std::int16_t>(j.fault_reaction_option);
    d.coast_allowed = j.coast_allowed;
    d.sync_window_us = static_cast<std::uint32_t>(j.sync_window_us);
    d.follows_command_bit = j.follows_command_bit;
    d.velocity_from_position = j.velocity_from_position;
    d.scale_from_drive = j.scale_from_drive;
    d.brake_control = j.brake_control;
    d.brake_release_s = j.brake_release_s;
    d.brake_apply_s = j.brake_apply_s;
  }
  // task.between_iterations.mode: return-move: no reset, no 0x2F00 (BackendSpec::real_arm).
  s.real_arm = c.task.between_iterations.mode == config::BetweenIterations::kReturnMove;
  return s;
}

// task.between_iterations (mode return-move) as the return move's settings; the per-joint
// lists are complete after loading (the paper arm's defaults filled in for two joints).
inline tools::ReturnMoveSpec return_move_spec(const config::Config& c) {
  const config::BetweenIterationsConfig& b = c.task.between_iterations;
  tools::ReturnMoveSpec s{};
  s.gravity = b.gravity_compensation;
  s.max_velocity_rad_s = b.max_velocity_rad_s;
  s.max_acceleration_rad_s2 = b.max_acceleration_rad_s2;
  s.position_tolerance_rad = b.position_tolerance_rad;
  s.velocity_tolerance_rad_s = b.velocity_tolerance_rad_s;
  s.settle_s = b.settle_s;
  s.timeout_s = b.timeout_s;
  s.max_error_rad = b.max_error_rad;
  s.kp_Nm_per_rad = b.kp_Nm_per_rad;
  s.kd_Nm_s_per_rad = b.kd_Nm_s_per_rad;
  s.max_torque_Nm = b.max_torque_Nm;
  return s;
}

}  // namespace aslpd::cli
