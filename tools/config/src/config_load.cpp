// The schema: which keys exist where, their types and ranges. Cross-field
// rules are in config_check.cpp. Every section is read even after an error,
// so one run of `aslpd validate` reports every problem of the file.
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <tuple>

#include "aslpd/config/config.hpp"
#include "config_internal.hpp"
#include "yaml_reader.hpp"

namespace aslpd::config {

using detail::Context;
using detail::MapReader;
using detail::positive;
using detail::Range;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Keys that exist for one backend only; elsewhere they are refused, not ignored.
void refuse_unless(MapReader& m, bool applies, std::initializer_list<const char*> keys,
                   const char* why) {
  for (const char* k : keys) {
    if (!applies && m.has(k)) m.ctx().error(m.get(k).Mark(), m.path(k), why);
  }
}

void read_bus(MapReader& parent, BackendKind kind, BusConfig& bus) {
  MapReader m(
      parent.ctx(), parent.get("bus"), parent.path("bus"),
      {"interface", "bitrate_bit_s", "max_load", "pdo_layout", "reply_timeout_s", "master_node_id",
       "master_heartbeat_period_s", "master_heartbeat_timeout_s", "drive_heartbeat_period_s",
       "rpdo_timeout_s", "tpdo_timeout_s", "safe_stop_confirm_s", "tpdo_window_s",
       "stale_limit_cycles", "lockstep"});
  if (!m.valid()) return;
  m.req_string("interface", bus.interface);
  m.opt_number("bitrate_bit_s", Range{1000.0, 8e6}, bus.bitrate_bit_s);
  m.opt_number("max_load", Range{0.0, 1.0, true}, bus.max_load);
  int layout = 0;
  if (m.opt_choice("pdo_layout", {"statusword-cyclic", "statusword-event"}, layout)) {
    bus.pdo_layout = static_cast<PdoLayout>(layout);
  }
  const bool cia = kind == BackendKind::kCia402;
  refuse_unless(m, kind == BackendKind::kSimCan, {"reply_timeout_s"},
                "applies to the sim-can backend only");
  refuse_unless(
      m, cia,
      {"master_node_id", "master_heartbeat_period_s", "master_heartbeat_timeout_s",
       "drive_heartbeat_period_s", "rpdo_timeout_s", "tpdo_timeout_s", "safe_stop_confirm_s",
       "tpdo_window_s", "stale_limit_cycles", "lockstep"},
      "applies to the cia402 backend only");
  m.opt_number("reply_timeout_s", Range{0.001, 60.0}, bus.reply_timeout_s);
  m.opt_int("master_node_id", 1, 127, bus.master_node_id);
  // Watchdogs: a millisecond at least (the drives count in ms), a minute at most.
  const Range watchdog{0.001, 60.0};
  m.opt_number("master_heartbeat_period_s", watchdog, bus.master_heartbeat_period_s);
  m.opt_number("master_heartbeat_timeout_s", watchdog, bus.master_heartbeat_timeout_s);
  m.opt_number("drive_heartbeat_period_s", watchdog, bus.drive_heartbeat_period_s);
  m.opt_number("rpdo_timeout_s", watchdog, bus.rpdo_timeout_s);
  m.opt_number("tpdo_timeout_s", watchdog, bus.tpdo_timeout_s);
  m.opt_number("safe_stop_confirm_s", watchdog, bus.safe_stop_confirm_s);
  // The TPDO deadline inside the cycle (0: half the period; the master refuses >= period).
  m.opt_number("tpdo_window_s", Range{0.0, 1.0}, bus.tpdo_window_s);
  m.opt_int("stale_limit_cycles", 1, 1000, bus.stale_limit_cycles);
  // A SYNC-locked virtual plant (`aslpd plant --protocol cia402`, default --clock sync):
  // no TPDO window, no held cycle between iterations. Unset: backend.virtual_drives.
  if (m.has("lockstep")) {
    bus.lockstep_set = true;
    m.opt_bool("lockstep", bus.lockstep);
  }
}

void read_backend(Context& ctx, const YAML::Node& node, BackendConfig& b) {
  MapReader m(ctx, node, "backend",
              {"kind", "plant", "disturbance_scale", "substeps", "actuation_delay_ticks", "bus",
               "virtual_drives", "clear_faults", "follows_command_syncs"});
  if (!m.valid()) return;
  int kind = 0;
  if (m.req_choice("kind", {"in-process", "sim-can", "cia402"}, kind)) {
    b.kind = static_cast<BackendKind>(kind);
  }
  int plant = 0;
  if (m.opt_choice("plant", {"serial-arm", "fivebar"}, plant))
    b.plant = static_cast<PlantModel>(plant);
  m.opt_number("disturbance_scale", Range{-1e6, 1e6}, b.disturbance_scale);
  m.opt_int("substeps", 1, 64, b.substeps);
  m.opt_int("actuation_delay_ticks", 0, 8, b.actuation_delay_ticks);
  // Keys that belong to another backend are refused, not ignored: a drive
  // config that says `plant:` was probably meant for the simulator.
  const bool sim = b.kind != BackendKind::kCia402;
  const bool can = b.kind != BackendKind::kInProcess;
  for (const char* k : {"plant", "disturbance_scale", "substeps"}) {
    if (!sim && m.has(k)) {
      ctx.error(m.get(k).Mark(), m.path(k), "applies to the in-process and sim-can backends only");
    }
  }
  if (b.kind != BackendKind::kInProcess && m.has("actuation_delay_ticks")) {
    ctx.error(m.get("actuation_delay_ticks").Mark(), m.path("actuation_delay_ticks"),
              "applies to the in-process backend only (a real bus has its own delay)");
  }
  // The drives are the virtual ones (`aslpd plant --protocol cia402`): the opt-in for their
  // simulation reset between iterations. Meaningless elsewhere.
  if (b.kind != BackendKind::kCia402 && m.has("virtual_drives")) {
    ctx.error(m.get("virtual_drives").Mark(), m.path("virtual_drives"),
              "applies to the cia402 backend only");
  }
  m.opt_bool("virtual_drives", b.virtual_drives);
  // The drives' safety policies (hal/cia402): a drive in Fault at bring-up is reset only when
  // the file (or --clear-faults) says so; statusword bit 12 must come within a few SYNCs.
  for (const char* k : {"clear_faults", "follows_command_syncs"}) {
    if (b.kind != BackendKind::kCia402 && m.has(k)) {
      ctx.error(m.get(k).Mark(), m.path(k), "applies to the cia402 backend only");
    }
  }
  m.opt_bool("clear_faults", b.clear_faults);
  m.opt_int("follows_command_syncs", 1, 100, b.follows_command_syncs);
  if (!can && m.has("bus")) {
    ctx.error(m.get("bus").Mark(), m.path("bus"),
              "applies to the sim-can and cia402 backends only");
  } else if (can) {
    // vcan has no bitrate: the sim-can bus is checked only when one is given.
    if (b.kind == BackendKind::kSimCan) b.bus.bitrate_bit_s = 0.0;
    if (m.require("bus").IsDefined()) read_bus(m, b.kind, b.bus);
    if (b.kind == BackendKind::kSimCan && b.bus.pdo_layout != PdoLayout::kStatuswordCyclic) {
      ctx.error(m.mark(), "backend.bus.pdo_layout", "applies to the cia402 backend only");
    }
  }
}

// The holding brake through 0x60FE (hal/cia402 DriveConfig). The times are the brake's
// mechanical ones, waited by the master with no RPDO sent (checked against the drives' RPDO
// timer with the cross-field rules); hal/cia402 takes 0..10 s.
void read_brake(MapReader& parent, JointConfig& j) {
  Context& ctx = parent.ctx();
  MapReader m(ctx, parent.get("brake"), parent.path("brake"), {"control", "release_s", "apply_s"});
  if (!m.valid()) return;
  const YAML::Node control = m.require("control");
  if (control.IsDefined()) ctx.boolean(control, m.path("control"), j.brake_control);
  m.opt_number("release_s", Range{0.0, 10.0}, j.brake_release_s);
  m.opt_number("apply_s", Range{0.0, 10.0}, j.brake_apply_s);
  if (control.IsDefined() && !j.brake_control) {
    for (const char* k : {"release_s", "apply_s"}) {
      if (m.has(k)) {
        ctx.error(m.get(k).Mark(), m.path(k),
                  "does not apply with control: false (the drive's own brake logic times it)");
      }
    }
  }
}

void read_joint(Context& ctx, const YAML::Node& node, const std::string& path, BackendKind kind,
                const std::string& base_dir, JointConfig& j) {
  MapReader m(ctx, node, path,
              {"name",
               "node_id",
               "encoder_counts_per_rev",
               "gear_ratio",
               "sign",
               "offset_rad",
               "motor_rated_torque_Nm",
               "max_torque_Nm",
               "velocity_units_per_rev_s",
               "velocity_from_position",
               "scale_from_drive",
               "max_velocity_rad_s",
               "sdo_timeout_s",
               "sdo_retries",
               "boot_timeout_s",
               "heartbeat_timeout_s",
               "state_timeout_s",
               "safe_stop",
               "quick_stop_option",
               "abort_connection_option",
               "shutdown_option",
               "disable_operation_option",
               "fault_reaction_option",
               "coast_allowed",
               "sync_window_us",
               "follows_command_bit",
               "brake",
               "eds"});
  if (!m.valid()) return;
  m.opt_string("name", j.name);
  m.opt_int("node_id", 1, 127, j.node_id);
  m.opt_int("encoder_counts_per_rev", std::int64_t{1}, std::int64_t{1} << 40,
            j.encoder_counts_per_rev);
  m.opt_number("gear_ratio", Range{0.0, 1e6, true}, j.gear_ratio);
  std::int64_t sign = j.sign;
  if (m.has("sign")) {
    if (ctx.integer(m.get("sign"), m.path("sign"), -1, 1, sign) && sign == 0) {
      ctx.error(m.get("sign").Mark(), m.path("sign"), "expected +1 or -1, got 0");
    }
    j.sign = static_cast<int>(sign);
  }
  m.opt_number("offset_rad", Range{-1e3, 1e3}, j.offset_rad);
  m.opt_number("motor_rated_torque_Nm", positive(1e6), j.motor_rated_torque_Nm);
  m.opt_number("max_torque_Nm", Range{0.0, 1e6, true, false, true}, j.max_torque_Nm);

  // The drive's own settings (hal/cia402 DriveConfig): cia402 only.
  refuse_unless(
      m, kind == BackendKind::kCia402,
      {"velocity_units_per_rev_s", "velocity_from_position", "scale_from_drive",
       "max_velocity_rad_s", "sdo_timeout_s",
       "sdo_retries", "boot_timeout_s", "heartbeat_timeout_s", "state_timeout_s", "safe_stop",
       "quick_stop_option", "abort_connection_option", "shutdown_option",
       "disable_operation_option", "fault_reaction_option", "coast_allowed", "sync_window_us",
       "follows_command_bit", "brake", "eds"},
      "applies to the cia402 backend only (a drive setting)");
  // 0x606C units per motor rev/s: increments/s = encoder_counts_per_rev, rpm = 60, 0.1 rpm = 600.
  m.opt_int("velocity_units_per_rev_s", std::int64_t{1}, std::int64_t{1} << 40,
            j.velocity_units_per_rev_s);
  m.opt_bool("velocity_from_position", j.velocity_from_position);
  m.opt_bool("scale_from_drive", j.scale_from_drive);
  m.opt_number("max_velocity_rad_s", positive(1e4), j.max_velocity_rad_s);
  // SDO: a short timeout is the usual bring-up failure; 1 ms .. 60 s per attempt.
  m.opt_number("sdo_timeout_s", Range{0.001, 60.0}, j.sdo_timeout_s);
  m.opt_int("sdo_retries", 0, 10, j.sdo_retries);
  m.opt_number("boot_timeout_s", Range{0.001, 600.0}, j.boot_timeout_s);
  m.opt_number("heartbeat_timeout_s", Range{0.001, 60.0}, j.heartbeat_timeout_s);
  m.opt_number("state_timeout_s", Range{0.001, 60.0}, j.state_timeout_s);
  int stop = 0;
  if (m.opt_choice("safe_stop", {"quick-stop", "disable-voltage"}, stop)) {
    j.safe_stop = static_cast<SafeStop>(stop);
  }
  // 0x605A: 0 disable drive function, 1/2 slow-down/quick-stop ramp then switch on
  // disabled, 3/4 current/voltage limit, 5..8 the same and stay in quick stop active.
  m.opt_int("quick_stop_option", 0, 8, j.quick_stop_option);
  // 0x6007: 0 no action, 1 fault, 2 disable voltage, 3 quick stop. 0 would let a drive
  // keep its last torque when the master dies: refused.
  if (m.opt_int("abort_connection_option", 0, 3, j.abort_connection_option) &&
      m.has("abort_connection_option") && j.abort_connection_option == 0) {
    ctx.error(m.get("abort_connection_option").Mark(), m.path("abort_connection_option"),
              "0 (no action) would leave the drive applying its last torque when the master "
              "goes silent; expected 1 (fault), 2 (disable voltage) or 3 (quick stop)");
  }
  // Fault reactions (hal/cia402 drive_options.cpp): 0x605B / 0x605C 0 or 1; 0x605E 0..4.
  // 0 in 0x605A / 0x605E lets the motor coast: an arm in gravity falls, so only with
  // coast_allowed: true.
  m.opt_int("shutdown_option", 0, 1, j.shutdown_option);
  m.opt_int("disable_operation_option", 0, 1, j.disable_operation_option);
  m.opt_int("fault_reaction_option", 0, 4, j.fault_reaction_option);
  m.opt_bool("coast_allowed", j.coast_allowed);
  m.opt_int("sync_window_us", std::int64_t{0}, std::int64_t{4294967295}, j.sync_window_us);
  m.opt_bool("follows_command_bit", j.follows_command_bit);
  for (const char* k : {"quick_stop_option", "fault_reaction_option"}) {
    const int v = k[0] == 'q' ? j.quick_stop_option : j.fault_reaction_option;
    if (m.has(k) && v == 0 && !j.coast_allowed) {
      ctx.error(m.get(k).Mark(), m.path(k),
                "0 (disable drive function, motor free to rotate) lets an arm in gravity fall; "
                "coast_allowed: true accepts it");
    }
  }
  if (m.has("brake")) read_brake(m, j);
  // The drive's EDS, relative to this file's directory (as task.reference.file); read and
  // checked with the cross-field rules.
  std::string eds;
  if (m.has("eds") && m.opt_string("eds", eds)) {
    const std::filesystem::path p(eds);
    j.eds_path =
        p.is_absolute() ? eds : (std::filesystem::path(base_dir) / p).lexically_normal().string();
  }
}

void read_limits(Context& ctx, const YAML::Node& node, const std::string& path, JointLimits& l) {
  MapReader m(ctx, node, path,
              {"max_slew_Nm_per_s", "max_abs_error_rad", "max_abs_velocity_rad_s",
               "min_position_rad", "max_position_rad"});
  if (!m.valid()) return;
  const Range pos_mag{0.0, 1e9, true, false, true};
  m.opt_number("max_slew_Nm_per_s", pos_mag, l.max_slew_Nm_per_s);
  m.opt_number("max_abs_error_rad", pos_mag, l.max_abs_error_rad);
  m.opt_number("max_abs_velocity_rad_s", pos_mag, l.max_abs_velocity_rad_s);
  m.opt_number("min_position_rad", Range{-1e6, 1e6, false, false, true}, l.min_position_rad);
  m.opt_number("max_position_rad", Range{-1e6, 1e6, false, false, true}, l.max_position_rad);
}

void read_schedule(MapReader& parent, ScheduleConfig& s) {
  Context& ctx = parent.ctx();
  MapReader m(ctx, parent.get("schedule"), parent.path("schedule"), {"kind", "a", "b", "r", "cap"});
  if (!m.valid()) return;
  int kind = 0;
  if (!m.req_choice("kind", {"paper", "constant", "linear", "geometric"}, kind)) return;
  s.kind = static_cast<ScheduleKind>(kind);
  // Which parameters each kind takes; a stray one is a mistake, not a no-op.
  const bool takes_a = s.kind == ScheduleKind::kConstant || s.kind == ScheduleKind::kLinear;
  const bool takes_b = s.kind == ScheduleKind::kLinear;
  const bool takes_r = s.kind == ScheduleKind::kGeometric;
  const std::string kind_name = m.get("kind").Scalar();
  for (auto [key, takes] : {std::pair{"a", takes_a}, {"b", takes_b}, {"r", takes_r}}) {
    if (!takes && m.has(key)) {
      ctx.error(m.get(key).Mark(), m.path(key),
                std::string("does not apply to schedule kind '") + kind_name + "'");
    }
  }
  if (takes_a) m.req_number("a", Range{1.0, 1e6}, s.a);
  if (takes_b) m.req_number("b", Range{0.0, 1e6}, s.b);
  if (takes_r) m.req_number("r", Range{1.0, 1e3}, s.r);
  m.opt_number("cap", Range{1.0, 1e9, false, false, true}, s.cap);
}

void read_robust(MapReader& parent, RobustConfig& r) {
  Context& ctx = parent.ctx();
  MapReader m(ctx, parent.get("robust"), parent.path("robust"),
              {"gain_bound", "bound_safety", "q_filter", "q_filter_cutoff_hz", "q_filter_order"});
  if (!m.valid()) return;
  r.enabled = true;
  int mode = 0;
  if (m.opt_choice("gain_bound", {"cap", "refuse", "off"}, mode)) {
    r.gain_bound = static_cast<GainBoundMode>(mode);
  }
  m.opt_number("bound_safety", Range{0.01, 1.0}, r.bound_safety);
  if (r.gain_bound == GainBoundMode::kOff && m.has("bound_safety")) {
    ctx.error(m.get("bound_safety").Mark(), m.path("bound_safety"),
              "does not apply with gain_bound: off");
  }
  m.opt_bool("q_filter", r.q_filter);
  // The upper end is checked against the rate (below Nyquist) with the other cross-field rules.
  m.opt_number("q_filter_cutoff_hz", positive(1e5), r.q_filter_cutoff_hz);
  if (m.has("q_filter_order")) {
    std::int64_t order = r.q_filter_order;
    if (ctx.integer(m.get("q_filter_order"), m.path("q_filter_order"), 2, 8, order) &&
        order % 2 != 0) {
      ctx.error(m.get("q_filter_order").Mark(), m.path("q_filter_order"),
                "expected an even order: 2, 4, 6 or 8, got " + std::to_string(order));
    }
    r.q_filter_order = static_cast<int>(order);
  }
  for (const char* k : {"q_filter_cutoff_hz", "q_filter_order"}) {
    if (!r.q_filter && m.has(k)) {
      ctx.error(m.get(k).Mark(), m.path(k), "does not apply with q_filter: false");
    }
  }
}

void read_controller(Context& ctx, const YAML::Node& node, Config& cfg,
                     std::vector<JointLimits>& limits) {
  MapReader m(ctx, node, "controller",
              {"kp0_Nm_per_rad", "kd0_Nm_s_per_rad", "schedule", "feedforward",
               "feedforward_capacity_ticks", "limits", "robust"});
  if (!m.valid()) return;
  ControllerSection& c = cfg.controller;
  const YAML::Node kp = m.require("kp0_Nm_per_rad");
  if (kp.IsDefined())
    ctx.number_list(kp, m.path("kp0_Nm_per_rad"), positive(1e7), c.kp0_Nm_per_rad);
  const YAML::Node kd = m.require("kd0_Nm_s_per_rad");
  if (kd.IsDefined()) {
    ctx.number_list(kd, m.path("kd0_Nm_s_per_rad"), positive(1e7), c.kd0_Nm_s_per_rad);
  }
  if (m.require("schedule").IsDefined()) read_schedule(m, c.schedule);
  m.opt_bool("feedforward", c.feedforward);
  m.opt_int("feedforward_capacity_ticks", std::int64_t{1}, std::int64_t{100'000'000},
            c.feedforward_capacity_ticks);
  if (m.has("robust")) read_robust(m, c.robust);
  if (m.has("limits")) {
    const YAML::Node l = m.get("limits");
    if (!l.IsSequence()) {
      ctx.error(l.Mark(), m.path("limits"), "expected a list with one map of limits per joint");
    } else {
      limits.assign(l.size(), JointLimits{});
      for (std::size_t i = 0; i < l.size(); ++i) {
        read_limits(ctx, l[i], m.path("limits") + "[" + std::to_string(i) + "]", limits[i]);
      }
    }
  }
}

// Between iterations: the simulated reset, or the return move of a real arm. Settings of the
// return move are refused with mode reset (they would do nothing).
void read_between_iterations(MapReader& parent, BetweenIterationsConfig& b) {
  Context& ctx = parent.ctx();
  MapReader m(ctx, parent.get("between_iterations"), parent.path("between_iterations"),
              {"mode", "gravity_compensation", "max_velocity_rad_s", "max_acceleration_rad_s2",
               "position_tolerance_rad", "velocity_tolerance_rad_s", "settle_s", "timeout_s",
               "max_error_rad", "kp_Nm_per_rad", "kd_Nm_s_per_rad", "max_torque_Nm"});
  if (!m.valid()) return;
  int mode = 0;
  if (!m.req_choice("mode", {"reset", "return-move"}, mode)) return;
  b.mode = static_cast<BetweenIterations>(mode);
  if (b.mode == BetweenIterations::kReset) {
    for (const char* k :
         {"gravity_compensation", "max_velocity_rad_s", "max_acceleration_rad_s2",
          "position_tolerance_rad", "velocity_tolerance_rad_s", "settle_s", "timeout_s",
          "max_error_rad", "kp_Nm_per_rad", "kd_Nm_s_per_rad", "max_torque_Nm"}) {
      if (m.has(k)) ctx.error(m.get(k).Mark(), m.path(k), "applies to mode return-move only");
    }
    return;
  }
  m.opt_bool("gravity_compensation", b.gravity_compensation);
  m.opt_number("max_velocity_rad_s", positive(1e3), b.max_velocity_rad_s);
  m.opt_number("max_acceleration_rad_s2", positive(1e4), b.max_acceleration_rad_s2);
  m.opt_number("position_tolerance_rad", positive(1.0), b.position_tolerance_rad);
  m.opt_number("velocity_tolerance_rad_s", positive(10.0), b.velocity_tolerance_rad_s);
  m.opt_number("settle_s", positive(60.0), b.settle_s);
  m.opt_number("timeout_s", positive(3600.0), b.timeout_s);
  m.opt_number("max_error_rad", positive(10.0), b.max_error_rad);
  for (auto [key, out, hi] : {std::tuple{"kp_Nm_per_rad", &b.kp_Nm_per_rad, 1e7},
                              {"kd_Nm_s_per_rad", &b.kd_Nm_s_per_rad, 1e7},
                              {"max_torque_Nm", &b.max_torque_Nm, 1e6}}) {
    if (m.has(key) && ctx.number_list(m.get(key), m.path(key), positive(hi), *out) &&
        out->empty()) {
      ctx.error(m.get(key).Mark(), m.path(key), "expected one value per joint, got an empty list");
    }
  }
}

// The production loop's policies (ExecutiveConfig): overruns counted only when paced, so
// max_overruns with free-running would do nothing and is refused; likewise the hold limit
// without stale_policy: hold.
void read_loop_policy(MapReader& m, TaskConfig& t) {
  Context& ctx = m.ctx();
  int pacing = 0;
  if (m.opt_choice("pacing", {"free-running", "paced"}, pacing))
    t.pacing = static_cast<Pacing>(pacing);
  t.max_overruns_given = m.has("max_overruns");
  m.opt_int("max_overruns", std::int64_t{-1}, std::int64_t{1'000'000'000}, t.max_overruns);
  if (t.max_overruns_given && t.pacing != Pacing::kPaced) {
    ctx.error(m.get("max_overruns").Mark(), m.path("max_overruns"),
              "applies to task.pacing: paced only (a free-running loop has no deadlines)");
  }
  int stale = 0;
  if (m.opt_choice("stale_policy", {"stop", "hold"}, stale))
    t.stale_policy = static_cast<StalePolicy>(stale);
  m.opt_int("stale_hold_max_ticks", std::int64_t{1}, std::int64_t{1000}, t.stale_hold_max_ticks);
  if (m.has("stale_hold_max_ticks") && t.stale_policy != StalePolicy::kHold) {
    ctx.error(m.get("stale_hold_max_ticks").Mark(), m.path("stale_hold_max_ticks"),
              "applies to task.stale_policy: hold only");
  }
}

void read_task(Context& ctx, const YAML::Node& node, const std::string& base_dir, TaskConfig& t) {
  MapReader m(ctx, node, "task",
              {"reference", "rate_hz", "iterations", "pacing", "run_up_s", "run_out_s",
               "between_iterations", "gravity_model", "max_overruns", "stale_policy",
               "stale_hold_max_ticks"});
  if (!m.valid()) return;
  read_loop_policy(m, t);
  m.req_number("rate_hz", Range{1.0, 100000.0}, t.rate_hz);
  t.gravity_model_given = m.has("gravity_model");
  int gravity = 0;
  if (m.opt_choice("gravity_model", {"serial-arm-paper", "none"}, gravity))
    t.gravity_model = static_cast<GravityModelKind>(gravity);
  m.req_int("iterations", 1, 100000, t.iterations);
  // As `reproduce serial --run-up/--run-out`: up to a minute each.
  m.opt_number("run_up_s", Range{0.0, 60.0}, t.run_up_s);
  m.opt_number("run_out_s", Range{0.0, 60.0}, t.run_out_s);
  if (m.has("between_iterations")) read_between_iterations(m, t.between_iterations);
  MapReader r(ctx, m.require("reference"), m.path("reference"),
              {"kind", "file", "max_jerk_rad_s3", "consistency_tolerance"});
  if (!r.valid()) return;
  int kind = 0;
  if (!r.req_choice("kind", {"paper-serial", "fivebar-abc", "trajectory-file"}, kind)) return;
  t.reference = static_cast<ReferenceKind>(kind);
  if (t.reference != ReferenceKind::kTrajectoryFile) {
    for (const char* k : {"file", "max_jerk_rad_s3", "consistency_tolerance"}) {
      if (r.has(k)) ctx.error(r.get(k).Mark(), r.path(k), "applies to kind trajectory-file only");
    }
    return;
  }
  std::string file;
  if (r.req_string("file", file)) {
    const std::filesystem::path p(file);
    t.trajectory.path = p.is_absolute() ? file : (std::filesystem::path(base_dir) / p).string();
  }
  r.opt_number("max_jerk_rad_s3", positive(1e12), t.trajectory.max_jerk_rad_s3);
  r.opt_number("consistency_tolerance", Range{0.0, 1.0, true}, t.trajectory.consistency_tolerance);
}

void read_logging(Context& ctx, const YAML::Node& node, LoggingConfig& l) {
  MapReader m(ctx, node, "logging", {"out_dir", "trace_iterations"});
  if (!m.valid()) return;
  m.opt_string("out_dir", l.out_dir);
  if (m.has("trace_iterations")) {
    std::vector<double> its;
    const YAML::Node n = m.get("trace_iterations");
    if (n.IsSequence()) {
      for (std::size_t i = 0; i < n.size(); ++i) {
        std::int64_t v = 0;
        const std::string k = m.path("trace_iterations") + "[" + std::to_string(i) + "]";
        ctx.note(k, n[i].Mark());
        if (ctx.integer(n[i], k, 0, 100000, v)) l.trace_iterations.push_back(static_cast<int>(v));
      }
    } else {
      ctx.error(n.Mark(), m.path("trace_iterations"), "expected a list of iteration numbers");
    }
  }
}

void read_realtime(Context& ctx, const YAML::Node& node, RealtimeConfig& r) {
  MapReader m(ctx, node, "realtime", {"priority", "cpu", "lock_memory", "dma_latency_us", "strict"});
  if (!m.valid()) return;
  r.given = true;
  // hal::RtSetup's ranges: SCHED_FIFO 1..99 (0 leaves the policy), CPUs 0..63.
  m.opt_int("priority", 0, 99, r.priority);
  m.opt_int("cpu", -1, 63, r.cpu);
  m.opt_bool("lock_memory", r.lock_memory);
  m.opt_int("dma_latency_us", -1, 1'000'000, r.dma_latency_us);
  m.opt_bool("strict", r.strict);
}

void read_profile(Context& ctx, const YAML::Node& node, const std::string& base_dir,
                  ProfileConfig& p) {
  MapReader m(ctx, node, "profile", {"path", "load", "ramp_in_s", "allow_other_backend"});
  if (!m.valid()) return;
  std::string path;
  if (m.req_string("path", path)) {
    const std::filesystem::path fp(path);
    p.path = fp.is_absolute() ? path : (std::filesystem::path(base_dir) / fp).string();
  }
  m.opt_bool("load", p.load);
  m.opt_number("ramp_in_s", Range{0.0, 1e4}, p.ramp_in_s);
  m.opt_bool("allow_other_backend", p.allow_other_backend);
}

}  // namespace

bool LoadResult::ok() const {
  for (const Diagnostic& d : diagnostics) {
    if (!d.warning) return false;
  }
  return true;
}

LoadResult load_config_text(const std::string& text, const std::string& name,
                            const std::string& base_dir) {
  LoadResult res;
  res.config.source = name;
  Context ctx(name, res.diagnostics);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    ctx.error(e.mark, "", "YAML syntax error: " + e.msg);
    return res;
  }
  Config& cfg = res.config;
  std::vector<JointLimits> limits;
  try {
    MapReader top(
        ctx, root, "",
        {"format_version", "backend", "joints", "controller", "task", "logging", "profile",
         "realtime"});
    if (!top.valid()) {
      if (!root.IsDefined() || root.IsNull())
        ctx.error_at(1, 1, "(top level)", "the file is empty");
      return res;
    }
    if (top.req_int("format_version", 1, 1000, cfg.format_version) &&
        cfg.format_version != kFormatVersion) {
      ctx.error(
          top.get("format_version").Mark(), "format_version",
          "expected " + std::to_string(kFormatVersion) + " (the only version this build reads)");
    }
    read_backend(ctx, top.require("backend"), cfg.backend);
    const YAML::Node joints = top.require("joints");
    if (joints.IsDefined()) {
      if (!joints.IsSequence() || joints.size() == 0) {
        ctx.error(joints.Mark(), "joints", "expected a non-empty list with one map per joint");
      } else {
        cfg.joints.assign(joints.size(), JointConfig{});
        for (std::size_t i = 0; i < joints.size(); ++i) {
          const std::string p = "joints[" + std::to_string(i) + "]";
          ctx.note(p, joints[i].Mark());
          read_joint(ctx, joints[i], p, cfg.backend.kind, base_dir, cfg.joints[i]);
        }
      }
    }
    read_controller(ctx, top.require("controller"), cfg, limits);
    read_task(ctx, top.require("task"), base_dir, cfg.task);
    if (top.has("logging")) read_logging(ctx, top.get("logging"), cfg.logging);
    if (top.has("profile")) read_profile(ctx, top.get("profile"), base_dir, cfg.profile);
    if (top.has("realtime")) read_realtime(ctx, top.get("realtime"), cfg.realtime);
  } catch (const YAML::Exception& e) {
    // Not expected (every access is checked first), but never let one escape.
    ctx.error(e.mark, "", std::string("YAML error: ") + e.what());
    return res;
  }
  if (ctx.errors() == 0) detail::check_config(ctx, limits, res);
  return res;
}

LoadResult load_config(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    LoadResult res;
    res.config.source = path;
    res.io_error = true;
    res.diagnostics.push_back(Diagnostic{path, 0, 0, "", "cannot open the file", false});
    return res;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  return load_config_text(ss.str(), path, dir.empty() ? "." : dir.string());
}

}  // namespace aslpd::config
