// Table-driven validation: each malformed configuration is a valid base file
// with a few lines replaced, and must be refused with a diagnostic naming the
// exact key path and line. The bases themselves must load cleanly (else every
// case would pass for the wrong reason).
#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "aslpd/config/config.hpp"

namespace {

using aslpd::config::Diagnostic;
using aslpd::config::LoadResult;

// Line numbers matter: the table below refers to them.
const char* const kSerial[] = {
    "format_version: 1",                                               // 1
    "backend:",                                                        // 2
    "  kind: in-process",                                              // 3
    "  plant: serial-arm",                                             // 4
    "  disturbance_scale: 1.0",                                        // 5
    "  substeps: 1",                                                   // 6
    "  actuation_delay_ticks: 0",                                      // 7
    "joints:",                                                         // 8
    "  - name: shoulder",                                              // 9
    "    max_torque_Nm: 2000",                                         // 10
    "  - name: elbow",                                                 // 11
    "    max_torque_Nm: 2000",                                         // 12
    "controller:",                                                     // 13
    "  kp0_Nm_per_rad: [20, 10]",                                      // 14
    "  kd0_Nm_s_per_rad: [20, 10]",                                    // 15
    "  schedule:",                                                     // 16
    "    kind: paper",                                                 // 17
    "  feedforward: true",                                             // 18
    "  limits:",                                                       // 19
    "    - { max_abs_error_rad: 3.0, max_abs_velocity_rad_s: 50.0 }",  // 20
    "    - { max_abs_error_rad: 3.0, max_abs_velocity_rad_s: 50.0 }",  // 21
    "task:",                                                           // 22
    "  reference:",                                                    // 23
    "    kind: paper-serial",                                          // 24
    "  rate_hz: 4000",                                                 // 25
    "  iterations: 9",                                                 // 26
    "logging:",                                                        // 27
    "  out_dir: out/x",                                                // 28
    "  trace_iterations: [0, 6, 8]",                                   // 29
};

// Two CiA 402 drives at 500 Hz: 665 bits per cycle, 33 % of 1 Mbit/s.
const char* const kCan[] = {
    "format_version: 1",           // 1
    "backend:",                    // 2
    "  kind: cia402",              // 3
    "  bus:",                      // 4
    "    interface: can0",         // 5
    "    bitrate_bit_s: 1000000",  // 6
    "    max_load: 0.6",           // 7
    "joints:",                     // 8
    "  - { name: j1, node_id: 1, encoder_counts_per_rev: 524288, gear_ratio: 100, "
    "motor_rated_torque_Nm: 1.0, max_torque_Nm: 150 }",  // 9
    "  - { name: j2, node_id: 2, encoder_counts_per_rev: 524288, gear_ratio: 100, "
    "motor_rated_torque_Nm: 0.5, max_torque_Nm: 40 }",  // 10
    "controller:",                                      // 11
    "  kp0_Nm_per_rad: [20, 10]",                       // 12
    "  kd0_Nm_s_per_rad: [20, 10]",                     // 13
    // A real arm: beta capped (issue 14), here explicitly; no gravity model (line 21).
    "  schedule: { kind: paper, cap: 16 }",             // 14
    "task:",                                            // 15
    "  reference: { kind: paper-serial }",              // 16
    "  rate_hz: 500",                                   // 17
    "  iterations: 9",                                  // 18
    // Real drives: no simulation reset between iterations, a return move from rest.
    "  run_up_s: 1.0",  // 19
    "  between_iterations: { mode: return-move, gravity_compensation: false, "
    "max_torque_Nm: [100, 30] }",  // 20
    "  gravity_model: none",       // 21
};

// Line 9 of kCan without its closing brace, to append drive keys to.
#define J1                                                                        \
  "  - { name: j1, node_id: 1, encoder_counts_per_rev: 524288, gear_ratio: 100, " \
  "motor_rated_torque_Nm: 1.0, max_torque_Nm: 150"

struct Edit {
  int line;          // 1-based line of the base to replace
  const char* text;  // its replacement (may hold several lines, or be empty)
};

struct Case {
  const char* name;
  bool can;  // base: kCan instead of kSerial
  std::vector<Edit> edits;
  const char* key;
  int line;
};

// gtest prints the case by name, not as bytes.
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.name;
}

template <std::size_t N>
std::string build(const char* const (&base)[N], const std::vector<Edit>& edits) {
  std::ostringstream out;
  for (std::size_t i = 0; i < N; ++i) {
    const char* line = base[i];
    for (const Edit& e : edits) {
      if (e.line == static_cast<int>(i + 1)) line = e.text;
    }
    out << line << "\n";
  }
  return out.str();
}

std::string dump(const LoadResult& r) {
  std::string s;
  for (const Diagnostic& d : r.diagnostics) s += "  " + d.format() + "\n";
  return s;
}

LoadResult load(const std::string& text) {
  return aslpd::config::load_config_text(text, "cfg.yaml", ::testing::TempDir());
}

TEST(ConfigBase, BothBasesAreValid) {
  const LoadResult a = load(build(kSerial, {}));
  EXPECT_TRUE(a.ok()) << dump(a);
  EXPECT_EQ(a.config.joint_count(), 2);
  EXPECT_EQ(a.config.task.rate_hz, 4000.0);
  const LoadResult b = load(build(kCan, {}));
  EXPECT_TRUE(b.ok()) << dump(b);
  EXPECT_DOUBLE_EQ(aslpd::config::bus_bits_per_cycle(b.config), 665.0);  // issue 5's figure
}

class Malformed : public ::testing::TestWithParam<Case> {};

TEST_P(Malformed, RefusedNamingKeyAndLine) {
  const Case& c = GetParam();
  const LoadResult r = load(c.can ? build(kCan, c.edits) : build(kSerial, c.edits));
  ASSERT_FALSE(r.ok()) << c.name << ": accepted";
  bool found = false;
  for (const Diagnostic& d : r.diagnostics) {
    if (!d.warning && d.key == c.key && d.line == c.line) {
      found = true;
      // The printed form carries file:line:column and the key.
      EXPECT_NE(d.format().find("cfg.yaml:" + std::to_string(c.line) + ":"), std::string::npos);
      EXPECT_NE(d.format().find(c.key), std::string::npos);
      EXPECT_FALSE(d.message.empty());
    }
  }
  EXPECT_TRUE(found) << c.name << ": no error for key '" << c.key << "' at line " << c.line
                     << "; got:\n"
                     << dump(r);
}

const std::vector<Case> kCases = {
    {"rate not a number", false, {{25, "  rate_hz: fast"}}, "task.rate_hz", 25},
    {"rate quoted", false, {{25, "  rate_hz: \"4000\""}}, "task.rate_hz", 25},
    {"rate zero", false, {{25, "  rate_hz: 0"}}, "task.rate_hz", 25},
    {"rate negative", false, {{25, "  rate_hz: -5"}}, "task.rate_hz", 25},
    {"rate NaN", false, {{25, "  rate_hz: .nan"}}, "task.rate_hz", 25},
    {"rate above 100 kHz", false, {{25, "  rate_hz: 200000"}}, "task.rate_hz", 25},
    {"iterations fractional", false, {{26, "  iterations: 2.5"}}, "task.iterations", 26},
    {"iterations zero", false, {{26, "  iterations: 0"}}, "task.iterations", 26},
    {"iterations a list", false, {{26, "  iterations: [9]"}}, "task.iterations", 26},
    {"unknown top-level key",
     false,
     {{29, "  trace_iterations: [0, 6, 8]\nextra: 1"}},
     "extra",
     30},
    {"typo in a key", false, {{25, "  rate_Hz: 4000"}}, "task.rate_Hz", 25},
    {"typo leaves required key missing", false, {{25, "  rate_Hz: 4000"}}, "task.rate_hz", 23},
    {"missing kp0", false, {{14, ""}}, "controller.kp0_Nm_per_rad", 15},
    {"missing backend kind", false, {{3, ""}}, "backend.kind", 4},
    {"duplicate key in task",
     false,
     {{26, "  iterations: 9\n  iterations: 12"}},
     "task.iterations",
     27},
    {"duplicate top-level section",
     false,
     {{29, "  trace_iterations: [0]\nbackend: {kind: in-process}"}},
     "backend",
     30},
    {"duplicate key in a joint",
     false,
     {{10, "    max_torque_Nm: 2000\n    max_torque_Nm: 10"}},
     "joints[0].max_torque_Nm",
     11},
    {"duplicate key in a flow map",
     false,
     {{20, "    - { max_abs_error_rad: 3.0, max_abs_error_rad: 1.0 }"}},
     "controller.limits[0].max_abs_error_rad",
     20},
    {"negative gain",
     false,
     {{14, "  kp0_Nm_per_rad: [20, -1]"}},
     "controller.kp0_Nm_per_rad[1]",
     14},
    {"gain count differs from joints",
     false,
     {{14, "  kp0_Nm_per_rad: [20]"}},
     "controller.kp0_Nm_per_rad",
     14},
    {"gain list is a word",
     false,
     {{15, "  kd0_Nm_s_per_rad: twenty"}},
     "controller.kd0_Nm_s_per_rad",
     15},
    {"unknown schedule kind",
     false,
     {{17, "    kind: exponential"}},
     "controller.schedule.kind",
     17},
    {"schedule parameter of another kind",
     false,
     {{17, "    kind: paper\n    b: 2"}},
     "controller.schedule.b",
     18},
    {"linear schedule without slope",
     false,
     {{17, "    kind: linear\n    a: 1"}},
     "controller.schedule.b",
     17},
    {"geometric ratio below 1",
     false,
     {{17, "    kind: geometric\n    r: 0.5"}},
     "controller.schedule.r",
     18},
    {"cap below beta(0)",
     false,
     {{17, "    kind: paper\n    cap: 0.5"}},
     "controller.schedule.cap",
     18},
    {"yes is not a boolean", false, {{18, "  feedforward: yes"}}, "controller.feedforward", 18},
    {"limits for one joint only", false, {{21, ""}}, "controller.limits", 19},
    {"negative error bound",
     false,
     {{20, "    - { max_abs_error_rad: -3.0 }"}},
     "controller.limits[0].max_abs_error_rad",
     20},
    {"position bounds crossed",
     false,
     {{20, "    - { min_position_rad: 1.0, max_position_rad: -1.0 }"}},
     "controller.limits[0].max_position_rad",
     20},
    {"unknown backend", false, {{3, "  kind: ethercat"}}, "backend.kind", 3},
    {"bus on the in-process backend",
     false,
     {{7, "  actuation_delay_ticks: 0\n  bus: {interface: can0}"}},
     "backend.bus",
     8},
    {"delay beyond the delay line",
     false,
     {{7, "  actuation_delay_ticks: 9"}},
     "backend.actuation_delay_ticks",
     7},
    {"zero substeps", false, {{6, "  substeps: 0"}}, "backend.substeps", 6},
    {"three joints on a two-link arm",
     false,
     {{12, "    max_torque_Nm: 2000\n  - name: wrist"}},
     "joints",
     8},
    {"node id out of range",
     false,
     {{9, "  - name: shoulder\n    node_id: 200"}},
     "joints[0].node_id",
     10},
    {"duplicate node id (sim)",
     false,
     {{9, "  - name: shoulder\n    node_id: 3"}, {11, "  - name: elbow\n    node_id: 3"}},
     "joints[1].node_id",
     13},
    {"sign zero", false, {{10, "    max_torque_Nm: 2000\n    sign: 0"}}, "joints[0].sign", 11},
    {"negative torque limit",
     false,
     {{10, "    max_torque_Nm: -5"}},
     "joints[0].max_torque_Nm",
     10},
    {"unknown reference", false, {{24, "    kind: circle"}}, "task.reference.kind", 24},
    {"file key on the sinusoid",
     false,
     {{24, "    kind: paper-serial\n    file: x.csv"}},
     "task.reference.file",
     25},
    {"five-bar path on the serial arm",
     false,
     {{24, "    kind: fivebar-abc"}},
     "task.reference.kind",
     24},
    {"trace of an iteration not run",
     false,
     {{29, "  trace_iterations: [0, 6, 9]"}},
     "logging.trace_iterations[2]",
     29},
    {"format version from the future", false, {{1, "format_version: 2"}}, "format_version", 1},
    {"ramp longer than the task",
     false,
     {{29, "  trace_iterations: [0]\nprofile:\n  path: p.prof\n  ramp_in_s: 10"}},
     "profile.ramp_in_s",
     32},
    {"typo in the profile section",
     false,
     {{29, "  trace_iterations: [0]\nprofile:\n  path: p\n  laod: false"}},
     "profile.laod",
     32},
    {"iteration does not fit the feedforward capacity",
     false,
     {{18, "  feedforward: true\n  feedforward_capacity_ticks: 1000"}},
     "task.rate_hz",
     26},
    {"octal-looking integer is decimal, a float is refused",
     false,
     {{6, "  substeps: 1.0"}},
     "backend.substeps",
     6},
    // CiA 402 drives on a bus.
    {"rate too high for the bus", true, {{17, "  rate_hz: 4000"}}, "task.rate_hz", 17},
    {"duplicate node id",
     true,
     {{10,
       "  - { name: j2, node_id: 1, encoder_counts_per_rev: 524288, motor_rated_torque_Nm: 0.5, "
       "max_torque_Nm: 40 }"}},
     "joints[1].node_id",
     10},
    {"drive without node id",
     true,
     {{9,
       "  - { name: j1, encoder_counts_per_rev: 524288, motor_rated_torque_Nm: 1.0, max_torque_Nm: "
       "150 }"}},
     "joints[0].node_id",
     9},
    {"drive without a torque limit",
     true,
     {{9,
       "  - { name: j1, node_id: 1, encoder_counts_per_rev: 524288, motor_rated_torque_Nm: 1.0 }"}},
     "joints[0].max_torque_Nm",
     9},
    {"plant key on drives", true, {{3, "  kind: cia402\n  plant: serial-arm"}}, "backend.plant", 4},
    {"bus without interface", true, {{5, ""}}, "backend.bus.interface", 6},
    {"bus load share above 1", true, {{7, "    max_load: 1.5"}}, "backend.bus.max_load", 7},
    {"unknown PDO layout",
     true,
     {{7, "    max_load: 0.6\n    pdo_layout: fast"}},
     "backend.bus.pdo_layout",
     8},
    {"drives without a bus", true, {{4, ""}, {5, ""}, {6, ""}, {7, ""}}, "backend.bus", 3},
    // The drive settings of hal/cia402 (issue 5), per joint.
    {"SDO timeout zero", true, {{9, J1 ", sdo_timeout_s: 0 }"}}, "joints[0].sdo_timeout_s", 9},
    {"SDO retries negative", true, {{9, J1 ", sdo_retries: -1 }"}}, "joints[0].sdo_retries", 9},
    {"SDO retries fractional", true, {{9, J1 ", sdo_retries: 1.5 }"}}, "joints[0].sdo_retries", 9},
    {"heartbeat timeout quoted",
     true,
     {{9, J1 ", heartbeat_timeout_s: \"1\" }"}},
     "joints[0].heartbeat_timeout_s",
     9},
    {"boot timeout NaN", true, {{9, J1 ", boot_timeout_s: .nan }"}}, "joints[0].boot_timeout_s", 9},
    {"state timeout above a minute",
     true,
     {{9, J1 ", state_timeout_s: 1000 }"}},
     "joints[0].state_timeout_s",
     9},
    {"zero torque is not a safe stop",
     true,
     {{9, J1 ", safe_stop: zero-torque }"}},
     "joints[0].safe_stop",
     9},
    {"quick-stop option out of range",
     true,
     {{9, J1 ", quick_stop_option: 9 }"}},
     "joints[0].quick_stop_option",
     9},
    {"abort-connection option 'no action'",
     true,
     {{9, J1 ", abort_connection_option: 0 }"}},
     "joints[0].abort_connection_option",
     9},
    {"velocity units zero",
     true,
     {{9, J1 ", velocity_units_per_rev_s: 0 }"}},
     "joints[0].velocity_units_per_rev_s",
     9},
    {"velocity from position 'yes'",
     true,
     {{9, J1 ", velocity_from_position: yes }"}},
     "joints[0].velocity_from_position",
     9},
    {"scale from drive 'yes'",
     true,
     {{9, J1 ", scale_from_drive: yes }"}},
     "joints[0].scale_from_drive",
     9},
    {"negative drive velocity limit",
     true,
     {{9, J1 ", max_velocity_rad_s: -1 }"}},
     "joints[0].max_velocity_rad_s",
     9},
    {"typo in a drive key", true, {{9, J1 ", sdo_timout_s: 1 }"}}, "joints[0].sdo_timout_s", 9},
    // The drive's EDS (CiA 306): a path; the file itself is read with the cross-field rules.
    {"EDS not a path", true, {{9, J1 ", eds: [drive.eds] }"}}, "joints[0].eds", 9},
    {"EDS empty", true, {{9, J1 ", eds: \"\" }"}}, "joints[0].eds", 9},
    {"EDS file missing", true, {{9, J1 ", eds: no-such-drive.eds }"}}, "joints[0].eds", 9},
    {"EDS on the in-process plant",
     false,
     {{10, "    max_torque_Nm: 2000\n    eds: drive.eds"}},
     "joints[0].eds",
     11},
    {"drive setting on the in-process plant",
     false,
     {{10, "    max_torque_Nm: 2000\n    sdo_timeout_s: 1.0"}},
     "joints[0].sdo_timeout_s",
     11},
    // The master on the bus.
    {"node id is the master's",
     true,
     {{7, "    max_load: 0.6\n    master_node_id: 1"}},
     "joints[0].node_id",
     10},
    {"master node id zero",
     true,
     {{7, "    max_load: 0.6\n    master_node_id: 0"}},
     "backend.bus.master_node_id",
     8},
    {"RPDO timeout zero",
     true,
     {{7, "    max_load: 0.6\n    rpdo_timeout_s: 0"}},
     "backend.bus.rpdo_timeout_s",
     8},
    {"TPDO wait not shorter than the RPDO timer",
     true,
     {{7, "    max_load: 0.6\n    rpdo_timeout_s: 0.5\n    tpdo_timeout_s: 0.5"}},
     "backend.bus.tpdo_timeout_s",
     9},
    {"sim-can reply timeout on drives",
     true,
     {{7, "    max_load: 0.6\n    reply_timeout_s: 1"}},
     "backend.bus.reply_timeout_s",
     8},
    {"master watchdog on sim-can",
     false,
     {{3, "  kind: sim-can"}, {7, "  bus: { interface: vcan0, rpdo_timeout_s: 1.0 }"}},
     "backend.bus.rpdo_timeout_s",
     7},
    {"sim-can reply timeout zero",
     false,
     {{3, "  kind: sim-can"}, {7, "  bus: { interface: vcan0, reply_timeout_s: 0 }"}},
     "backend.bus.reply_timeout_s",
     7},
    // The robust variant (issue 6).
    {"robust is not a map",
     false,
     {{18, "  feedforward: true\n  robust: yes"}},
     "controller.robust",
     19},
    {"typo in a robust key",
     false,
     {{18, "  feedforward: true\n  robust:\n    q_fliter: false"}},
     "controller.robust.q_fliter",
     20},
    {"unknown gain-bound mode",
     false,
     {{18, "  feedforward: true\n  robust:\n    gain_bound: maybe"}},
     "controller.robust.gain_bound",
     20},
    {"bound safety zero",
     false,
     {{18, "  feedforward: true\n  robust:\n    bound_safety: 0"}},
     "controller.robust.bound_safety",
     20},
    {"bound safety above 1",
     false,
     {{18, "  feedforward: true\n  robust:\n    bound_safety: 1.5"}},
     "controller.robust.bound_safety",
     20},
    {"bound safety with the bound off",
     false,
     {{18, "  feedforward: true\n  robust:\n    gain_bound: off\n    bound_safety: 0.5"}},
     "controller.robust.bound_safety",
     21},
    {"odd Q-filter order",
     false,
     {{18, "  feedforward: true\n  robust:\n    q_filter_order: 3"}},
     "controller.robust.q_filter_order",
     20},
    {"Q-filter order above 8",
     false,
     {{18, "  feedforward: true\n  robust:\n    q_filter_order: 10"}},
     "controller.robust.q_filter_order",
     20},
    {"Q-filter cut-off zero",
     false,
     {{18, "  feedforward: true\n  robust:\n    q_filter_cutoff_hz: 0"}},
     "controller.robust.q_filter_cutoff_hz",
     20},
    {"Q-filter cut-off above Nyquist",
     false,
     {{18, "  feedforward: true\n  robust:\n    q_filter_cutoff_hz: 2000"}},
     "controller.robust.q_filter_cutoff_hz",
     20},
    {"Q-filter settings with the filter off",
     false,
     {{18, "  feedforward: true\n  robust:\n    q_filter: false\n    q_filter_order: 4"}},
     "controller.robust.q_filter_order",
     21},
    // Issue 14 on a real arm (kCan): beta bounded, the gravity model named and fitting.
    {"paper's unbounded schedule on a real arm, paper arm named",
     true,
     {{14, "  schedule: { kind: paper }"}, {21, "  gravity_model: serial-arm-paper"}},
     "controller.schedule.cap",
     14},
    {"paper's unbounded schedule on a real arm, no gravity model",
     true,
     {{14, "  schedule: { kind: paper }"}},
     "controller.schedule.cap",
     14},
    {"gravity model missing on a real arm", true, {{21, ""}}, "task.gravity_model", 15},
    {"gravity model unknown", true, {{21, "  gravity_model: ur5"}}, "task.gravity_model", 21},
    {"return move gravity compensation without a gravity model",
     true,
     {{20, "  between_iterations: { mode: return-move, max_torque_Nm: [100, 30] }"}},
     "task.between_iterations.gravity_compensation",
     20},
    {"paper arm's gravity on the in-process five-bar",
     false,
     {{4, "  plant: fivebar"},
      {24, "    kind: fivebar-abc"},
      {26, "  iterations: 9\n  gravity_model: serial-arm-paper"}},
     "task.gravity_model",
     27},
    {"gain bound on drives (no nominal model)",
     true,
     {{14, "  schedule: { kind: paper }\n  robust: { q_filter: true }"}},
     "controller.robust.gain_bound",
     15},
    {"gain bound on the five-bar (no nominal model)",
     false,
     {{4, "  plant: fivebar"},
      {24, "    kind: fivebar-abc"},
      {18, "  feedforward: true\n  robust:\n    gain_bound: refuse"}},
     "controller.robust.gain_bound",
     20},
    // A real arm between iterations: run-up, run-out, the return move (issue 5's keys).
    {"run-up negative", false, {{26, "  iterations: 9\n  run_up_s: -1"}}, "task.run_up_s", 27},
    {"run-out above a minute",
     false,
     {{26, "  iterations: 9\n  run_out_s: 61"}},
     "task.run_out_s",
     27},
    {"run-up quoted", false, {{26, "  iterations: 9\n  run_up_s: \"1\""}}, "task.run_up_s", 27},
    {"run-up does not fit the feedforward capacity",
     false,
     {{18, "  feedforward: true\n  feedforward_capacity_ticks: 21000"},
      {26, "  iterations: 9\n  run_up_s: 1"}},
     "task.rate_hz",
     26},
    {"unknown between-iterations mode",
     false,
     {{26, "  iterations: 9\n  run_up_s: 1\n  between_iterations: { mode: home }"}},
     "task.between_iterations.mode",
     28},
    {"between iterations without a mode",
     false,
     {{26, "  iterations: 9\n  run_up_s: 1\n  between_iterations: { timeout_s: 5 }"}},
     "task.between_iterations.mode",
     28},
    {"between iterations not a map",
     false,
     {{26, "  iterations: 9\n  between_iterations: return-move"}},
     "task.between_iterations",
     27},
    {"return move without a run-up",
     false,
     {{26, "  iterations: 9\n  between_iterations:\n    mode: return-move"}},
     "task.between_iterations.mode",
     28},
    {"return-move setting with mode reset",
     false,
     {{26, "  iterations: 9\n  between_iterations:\n    mode: reset\n    timeout_s: 5"}},
     "task.between_iterations.timeout_s",
     29},
    {"typo in a return-move key",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n    setle_s: "
       "1"}},
     "task.between_iterations.setle_s",
     30},
    {"duplicate return-move key",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    timeout_s: 5\n    timeout_s: 6"}},
     "task.between_iterations.timeout_s",
     31},
    {"return-move velocity zero",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    max_velocity_rad_s: 0"}},
     "task.between_iterations.max_velocity_rad_s",
     30},
    {"return-move acceleration NaN",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    max_acceleration_rad_s2: .nan"}},
     "task.between_iterations.max_acceleration_rad_s2",
     30},
    {"return-move tolerance above 1 rad",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    position_tolerance_rad: 2"}},
     "task.between_iterations.position_tolerance_rad",
     30},
    {"gravity compensation 'on'",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    gravity_compensation: on"}},
     "task.between_iterations.gravity_compensation",
     30},
    {"return gains for one joint",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    kp_Nm_per_rad: [400]"}},
     "task.between_iterations.kp_Nm_per_rad",
     30},
    {"negative return gain",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    kd_Nm_s_per_rad: [80, -1]"}},
     "task.between_iterations.kd_Nm_s_per_rad[1]",
     30},
    {"empty return torque list",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    max_torque_Nm: []"}},
     "task.between_iterations.max_torque_Nm",
     30},
    {"return torque above the joint's limit",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    max_torque_Nm: [3000, 500]"}},
     "task.between_iterations.max_torque_Nm[0]",
     30},
    {"return timeout not longer than the settle time",
     false,
     {{26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    settle_s: 2\n    timeout_s: 1"}},
     "task.between_iterations.timeout_s",
     31},
    {"return move on sim-can",
     false,
     {{3, "  kind: sim-can"},
      {7, "  bus: { interface: vcan0 }"},
      {26, "  iterations: 9\n  run_up_s: 1\n  between_iterations: { mode: return-move }"}},
     "task.between_iterations.mode",
     28},
    {"return move on the in-process five-bar",
     false,
     {{4, "  plant: fivebar"},
      {24, "    kind: fivebar-abc"},
      {26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations: { mode: return-move, "
       "gravity_compensation: false }"}},
     "task.between_iterations.mode",
     28},
    {"gravity compensation without the serial arm's model",
     false,
     {{4, "  plant: fivebar"},
      {24, "    kind: fivebar-abc"},
      {26,
       "  iterations: 9\n  run_up_s: 1\n  between_iterations:\n    mode: return-move\n"
       "    gravity_compensation: true"}},
     "task.between_iterations.gravity_compensation",
     30},
    {"virtual drives on the in-process plant",
     false,
     {{7, "  actuation_delay_ticks: 0\n  virtual_drives: true"}},
     "backend.virtual_drives",
     8},
    // ... on drives: no simulation reset unless the drives are said to be the virtual ones.
    {"reset (the default) on real drives",
     true,
     {{19, ""}, {20, ""}},
     "task.between_iterations.mode",
     15},
    {"explicit reset on real drives",
     true,
     {{20, "  between_iterations: { mode: reset }"}},
     "task.between_iterations.mode",
     20},
    {"virtual drives not a boolean",
     true,
     {{3, "  kind: cia402\n  virtual_drives: 1"}},
     "backend.virtual_drives",
     4},
    {"default return torque above the drive's limit",
     true,
     {{20, "  between_iterations: { mode: return-move, gravity_compensation: false }"}},
     "task.between_iterations.max_torque_Nm[0]",
     20},
    // The holding brake through 0x60FE (hal/cia402 DriveConfig), per drive.
    {"brake on the in-process plant",
     false,
     {{10, "    max_torque_Nm: 2000\n    brake: { control: true }"}},
     "joints[0].brake",
     11},
    {"brake without control",
     true,
     {{9, J1 ", brake: { release_s: 0.1 } }"}},
     "joints[0].brake.control",
     9},
    {"brake control 'yes'",
     true,
     {{9, J1 ", brake: { control: yes } }"}},
     "joints[0].brake.control",
     9},
    {"brake not a map", true, {{9, J1 ", brake: true }"}}, "joints[0].brake", 9},
    {"brake release negative",
     true,
     {{9, J1 ", brake: { control: true, release_s: -0.1 } }"}},
     "joints[0].brake.release_s",
     9},
    {"brake apply above 10 s",
     true,
     {{9, J1 ", brake: { control: true, apply_s: 11 } }"}},
     "joints[0].brake.apply_s",
     9},
    {"brake times with the drive's own brake logic",
     true,
     {{9, J1 ", brake: { control: false, apply_s: 0.1 } }"}},
     "joints[0].brake.apply_s",
     9},
    {"typo in a brake key",
     true,
     {{9, J1 ", brake: { control: true, relase_s: 0.1 } }"}},
     "joints[0].brake.relase_s",
     9},
    {"duplicate brake key",
     true,
     {{9, J1 ", brake: { control: true, control: false } }"}},
     "joints[0].brake.control",
     9},
    {"brake release not shorter than the RPDO timer",
     true,
     {{9, J1 ", brake: { control: true, release_s: 0.5 } }"}},
     "joints[0].brake.release_s",
     9},
    {"brake apply not shorter than the RPDO timer",
     true,
     {{7, "    max_load: 0.6\n    rpdo_timeout_s: 0.1\n    tpdo_timeout_s: 0.05"},
      {9, J1 ", brake: { control: true, apply_s: 0.1 } }"}},
     "joints[0].brake.apply_s",
     11},
};

INSTANTIATE_TEST_SUITE_P(Table, Malformed, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& p) {
                           std::string s = p.param.name;
                           for (char& ch : s)
                             ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
                           return s;
                         });

TEST(ConfigSyntax, YamlSyntaxErrorIsLocated) {
  const LoadResult r = load(build(kSerial, {{25, "  rate_hz: [4000"}}));
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.diagnostics.size(), 1u) << dump(r);
  EXPECT_GE(r.diagnostics[0].line, 25) << dump(r);
  EXPECT_NE(r.diagnostics[0].message.find("YAML syntax error"), std::string::npos);
}

TEST(ConfigAll, EveryProblemOfAFileIsReported) {
  const LoadResult r =
      load(build(kSerial, {{25, "  rate_hz: 0"}, {6, "  substeps: 0"}, {3, "  kind: x"}}));
  int errors = 0;
  for (const Diagnostic& d : r.diagnostics) errors += d.warning ? 0 : 1;
  EXPECT_EQ(errors, 3) << dump(r);
}

TEST(ConfigValues, ReadAsWritten) {
  const LoadResult r =
      load(build(kSerial, {{17, "    kind: linear\n    a: 1.5\n    b: 0.5\n    cap: 8"},
                           {5, "  disturbance_scale: 100"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  EXPECT_EQ(r.config.controller.schedule.kind, aslpd::ScheduleKind::kLinear);
  EXPECT_EQ(r.config.controller.schedule.a, 1.5);
  EXPECT_EQ(r.config.controller.schedule.b, 0.5);
  EXPECT_EQ(r.config.controller.schedule.cap, 8.0);
  EXPECT_EQ(r.config.backend.disturbance_scale, 100.0);
  EXPECT_EQ(r.config.joints[1].limits.max_abs_velocity_rad_s, 50.0);
  const aslpd::ControllerConfig cc = aslpd::config::to_controller_config(r.config);
  EXPECT_EQ(cc.kp0(1), 10.0);
  EXPECT_EQ(cc.limits[0].max_torque_Nm, 2000.0);
  EXPECT_EQ(cc.period_s, 1.0 / 4000.0);
}

// The master's cycle (issue 20): the TPDO window and the stale limit, read as written.
TEST(ConfigValues, TpdoWindowAndStaleLimitReadAsWritten) {
  const LoadResult r = load(build(
      kCan, {{7, "    max_load: 0.6\n    tpdo_window_s: 0.0004\n    stale_limit_cycles: 5"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  EXPECT_EQ(r.config.backend.bus.tpdo_window_s, 0.0004);
  EXPECT_EQ(r.config.backend.bus.stale_limit_cycles, 5);
  const LoadResult d = load(build(kCan, {{7, "    max_load: 0.6"}}));
  ASSERT_TRUE(d.ok()) << dump(d);
  EXPECT_EQ(d.config.backend.bus.tpdo_window_s, 0.0);  // half the period (hal/cia402)
  EXPECT_EQ(d.config.backend.bus.stale_limit_cycles, 3);
  EXPECT_FALSE(load(build(kCan, {{7, "    max_load: 0.6\n    stale_limit_cycles: 0"}})).ok());
}

TEST(ConfigValues, DriveAndMasterSettingsReadAsWritten) {
  const LoadResult r = load(build(
      kCan,
      {{7,
        "    max_load: 0.6\n    pdo_layout: statusword-event\n    rpdo_timeout_s: 2\n"
        "    tpdo_timeout_s: 1\n    master_node_id: 100\n    master_heartbeat_timeout_s: 3"},
       {10,
        "  - { name: j2, node_id: 2, encoder_counts_per_rev: 4096, motor_rated_torque_Nm: 0.5, "
        "max_torque_Nm: 40, velocity_units_per_rev_s: 60, velocity_from_position: true, "
        "scale_from_drive: true, "
        "max_velocity_rad_s: 7.5, sdo_timeout_s: 2.5, sdo_retries: 4, boot_timeout_s: 9, "
        "heartbeat_timeout_s: 0.75, state_timeout_s: 1.25, safe_stop: disable-voltage, "
        "quick_stop_option: 6, abort_connection_option: 3 }"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  const aslpd::config::BusConfig& b = r.config.backend.bus;
  EXPECT_EQ(b.pdo_layout, aslpd::config::PdoLayout::kStatuswordEvent);
  EXPECT_EQ(b.rpdo_timeout_s, 2.0);
  EXPECT_EQ(b.tpdo_timeout_s, 1.0);
  EXPECT_EQ(b.master_node_id, 100);
  EXPECT_EQ(b.master_heartbeat_timeout_s, 3.0);
  EXPECT_EQ(b.drive_heartbeat_period_s, 0.1);  // default, hal/cia402's
  const aslpd::config::JointConfig& j = r.config.joints[1];
  EXPECT_EQ(j.velocity_units_per_rev_s, 60);
  EXPECT_TRUE(j.velocity_from_position);
  EXPECT_TRUE(j.scale_from_drive);
  EXPECT_FALSE(r.config.joints[0].scale_from_drive);  // the default
  EXPECT_EQ(j.max_velocity_rad_s, 7.5);
  EXPECT_EQ(j.sdo_timeout_s, 2.5);
  EXPECT_EQ(j.sdo_retries, 4);
  EXPECT_EQ(j.boot_timeout_s, 9.0);
  EXPECT_EQ(j.heartbeat_timeout_s, 0.75);
  EXPECT_EQ(j.state_timeout_s, 1.25);
  EXPECT_EQ(j.safe_stop, aslpd::config::SafeStop::kDisableVoltage);
  EXPECT_EQ(j.quick_stop_option, 6);
  EXPECT_EQ(j.abort_connection_option, 3);
  // Joint 1 keeps the drive defaults.
  EXPECT_EQ(r.config.joints[0].sdo_timeout_s, 1.0);
  EXPECT_EQ(r.config.joints[0].safe_stop, aslpd::config::SafeStop::kQuickStop);
}

TEST(ConfigValues, RobustSectionReadAsWritten) {
  const LoadResult off = load(build(kSerial, {}));
  ASSERT_TRUE(off.ok()) << dump(off);
  EXPECT_FALSE(off.config.controller.robust.enabled);  // absent: exactly the paper's law
  const LoadResult r = load(build(
      kSerial, {{18,
                 "  feedforward: true\n  robust:\n    gain_bound: refuse\n    bound_safety: 0.25\n"
                 "    q_filter_cutoff_hz: 35.5\n    q_filter_order: 6"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  const aslpd::config::RobustConfig& rb = r.config.controller.robust;
  EXPECT_TRUE(rb.enabled);
  EXPECT_EQ(rb.gain_bound, aslpd::config::GainBoundMode::kRefuse);
  EXPECT_EQ(rb.bound_safety, 0.25);
  EXPECT_TRUE(rb.q_filter);
  EXPECT_EQ(rb.q_filter_cutoff_hz, 35.5);
  EXPECT_EQ(rb.q_filter_order, 6);
  const LoadResult empty = load(build(kSerial, {{18, "  feedforward: true\n  robust: {}"}}));
  ASSERT_TRUE(empty.ok()) << dump(empty);
  EXPECT_TRUE(empty.config.controller.robust.enabled);  // the defaults of `--robust`
  EXPECT_EQ(empty.config.controller.robust.gain_bound, aslpd::config::GainBoundMode::kCap);
  EXPECT_EQ(empty.config.controller.robust.q_filter_cutoff_hz, 20.0);
  EXPECT_EQ(empty.config.controller.robust.q_filter_order, 2);
}

TEST(ConfigValues, RealArmKeysReadAsWritten) {
  const LoadResult r = load(build(
      kCan, {{9, J1 ", brake: { control: true, release_s: 0.125, apply_s: 0.25 } }"},
             {10,
              "  - { name: j2, node_id: 2, encoder_counts_per_rev: 524288, gear_ratio: 100, "
              "motor_rated_torque_Nm: 0.5, max_torque_Nm: 40, brake: { control: false } }"},
             {19, "  run_up_s: 1.5\n  run_out_s: 0.75"},
             {20,
              "  between_iterations:\n    mode: return-move\n    gravity_compensation: false\n"
              "    max_velocity_rad_s: 0.5\n    max_acceleration_rad_s2: 2.5\n"
              "    position_tolerance_rad: 0.001\n    velocity_tolerance_rad_s: 0.02\n"
              "    settle_s: 0.3\n    timeout_s: 20\n    max_error_rad: 0.25\n"
              "    kp_Nm_per_rad: [300, 150]\n    kd_Nm_s_per_rad: [60, 30]\n"
              "    max_torque_Nm: [120, 35]"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  const aslpd::config::TaskConfig& t = r.config.task;
  EXPECT_EQ(t.run_up_s, 1.5);
  EXPECT_EQ(t.run_out_s, 0.75);
  const aslpd::config::BetweenIterationsConfig& b = t.between_iterations;
  EXPECT_EQ(b.mode, aslpd::config::BetweenIterations::kReturnMove);
  EXPECT_FALSE(b.gravity_compensation);
  EXPECT_EQ(b.max_velocity_rad_s, 0.5);
  EXPECT_EQ(b.max_acceleration_rad_s2, 2.5);
  EXPECT_EQ(b.position_tolerance_rad, 0.001);
  EXPECT_EQ(b.velocity_tolerance_rad_s, 0.02);
  EXPECT_EQ(b.settle_s, 0.3);
  EXPECT_EQ(b.timeout_s, 20.0);
  EXPECT_EQ(b.max_error_rad, 0.25);
  EXPECT_EQ(b.kp_Nm_per_rad, (std::vector<double>{300.0, 150.0}));
  EXPECT_EQ(b.kd_Nm_s_per_rad, (std::vector<double>{60.0, 30.0}));
  EXPECT_EQ(b.max_torque_Nm, (std::vector<double>{120.0, 35.0}));
  EXPECT_TRUE(r.config.joints[0].brake_control);
  EXPECT_EQ(r.config.joints[0].brake_release_s, 0.125);
  EXPECT_EQ(r.config.joints[0].brake_apply_s, 0.25);
  EXPECT_FALSE(r.config.joints[1].brake_control);
  EXPECT_EQ(r.config.joints[1].brake_release_s, 0.05);  // hal/cia402's defaults
  EXPECT_EQ(r.config.joints[1].brake_apply_s, 0.05);
  EXPECT_FALSE(r.config.backend.virtual_drives);
  // The task is learned with its run-up and run-out: 1.5 + 5 + 0.75 s.
  EXPECT_DOUBLE_EQ(aslpd::config::task_duration_s(r), 7.25);
}

TEST(ConfigValues, ReturnMoveDefaultsAreThePaperArmsAndResetStaysTheSimulatorsDefault) {
  const LoadResult plain = load(build(kSerial, {}));
  ASSERT_TRUE(plain.ok()) << dump(plain);
  EXPECT_EQ(plain.config.task.between_iterations.mode, aslpd::config::BetweenIterations::kReset);
  EXPECT_EQ(plain.config.task.run_up_s, 0.0);
  EXPECT_DOUBLE_EQ(aslpd::config::task_duration_s(plain), 5.0);
  const LoadResult r = load(
      build(kSerial, {{26,
                       "  iterations: 9\n  run_up_s: 1\n  run_out_s: 1\n  between_iterations:\n"
                       "    mode: return-move"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  const aslpd::config::BetweenIterationsConfig& b = r.config.task.between_iterations;
  EXPECT_EQ(b.mode, aslpd::config::BetweenIterations::kReturnMove);
  EXPECT_TRUE(b.gravity_compensation);
  // `reproduce serial --return-move`'s values, written out here by hand.
  EXPECT_EQ(b.kp_Nm_per_rad, (std::vector<double>{400.0, 200.0}));
  EXPECT_EQ(b.kd_Nm_s_per_rad, (std::vector<double>{80.0, 40.0}));
  EXPECT_EQ(b.max_torque_Nm, (std::vector<double>{500.0, 500.0}));
  EXPECT_EQ(b.max_velocity_rad_s, 1.0);
  EXPECT_EQ(b.max_acceleration_rad_s2, 4.0);
  EXPECT_EQ(b.position_tolerance_rad, 2e-3);
  EXPECT_EQ(b.velocity_tolerance_rad_s, 1e-2);
  EXPECT_EQ(b.settle_s, 0.2);
  EXPECT_EQ(b.timeout_s, 15.0);
  EXPECT_EQ(b.max_error_rad, 0.5);
  // A run-up makes another task: a profile learned without it is not this one's.
  EXPECT_NE(aslpd::config::reference_hash(r.config, r.trajectory),
            aslpd::config::reference_hash(plain.config, plain.trajectory));
  // Virtual drives may keep the reset.
  const LoadResult v = load(build(kCan, {{3, "  kind: cia402\n  virtual_drives: true"}, {20, ""}}));
  ASSERT_TRUE(v.ok()) << dump(v);
  EXPECT_TRUE(v.config.backend.virtual_drives);
  EXPECT_EQ(v.config.task.between_iterations.mode, aslpd::config::BetweenIterations::kReset);
}

// Issue 14: on a real arm the paper's beta = 2 j is refused, naming where it crosses the bound
// (500 Hz, one tick: stability limit 14.65, x 0.5 = 7.32; beta(4) = 8 is the first above it);
// a cap or the robust bound lets it load, and virtual drives keep the paper's law.
TEST(ConfigHardware, TheUnboundedScheduleIsRefusedWithTheCrossingIteration) {
  const std::vector<Edit> paper_arm_unbounded = {{14, "  schedule: { kind: paper }"},
                                                 {21, "  gravity_model: serial-arm-paper"}};
  const LoadResult r = load(build(kCan, paper_arm_unbounded));
  ASSERT_FALSE(r.ok());
  std::string text;
  for (const Diagnostic& d : r.diagnostics) {
    if (d.key == "controller.schedule.cap") text = d.format();
  }
  EXPECT_NE(text.find("cfg.yaml:14:"), std::string::npos) << dump(r);
  EXPECT_NE(text.find("at iteration 4 (beta(4) = 8)"), std::string::npos) << text;
  EXPECT_NE(text.find("beta < 7.324"), std::string::npos) << text;
  // Only that error: the rest of the file is a valid real arm.
  EXPECT_EQ(r.diagnostics.size(), 1u) << dump(r);

  // An explicit cap, or the robust variant's bound (the paper arm is named), loads.
  EXPECT_TRUE(load(build(kCan, {{14, "  schedule: { kind: paper, cap: 7 }"},
                                {21, "  gravity_model: serial-arm-paper"}}))
                  .ok());
  const LoadResult robust =
      load(build(kCan, {{14, "  schedule: { kind: paper }\n  robust: { gain_bound: cap }"},
                        {21, "  gravity_model: serial-arm-paper"}}));
  EXPECT_TRUE(robust.ok()) << dump(robust);
  // The same unbounded file against the virtual drives: the paper's law, unchanged.
  std::vector<Edit> virtual_drives = paper_arm_unbounded;
  virtual_drives.push_back({3, "  kind: cia402\n  virtual_drives: true"});
  const LoadResult v = load(build(kCan, virtual_drives));
  EXPECT_TRUE(v.ok()) << dump(v);
  EXPECT_FALSE(std::isfinite(v.config.controller.schedule.cap));
}

TEST(ConfigHardware, TheGravityModelDefaultsToThePlantsAndMustFitTheJoints) {
  using aslpd::config::GravityModelKind;
  const LoadResult serial = load(build(kSerial, {}));
  ASSERT_TRUE(serial.ok()) << dump(serial);
  EXPECT_EQ(serial.config.task.gravity_model, GravityModelKind::kSerialArmPaper);
  const LoadResult fivebar =
      load(build(kSerial, {{4, "  plant: fivebar"}, {24, "    kind: fivebar-abc"}}));
  ASSERT_TRUE(fivebar.ok()) << dump(fivebar);
  EXPECT_EQ(fivebar.config.task.gravity_model, GravityModelKind::kNone);
  // Virtual drives (the paper arm rendered): the paper arm's, as before issue 14.
  const LoadResult v = load(build(kCan, {{3, "  kind: cia402\n  virtual_drives: true"},
                                         {20, ""}, {21, ""}}));
  ASSERT_TRUE(v.ok()) << dump(v);
  EXPECT_EQ(v.config.task.gravity_model, GravityModelKind::kSerialArmPaper);
  EXPECT_EQ(load(build(kCan, {})).config.task.gravity_model, GravityModelKind::kNone);
  // A third drive: the paper arm's model has two joints.
  const LoadResult three = load(build(
      kCan, {{10,
              "  - { name: j2, node_id: 2, encoder_counts_per_rev: 524288, gear_ratio: 100, "
              "motor_rated_torque_Nm: 0.5, max_torque_Nm: 40 }\n"
              "  - { name: j3, node_id: 3, encoder_counts_per_rev: 524288, gear_ratio: 100, "
              "motor_rated_torque_Nm: 0.5, max_torque_Nm: 40 }"},
             {12, "  kp0_Nm_per_rad: [20, 10, 10]"},
             {13, "  kd0_Nm_s_per_rad: [20, 10, 10]"},
             {16, "  reference: { kind: trajectory-file, file: none.csv }"},
             {20, "  between_iterations: { mode: return-move, gravity_compensation: false, "
                  "kp_Nm_per_rad: [1, 1, 1], kd_Nm_s_per_rad: [1, 1, 1], "
                  "max_torque_Nm: [10, 10, 10] }"},
             {21, "  gravity_model: serial-arm-paper"}}));
  bool refused = false;
  for (const Diagnostic& d : three.diagnostics) {
    refused |= d.key == "task.gravity_model" &&
               d.message.find("2-joint model, the file lists 3") != std::string::npos;
  }
  EXPECT_TRUE(refused) << dump(three);
}

TEST(ConfigValues, InfinityTurnsALimitOff) {
  const LoadResult r = load(build(kSerial, {{20, "    - { max_abs_error_rad: .inf }"}}));
  ASSERT_TRUE(r.ok()) << dump(r);
  EXPECT_TRUE(std::isinf(r.config.joints[0].limits.max_abs_error_rad));
}

TEST(ConfigFile, MissingFileIsAnIoError) {
  const LoadResult r = aslpd::config::load_config("/nonexistent/cfg.yaml");
  EXPECT_TRUE(r.io_error);
  EXPECT_FALSE(r.ok());
}

}  // namespace
