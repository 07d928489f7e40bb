// From the configuration file to the CiA 402 master's configuration (tools/aslpd
// config_backend.hpp), in memory: the example for drives must configure the drives exactly
// as `reproduce serial --backend cia402` does (paper_cia402_config(), written separately in
// C++), and the unit conversions of the file's keys are checked by hand.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "aslpd/config/config.hpp"
#include "config_backend.hpp"
#include "serial_study.hpp"

namespace {

aslpd::config::LoadResult load_example() {
  return aslpd::config::load_config(std::string(ASLPD_SOURCE_DIR) +
                                    "/examples/paper-serial-cia402.yaml");
}

TEST(ConfigBackend, TheDrivesExampleIsTheDriveConfigurationOfReproduceSerial) {
  const aslpd::config::LoadResult res = load_example();
  ASSERT_TRUE(res.ok());
  const aslpd::tools::BackendSpec spec = aslpd::cli::backend_spec(res.config);
  EXPECT_EQ(spec.backend, aslpd::tools::Backend::kCia402);
  EXPECT_EQ(spec.iface, "vcan0");
  const aslpd::cia402::Cia402Config& a = spec.cia402;
  const aslpd::cia402::Cia402Config b = aslpd::tools::paper_cia402_config();
  EXPECT_EQ(a.drives, b.drives);
  EXPECT_EQ(a.master_node_id, b.master_node_id);
  EXPECT_EQ(a.master_heartbeat_period_s, b.master_heartbeat_period_s);
  EXPECT_EQ(a.drive_heartbeat_period_s, b.drive_heartbeat_period_s);
  EXPECT_EQ(a.master_heartbeat_timeout_s, b.master_heartbeat_timeout_s);
  EXPECT_EQ(a.rpdo_timeout_s, b.rpdo_timeout_s);
  EXPECT_EQ(a.tpdo_timeout_s, b.tpdo_timeout_s);
  EXPECT_EQ(a.safe_stop_confirm_s, b.safe_stop_confirm_s);
  EXPECT_EQ(a.statusword_cyclic, b.statusword_cyclic);
  EXPECT_EQ(a.bitrate_bps, b.bitrate_bps);
  EXPECT_EQ(a.max_bus_load, b.max_bus_load);
  EXPECT_EQ(a.simulation_reset, b.simulation_reset);
  for (int i = 0; i < 2; ++i) {
    const aslpd::cia402::DriveConfig& x = a.drive[i];
    const aslpd::cia402::DriveConfig& y = b.drive[i];
    EXPECT_EQ(x.node_id, y.node_id) << i;
    EXPECT_EQ(x.scale.increments_per_rev, y.scale.increments_per_rev) << i;
    EXPECT_EQ(x.scale.velocity_units_per_rev_s, y.scale.velocity_units_per_rev_s) << i;
    EXPECT_EQ(x.scale.gear_ratio, y.scale.gear_ratio) << i;
    EXPECT_EQ(x.scale.rated_torque_mNm, y.scale.rated_torque_mNm) << i;
    EXPECT_EQ(x.scale.sign, y.scale.sign) << i;
    EXPECT_EQ(x.scale.position_offset_rad, y.scale.position_offset_rad) << i;
    EXPECT_EQ(x.max_torque_Nm, y.max_torque_Nm) << i;
    EXPECT_EQ(x.max_velocity_rad_s, y.max_velocity_rad_s) << i;
    EXPECT_EQ(x.min_position_rad, y.min_position_rad) << i;
    EXPECT_EQ(x.max_position_rad, y.max_position_rad) << i;
    EXPECT_EQ(x.sdo_timeout_s, y.sdo_timeout_s) << i;
    EXPECT_EQ(x.sdo_retries, y.sdo_retries) << i;
    EXPECT_EQ(x.boot_timeout_s, y.boot_timeout_s) << i;
    EXPECT_EQ(x.heartbeat_timeout_s, y.heartbeat_timeout_s) << i;
    EXPECT_EQ(x.state_timeout_s, y.state_timeout_s) << i;
    EXPECT_EQ(x.reaction, y.reaction) << i;
    EXPECT_EQ(x.quick_stop_option, y.quick_stop_option) << i;
    EXPECT_EQ(x.abort_connection_option, y.abort_connection_option) << i;
    EXPECT_EQ(x.velocity_from_position, y.velocity_from_position) << i;
  }
}

// The real-arm example (examples/paper-serial-cia402-real-arm.yaml) against the values
// written in it, literally: the drives with their brakes, no simulation reset, the task's
// run-up/run-out and the return move.
TEST(ConfigBackend, TheRealArmExampleMapsToItsDrivesBrakesAndReturnMove) {
  const aslpd::config::LoadResult res = aslpd::config::load_config(
      std::string(ASLPD_SOURCE_DIR) + "/examples/paper-serial-cia402-real-arm.yaml");
  ASSERT_TRUE(res.ok());
  const aslpd::config::Config& c = res.config;
  EXPECT_FALSE(c.backend.virtual_drives);
  EXPECT_EQ(c.task.rate_hz, 1000.0);
  EXPECT_EQ(c.task.iterations, 9);
  EXPECT_EQ(c.task.pacing, aslpd::Pacing::kPaced);
  EXPECT_EQ(c.task.run_up_s, 1.0);
  EXPECT_EQ(c.task.run_out_s, 1.0);
  EXPECT_EQ(c.task.between_iterations.mode, aslpd::config::BetweenIterations::kReturnMove);

  const aslpd::tools::BackendSpec spec = aslpd::cli::backend_spec(c);
  EXPECT_EQ(spec.backend, aslpd::tools::Backend::kCia402);
  EXPECT_EQ(spec.iface, "vcan0");
  EXPECT_TRUE(spec.real_arm);  // BackendHolder::open then clears simulation_reset: no 0x2F00
  const aslpd::cia402::Cia402Config& k = spec.cia402;
  EXPECT_EQ(k.drives, 2);
  EXPECT_EQ(k.master_node_id, 127);
  EXPECT_EQ(k.rpdo_timeout_s, 2.0);
  EXPECT_EQ(k.tpdo_timeout_s, 1.0);
  EXPECT_EQ(k.master_heartbeat_timeout_s, 3.0);
  EXPECT_FALSE(k.statusword_cyclic);
  const double min_q[2] = {-2.8, -1.5};
  for (int i = 0; i < 2; ++i) {
    const aslpd::cia402::DriveConfig& d = k.drive[i];
    EXPECT_EQ(d.node_id, i + 1) << i;
    EXPECT_EQ(d.scale.increments_per_rev, 1048576.0) << i;
    EXPECT_EQ(d.scale.velocity_units_per_rev_s, 1048576.0) << i;
    EXPECT_EQ(d.scale.rated_torque_mNm, 200000.0) << i;
    EXPECT_EQ(d.max_torque_Nm, 600.0) << i;
    EXPECT_EQ(d.max_velocity_rad_s, 8.0) << i;
    EXPECT_EQ(d.min_position_rad, min_q[i]) << i;
    EXPECT_EQ(d.max_position_rad, 1.5) << i;
    EXPECT_EQ(d.heartbeat_timeout_s, 3.0) << i;
    EXPECT_EQ(d.reaction, aslpd::cia402::SafeStopReaction::kQuickStop) << i;
    EXPECT_TRUE(d.brake_control) << i;
    EXPECT_EQ(d.brake_release_s, 0.08) << i;  // not the HAL default (0.05)
    EXPECT_EQ(d.brake_apply_s, 0.04) << i;
  }

  const aslpd::tools::ReturnMoveSpec m = aslpd::cli::return_move_spec(c);
  EXPECT_TRUE(m.gravity);
  EXPECT_EQ(m.max_velocity_rad_s, 1.0);
  EXPECT_EQ(m.max_acceleration_rad_s2, 4.0);
  EXPECT_EQ(m.position_tolerance_rad, 0.002);
  EXPECT_EQ(m.velocity_tolerance_rad_s, 0.01);
  EXPECT_EQ(m.settle_s, 0.2);
  EXPECT_EQ(m.timeout_s, 15.0);
  EXPECT_EQ(m.max_error_rad, 0.5);
  EXPECT_EQ(m.kp_Nm_per_rad, (std::vector<double>{400.0, 200.0}));
  EXPECT_EQ(m.kd_Nm_s_per_rad, (std::vector<double>{80.0, 40.0}));
  EXPECT_EQ(m.max_torque_Nm, (std::vector<double>{500.0, 500.0}));

  // The example's return move is `reproduce serial --return-move`'s (the HIL test compares
  // their iterations.csv): the study's defaults give the same settings.
  aslpd::tools::SerialStudyConfig study{};
  study.return_move = true;
  const aslpd::tools::ReturnMoveSpec r = aslpd::tools::return_move_spec(study);
  EXPECT_EQ(r.gravity, m.gravity);
  EXPECT_EQ(r.max_velocity_rad_s, m.max_velocity_rad_s);
  EXPECT_EQ(r.max_acceleration_rad_s2, m.max_acceleration_rad_s2);
  EXPECT_EQ(r.position_tolerance_rad, m.position_tolerance_rad);
  EXPECT_EQ(r.velocity_tolerance_rad_s, m.velocity_tolerance_rad_s);
  EXPECT_EQ(r.settle_s, m.settle_s);
  EXPECT_EQ(r.timeout_s, m.timeout_s);
  EXPECT_EQ(r.max_error_rad, m.max_error_rad);
  EXPECT_EQ(r.kp_Nm_per_rad, m.kp_Nm_per_rad);
  EXPECT_EQ(r.kd_Nm_s_per_rad, m.kd_Nm_s_per_rad);
  EXPECT_EQ(r.max_torque_Nm, m.max_torque_Nm);
}

// The virtual-drives example keeps their simulation reset; nothing of the real arm.
TEST(ConfigBackend, TheVirtualDrivesExampleKeepsTheirReset) {
  const aslpd::config::LoadResult res = load_example();
  ASSERT_TRUE(res.ok());
  EXPECT_TRUE(res.config.backend.virtual_drives);
  EXPECT_EQ(res.config.task.between_iterations.mode, aslpd::config::BetweenIterations::kReset);
  const aslpd::tools::BackendSpec spec = aslpd::cli::backend_spec(res.config);
  EXPECT_FALSE(spec.real_arm);
  EXPECT_TRUE(spec.cia402.simulation_reset);
  EXPECT_FALSE(spec.cia402.drive[0].brake_control);
}

TEST(ConfigBackend, UnitsAndDefaultsOfTheDriveKeys) {
  std::string text = R"(format_version: 1
backend:
  kind: cia402
  virtual_drives: true
  bus: { interface: can1, pdo_layout: statusword-cyclic, max_load: 0.9 }
joints:
  - { node_id: 5, encoder_counts_per_rev: 4096, gear_ratio: 50, sign: -1, offset_rad: 0.25,
      motor_rated_torque_Nm: 0.64, max_torque_Nm: 30, velocity_units_per_rev_s: 60,
      safe_stop: disable-voltage, velocity_from_position: true, scale_from_drive: true }
  - { node_id: 6, encoder_counts_per_rev: 131072, motor_rated_torque_Nm: 2.5, max_torque_Nm: 2 }
controller: {kp0_Nm_per_rad: [20, 10], kd0_Nm_s_per_rad: [20, 10], schedule: {kind: paper},
  limits: [{min_position_rad: -1.5, max_position_rad: 2.0}, {}]}
task: {reference: {kind: paper-serial}, rate_hz: 500, iterations: 2}
)";
  const aslpd::config::LoadResult res = aslpd::config::load_config_text(text, "u.yaml");
  ASSERT_TRUE(res.ok());
  const aslpd::tools::BackendSpec spec = aslpd::cli::backend_spec(res.config);
  EXPECT_EQ(spec.iface, "can1");
  const aslpd::cia402::Cia402Config& k = spec.cia402;
  EXPECT_TRUE(k.statusword_cyclic);
  EXPECT_EQ(k.max_bus_load, 0.9);
  EXPECT_EQ(k.bitrate_bps, 1e6);  // the cia402 default
  const aslpd::cia402::DriveConfig& d = k.drive[0];
  EXPECT_EQ(d.node_id, 5);
  EXPECT_EQ(d.scale.increments_per_rev, 4096.0);
  EXPECT_EQ(d.scale.velocity_units_per_rev_s, 60.0);  // 0x606C in rpm
  EXPECT_EQ(d.scale.gear_ratio, 50.0);
  EXPECT_EQ(d.scale.sign, -1);
  EXPECT_EQ(d.scale.position_offset_rad, 0.25);
  EXPECT_EQ(d.scale.rated_torque_mNm, 640.0);  // 0.64 N m = 640 mN m (0x6076)
  EXPECT_EQ(d.max_torque_Nm, 30.0);
  EXPECT_EQ(d.min_position_rad, -1.5);  // the controller's position guards
  EXPECT_EQ(d.max_position_rad, 2.0);
  EXPECT_EQ(d.reaction, aslpd::cia402::SafeStopReaction::kDisableVoltage);
  EXPECT_TRUE(d.velocity_from_position);
  EXPECT_TRUE(d.scale_from_drive);
  EXPECT_TRUE(k.simulation_reset);  // virtual_drives: true
  const aslpd::cia402::DriveConfig& e = k.drive[1];
  EXPECT_FALSE(e.scale_from_drive);  // the default: the drive must match the file
  EXPECT_EQ(e.scale.velocity_units_per_rev_s, 131072.0);  // absent: increments/s
  EXPECT_EQ(e.scale.gear_ratio, 1.0);
  EXPECT_EQ(e.scale.rated_torque_mNm, 2500.0);
  EXPECT_EQ(e.max_velocity_rad_s, 20.0);  // hal/cia402's defaults where the file says nothing
  EXPECT_EQ(e.sdo_timeout_s, 1.0);
  EXPECT_EQ(e.sdo_retries, 2);
  EXPECT_EQ(e.quick_stop_option, 2);
  EXPECT_EQ(e.abort_connection_option, 1);
  EXPECT_EQ(e.reaction, aslpd::cia402::SafeStopReaction::kQuickStop);
  EXPECT_EQ(e.min_position_rad, -1e9);  // no guard: the drive's wide default
  // A torque step of the second drive: 2.5 N m rated x 1 per mille = 2.5 mN m.
  EXPECT_DOUBLE_EQ(e.scale.torque_lsb_Nm(), 0.0025);
}

}  // namespace
