// The configuration keys of the CiA 402 master's safety policies (issue 14): read as written
// into the master's configuration (tools/aslpd config_backend.hpp), their defaults equal to
// hal/cia402's, and the refusals of coast (0 in 0x605A / 0x605E) without coast_allowed.
#include <gtest/gtest.h>

#include <string>

#include "aslpd/config/config.hpp"
#include "config_backend.hpp"

namespace {

using aslpd::config::LoadResult;

// Two drives at 500 Hz on a real arm; `backend_extra` goes into backend:, `joint2` replaces
// the second joint's closing brace.
std::string file(const std::string& backend_extra, const std::string& joint2) {
  return "format_version: 1\n"
         "backend:\n"
         "  kind: cia402\n" +
         backend_extra +
         "  bus: { interface: can0, bitrate_bit_s: 1000000, max_load: 0.6 }\n"
         "joints:\n"
         "  - { name: j1, node_id: 1, encoder_counts_per_rev: 524288, gear_ratio: 100, "
         "motor_rated_torque_Nm: 1.0, max_torque_Nm: 150 }\n"
         "  - { name: j2, node_id: 2, encoder_counts_per_rev: 524288, gear_ratio: 100, "
         "motor_rated_torque_Nm: 0.5, max_torque_Nm: 40" +
         joint2 +
         " }\n"
         "controller:\n"
         "  kp0_Nm_per_rad: [20, 10]\n"
         "  kd0_Nm_s_per_rad: [20, 10]\n"
         "  schedule: { kind: paper, cap: 16 }\n"
         "task:\n"
         "  reference: { kind: paper-serial }\n"
         "  rate_hz: 500\n"
         "  iterations: 9\n"
         "  run_up_s: 1.0\n"
         "  between_iterations: { mode: return-move, gravity_compensation: false, "
         "max_torque_Nm: [100, 30] }\n"
         "  gravity_model: none\n";
}

std::string dump(const LoadResult& r) {
  std::string s;
  for (const auto& d : r.diagnostics) s += "  " + d.format() + "\n";
  return s;
}

LoadResult load(const std::string& text) {
  return aslpd::config::load_config_text(text, "cfg.yaml", ::testing::TempDir());
}

TEST(ConfigSafety, DefaultsAreTheMastersAndSafeForAnArmInGravity) {
  const LoadResult r = load(file("", ""));
  ASSERT_TRUE(r.ok()) << dump(r);
  const aslpd::cia402::Cia402Config k = aslpd::cli::backend_spec(r.config).cia402;
  const aslpd::cia402::Cia402Config hal{};
  EXPECT_EQ(k.clear_faults, hal.clear_faults);
  EXPECT_FALSE(k.clear_faults);
  EXPECT_EQ(k.follows_command_syncs, hal.follows_command_syncs);
  for (int i = 0; i < 2; ++i) {
    const aslpd::cia402::DriveConfig& d = k.drive[i];
    EXPECT_EQ(d.quick_stop_option, 2);
    EXPECT_EQ(d.shutdown_option, hal.drive[i].shutdown_option);
    EXPECT_EQ(d.shutdown_option, 1);
    EXPECT_EQ(d.disable_operation_option, 1);
    EXPECT_EQ(d.fault_reaction_option, 2);
    EXPECT_FALSE(d.coast_allowed);
    EXPECT_EQ(d.sync_window_us, 0u);
    EXPECT_TRUE(d.follows_command_bit);
  }
}

TEST(ConfigSafety, KeysReadAsWritten) {
  const LoadResult r =
      load(file("  clear_faults: true\n  follows_command_syncs: 12\n",
                ", shutdown_option: 0, disable_operation_option: 0, fault_reaction_option: 1, "
                "sync_window_us: 2500, follows_command_bit: false"));
  ASSERT_TRUE(r.ok()) << dump(r);
  const aslpd::cia402::Cia402Config k = aslpd::cli::backend_spec(r.config).cia402;
  EXPECT_TRUE(k.clear_faults);
  EXPECT_EQ(k.follows_command_syncs, 12);
  const aslpd::cia402::DriveConfig& d = k.drive[1];
  EXPECT_EQ(d.shutdown_option, 0);
  EXPECT_EQ(d.disable_operation_option, 0);
  EXPECT_EQ(d.fault_reaction_option, 1);
  EXPECT_EQ(d.sync_window_us, 2500u);
  EXPECT_FALSE(d.follows_command_bit);
  EXPECT_TRUE(k.drive[0].follows_command_bit);  // per drive
}

TEST(ConfigSafety, CoastIsRefusedUnlessAllowed) {
  for (const char* key : {"quick_stop_option", "fault_reaction_option"}) {
    const LoadResult bad = load(file("", std::string(", ") + key + ": 0"));
    ASSERT_FALSE(bad.ok()) << key;
    EXPECT_NE(dump(bad).find(std::string("joints[1].") + key), std::string::npos) << dump(bad);
    EXPECT_NE(dump(bad).find("motor free to rotate"), std::string::npos) << dump(bad);
    const LoadResult ok = load(file("", std::string(", ") + key + ": 0, coast_allowed: true"));
    EXPECT_TRUE(ok.ok()) << dump(ok);
  }
  EXPECT_FALSE(load(file("", ", fault_reaction_option: 5")).ok());
  EXPECT_FALSE(load(file("", ", shutdown_option: 2")).ok());
}

TEST(ConfigSafety, KeysBelongToTheCia402BackendOnly) {
  std::string f = file("  clear_faults: true\n", "");
  const std::string::size_type at = f.find("kind: cia402");
  f.replace(at, 12, "kind: sim-can");
  const LoadResult r = load(f);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(dump(r).find("backend.clear_faults"), std::string::npos) << dump(r);
}

}  // namespace
