// Cia402Hal, the coordinator (cia402_hal.hpp): configuration, the bring-up order, the
// lockstep (prepare_iteration / read_state / write_torque) and the dispatch of every frame
// to its room. The rooms: master/link.hpp (frame path, fault record), NmtSupervisor,
// SdoClient, DrivePower, SafeStop (master/*.hpp); drive checks (drive_checks.cpp), the
// drive's configuration (drive_setup.cpp), PDO set-up and the tick path's TPDO decode
// (pdo_setup.cpp); fault text (fault_text.cpp).
#include "aslpd/cia402/cia402_hal.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "drive_checks.hpp"
#include "try_error.hpp"

namespace aslpd::cia402 {

namespace {

constexpr std::uint16_t kSimResetIndex = 0x2F00;  // virtual plant only (sim/virtual_drives)

std::uint32_t float_bits(double v) {
  const float f = static_cast<float>(v);
  std::uint32_t u = 0;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

}  // namespace

Cia402Hal::Cia402Hal(hal::CanBus& bus, const Cia402Config& cfg) noexcept : bus_(bus), cfg_(cfg) {
  power_.set_fault_gate(&Cia402Hal::fault_gate_to, this);
}

Cia402Hal::~Cia402Hal() { holder_.shut(); }

void Cia402Hal::dispatch_to(void* self, const Frame& f, std::int64_t now_ns) {
  static_cast<Cia402Hal*>(self)->dispatch(f, now_ns);
}

int Cia402Hal::drive_of(std::uint8_t node) const {
  for (int d = 0; d < cfg_.drives; ++d) {
    if (cfg_.drive[d].node_id == node) return d;
  }
  return -1;
}

Code Cia402Hal::configure(double period_s) {
  configured_ = false;
  fault_ = {};
  const auto bad = [this](Error e) { fault_.error = e; return to_code(e); };
  if (cfg_.drives < 1 || cfg_.drives > kMaxDrives) return bad(Error::kConfigDriveCount);
  if (!(period_s > 0.0) || !std::isfinite(period_s)) return bad(Error::kConfigPeriod);
  const double us = period_s * 1e6;
  if (std::fabs(us - std::round(us)) > 1e-6 || us < 1.0) return bad(Error::kConfigPeriod);
  std::uint8_t mantissa = 0;
  std::int8_t exponent = 0;
  if (us > 4294967295.0 ||
      !detail::interpolation_period(static_cast<std::uint32_t>(std::llround(us)), mantissa, exponent)) {
    fault_.value = std::round(us);  // never rounded to what 0x60C2 can say: refused
    return bad(Error::kConfigPeriod);
  }
  if (cfg_.master_node_id < 1 || cfg_.master_node_id > kMaxNodeId) return bad(Error::kConfigNodeId);
  const auto pos = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!pos(cfg_.master_heartbeat_period_s) || !pos(cfg_.drive_heartbeat_period_s) ||
      !pos(cfg_.master_heartbeat_timeout_s) || !pos(cfg_.rpdo_timeout_s) ||
      !pos(cfg_.tpdo_timeout_s) || !pos(cfg_.safe_stop_confirm_s) ||
      cfg_.master_heartbeat_timeout_s * 1e3 > 65535.0 || cfg_.rpdo_timeout_s * 1e3 > 65535.0 ||
      cfg_.drive_heartbeat_period_s * 1e3 > 65535.0 ||
      cfg_.master_heartbeat_timeout_s <= cfg_.master_heartbeat_period_s ||
      cfg_.tpdo_timeout_s >= cfg_.rpdo_timeout_s) {
    return bad(Error::kConfigTimeout);
  }
  // Statusword bit 12 policy (run_watch.cpp): a few SYNCs, not a run's worth.
  if (cfg_.follows_command_syncs < 1 || cfg_.follows_command_syncs > 100) return bad(Error::kConfigLimit);
  if (!pos(cfg_.bitrate_bps) || !pos(cfg_.max_bus_load) || cfg_.max_bus_load > 1.0) {
    return bad(Error::kConfigLimit);
  }
  for (int d = 0; d < cfg_.drives; ++d) {
    const DriveConfig& dc = cfg_.drive[d];
    fault_.drive = d;
    fault_.node = dc.node_id;
    if (dc.node_id < 1 || dc.node_id > kMaxNodeId || dc.node_id == cfg_.master_node_id) {
      return bad(Error::kConfigNodeId);
    }
    for (int e = 0; e < d; ++e) {
      if (cfg_.drive[e].node_id == dc.node_id) return bad(Error::kConfigNodeId);
    }
    const JointScale& s = dc.scale;
    if (!pos(s.increments_per_rev) || !pos(s.velocity_units_per_rev_s) || !pos(s.gear_ratio) ||
        !pos(s.rated_torque_mNm) || (s.sign != 1 && s.sign != -1) ||
        !std::isfinite(s.position_offset_rad)) {
      return bad(Error::kConfigScale);
    }
    if (!pos(dc.max_torque_Nm) || !pos(dc.max_velocity_rad_s) ||
        !(dc.min_position_rad < dc.max_position_rad)) {
      return bad(Error::kConfigLimit);
    }
    if (!(dc.max_position_step_rad >= 0.0) || !std::isfinite(dc.max_position_step_rad) ||
        dc.malformed_frames_allowed < 0) {
      return bad(Error::kConfigLimit);
    }
    // From the configured scale; bring-up derives them again from the confirmed one.
    if (const Error e = derive_limits(d, period_s); e != Error::kNone) return bad(e);
    if (!(dc.brake_release_s >= 0.0 && dc.brake_release_s <= 10.0) ||
        !(dc.brake_apply_s >= 0.0 && dc.brake_apply_s <= 10.0)) {
      return bad(Error::kConfigTimeout);
    }
    // Fault-reaction policy (drive_options.cpp): the configured values must be acceptable.
    if (const Error e = reaction_config_error(d, period_s); e != Error::kNone) return bad(e);
    if (!pos(dc.sdo_timeout_s) || dc.sdo_retries < 0 || dc.sdo_retries > 10 ||
        !pos(dc.boot_timeout_s) || !pos(dc.heartbeat_timeout_s) || !pos(dc.state_timeout_s) ||
        dc.heartbeat_timeout_s <= cfg_.drive_heartbeat_period_s) {
      return bad(Error::kConfigTimeout);
    }
  }
  fault_ = {};
  if (const hal::GravityModel* g = power_.gravity_model(); g != nullptr && g->joints() != cfg_.drives) {
    return bad(Error::kConfigDriveCount);
  }
  power_.configure(cfg_.drives);
  for (int d = 0; d < cfg_.drives; ++d) {
    plan_[d] = default_plan(cfg_.drive[d].node_id, cfg_.statusword_cyclic);
  }
  load_ = cia402::bus_load(cfg_.drives, cfg_.statusword_cyclic, period_s, cfg_.bitrate_bps,
                           cfg_.master_heartbeat_period_s);
  // bus_load_unchecked_for_test (tests only): the load is computed and kept, not refused.
  if (load_.load > cfg_.max_bus_load && !cfg_.bus_load_unchecked_for_test) {
    fault_.value = load_.load;
    fault_.limit = cfg_.max_bus_load;
    return bad(Error::kConfigBusLoad);
  }
  if (cycle_.configure(period_s, cfg_.tpdo_window_s, cfg_.stale_limit_cycles) != Error::kNone) {
    fault_.value = cfg_.tpdo_window_s;
    fault_.limit = period_s;
    return bad(Error::kConfigTimeout);
  }
  period_s_ = period_s;
  configured_ = true;
  return Code::kOk;
}

bool Cia402Hal::stalled(std::int64_t now_ns, Tick k) {
  const double gap_s = 1e-9 * static_cast<double>(now_ns - last_sync_ns_);
  if (last_sync_ns_ == 0 || gap_s <= cfg_.rpdo_timeout_s) return false;
  fail(Error::kLoopStalled, -1);
  fault_.tick = k;
  fault_.value = gap_s;
  fault_.limit = cfg_.rpdo_timeout_s;
  return true;
}

void Cia402Hal::dispatch(const Frame& f, std::int64_t now_ns) {
  // TPDOs by each drive's plan first: a fixed mapping may use any COB-ID (pdo_setup.cpp).
  for (int e = 0; e < cfg_.drives; ++e) {
    if (const int k = tpdo_of(plan_[e], f); k >= 0) {
      on_tpdo(e, k, f);
      return;
    }
  }
  const std::uint32_t fn = f.id & 0x780u;
  const auto node = static_cast<std::uint8_t>(f.id & 0x7Fu);
  const int d = drive_of(node);
  if (d < 0 || f.is_extended() || f.is_fd()) {
    ++counters_.unexpected;
    return;
  }
  const auto record = [&](Error e) {
    if (fault_.error != Error::kNone) return false;
    fail(e, d);
    fault_.tick = sync_sent_;
    return true;
  };
  const auto malformed = [&]() { on_malformed(d, f); };
  switch (fn) {
    case cob::kHeartbeat: {
      std::uint8_t n = 0;
      NmtState st{};
      if (parse_heartbeat(f, n, st) != Parse::kOk) {
        malformed();
        return;
      }
      if (const Error e = nmt_.on_heartbeat(d, st, now_ns); e != Error::kNone) record(e);
      return;
    }
    case cob::kEmcy: {
      std::uint8_t n = 0;
      Emcy e{};
      if (parse_emcy(f, n, e) != Parse::kOk) {
        malformed();
        return;
      }
      ++counters_.emcys_received;
      // Fault-report policy (fault_report.cpp): an EMCY of bring-up is kept, not dropped.
      if (!active_ && !running_) on_bringup_emcy(d, e.code, e.error_register);
      if (e.code != 0 && (running_ || active_) && record(Error::kEmcy)) {
        fault_.emcy_code = e.code;
        fault_.error_register = e.error_register;
      }
      return;
    }
    case cob::kSdoTx: {
      if (!sdo_.on_reply(d, node, f)) ++counters_.unexpected;
      return;
    }
    default:
      ++counters_.unexpected;
      return;
  }
}

Error Cia402Hal::bring_up() {
  nmt_.start_supervision(bus_.now_ns());
  ASLPD_TRY(nmt_.wait_boot_ups());
  // Every drive is checked before any is configured: a drive that refuses (scale, absent
  // object) leaves every drive as it booted, with nothing that carries a torque sent.
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(check_drive(d));
  // Fault-report policy (fault_report.cpp): a drive in Fault refuses before any is configured.
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(check_boot_fault(d));
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(configure_drive(d));
  ASLPD_TRY(nmt_.start_all());
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(power_.enable_drive(d));
  return Error::kNone;
}

Code Cia402Hal::activate() {
  if (!configured_) return Code::kConfigNotConfigured;
  if (const Code c = take_back(); c != Code::kOk) return c;
  fault_ = {};
  running_ = false;
  active_ = false;
  nmt_.clear_reboots();
  note_count_ = 0;
  notes_dropped_ = 0;
  const Error e = bring_up();
  if (e != Error::kNone) {
    // Leave nothing half-enabled: the safe-stop reaction over SDO, best effort.
    const Cia402Fault keep = fault_;
    for (int d = 0; d < cfg_.drives; ++d) {
      (void)sdo_.write(d, 0x6040, 0, power_.reaction_controlword(d), 2);
    }
    fault_ = keep;
    return to_code(e);
  }
  active_ = true;
  safe_stop_.arm();
  return Code::kOk;
}

Code Cia402Hal::prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) {
  if (!configured_) return Code::kConfigNotConfigured;
  if (!active_) return Code::kConfigState;
  const int n = cfg_.drives;
  if (q0_rad.size() != n || qdot0_rad_s.size() != n) return Code::kConfigJointCount;
  // The bus back from the holder (hold()), then the SYNC the last RPDOs are owed: the
  // drives see the frames of the old cycle (cycle.cpp).
  if (const Code c = take_back(); c != Code::kOk) return c;
  if (holder_.faulted() && !hold_fault_reported_) {
    hold_fault_reported_ = true;  // said once: the next prepare_iteration re-enables
    return to_code(fault_.error);
  }
  // No owed SYNC after a fault (the stop path decides what goes out).
  if (fault_.error != Error::kNone) sync_owed_ = false;
  const bool was_prepared = prepared_;
  running_ = false;
  prepared_ = false;
  fault_ = {};
  if (sync_owed_) {
    // What came in since the last tick first: a drive that rebooted meanwhile gets no SYNC
    // (before issue 20 that SYNC left with the last write_torque, before any such frame).
    while (bus_.receive(rx_, bus_.now_ns()) == hal::BusResult::kOk) dispatch(rx_, bus_.now_ns());
    for (int d = 0; d < n; ++d) sync_owed_ = sync_owed_ && !nmt_.reboot_seen(d);
  }
  flush_owed_sync();
  // The TPDOs of the last SYNC (flush_owed_sync or the holder sent it) may still be on their way (over a
  // real bus they are): wait for them (bounded), or they would pass for SYNC 0's below.
  // Back to back iterations without a reset (the return move) have no SDO traffic here
  // that would otherwise give them time to arrive.
  if (was_prepared && !safe_stop_.stopped() && sync_sent_ >= 0) {
    const std::uint32_t all = (n >= 32) ? 0xFFFFFFFFu : ((1u << n) - 1u);
    const std::int64_t until = bus_.now_ns() + ns(cfg_.tpdo_timeout_s);
    while (got_mask_ != all && bus_.receive(rx_, until) == hal::BusResult::kOk) {
      dispatch(rx_, bus_.now_ns());
    }
  }
  // Drain what else arrived, noting statuswords and EMCYs.
  while (bus_.receive(rx_, bus_.now_ns()) == hal::BusResult::kOk) dispatch(rx_, bus_.now_ns());
  if (fault_.error != Error::kNone) return to_code(fault_.error);
  for (int d = 0; d < n; ++d) {
    if (info_[d].state != PowerState::kOperationEnabled || safe_stop_.stopped()) {
      if (const Error e = power_.enable_drive(d); e != Error::kNone) return to_code(e);
    }
  }
  if (cfg_.simulation_reset) {
    for (int d = 0; d < n; ++d) {
      if (const Error e = sdo_.write(d, kSimResetIndex, 1, float_bits(q0_rad(d)), 4); e != Error::kNone) {
        return to_code(e);
      }
      if (const Error e = sdo_.write(d, kSimResetIndex, 2, float_bits(qdot0_rad_s(d)), 4);
          e != Error::kNone) {
        return to_code(e);
      }
    }
    if (const Error e = sdo_.write(0, kSimResetIndex, 3, 1, 1); e != Error::kNone) return to_code(e);
  }
  for (int d = 0; d < n; ++d) {
    have_prev_[d] = false;
    malformed_[d] = 0;
  }
  // A boot-up since bring-up, seen by any receive above or between the iterations: the
  // drive is pre-operational with its defaults, not the drive we configured. Checked last,
  // after every receive of this call, so none can slip in before running_ is set.
  for (int d = 0; d < n; ++d) {
    if (nmt_.reboot_seen(d)) {
      const Code c = fail(Error::kUnexpectedBootUp, d);
      fault_.tick = 0;  // refused before SYNC 0 of the iteration
      return c;
    }
  }
  safe_stop_.clear();
  have_tick_ = -1;
  got_mask_ = 0;
  reset_statusword_watch();  // statusword bit 11/12 policy (run_watch.cpp): per iteration
  rx_dropped_base_ = bus_.rx_dropped();  // a rise from here on is a fault (cycle.cpp)
  running_ = true;
  // No SYNC here: read_state(0) sends SYNC 0 at the start of the iteration's first cycle.
  // Its stall check counts from here, as it did from the SYNC 0 this call used to send
  // (not from the last SYNC before this call's SDO work, which may take longer than the
  // drives' RPDO deadline).
  last_sync_ns_ = bus_.now_ns();
  sync_sent_ = -1;
  sync_owed_ = false;
  rpdo_tick_ = -1;
  stale_tick_ = -1;
  refused_ = false;
  cycle_.start_iteration();
  prepared_ = true;
  return Code::kOk;
}

Code Cia402Hal::request_safe_stop(const FaultDetail& why) {
  (void)why;
  if (!active_) return Code::kOk;
  if (take_back() != Code::kOk) return Code::kHalTimeout;  // the holder still has the bus
  if (safe_stop_.stopped()) {
    sync_owed_ = false;
    return Code::kOk;  // also the holder's own stop
  }
  // The SYNC the last RPDOs are owed is not sent: the stop frames replace them and the
  // stop's own SYNC latches those, a period sooner. (Before issue 20 that SYNC left with
  // write_torque, so on this path only, a stop between a write and the next read such as
  // a signal, the drives now see one SYNC fewer; the stop frames come first on the bus.)
  sync_owed_ = false;
  // Stopped on a stale sample (the executive refuses it): the fault says which drive's
  // TPDO the cycle lacked, if nothing else is recorded.
  if (fault_.error == Error::kNone && stale_tick_ >= 0 && stale_tick_ == sync_sent_) {
    int missing = 0;
    while (missing < cfg_.drives && (got_mask_ & (1u << missing)) != 0) ++missing;
    fail(Error::kTpdoTimeout, missing < cfg_.drives ? missing : -1);
    fault_.tick = stale_tick_;
  }
  running_ = false;
  return safe_stop_.request_safe_stop(sync_total_, sync_sent_, have_tick_ >= 0 ? q_rad_ : nullptr);
}

Code Cia402Hal::service(double for_s) {
  if (holder_.holding()) {
    // The holder serves the bus (heartbeats included): only wait here.
    std::this_thread::sleep_for(std::chrono::nanoseconds(ns(for_s)));
    return Code::kOk;  // a holder fault is said by the next prepare_iteration
  }
  flush_owed_sync();
  (void)nmt_.idle(for_s);  // the heartbeats checked once active
  return fault_.error == Error::kNone ? Code::kOk : to_code(fault_.error);
}

Code Cia402Hal::deactivate() {
  if (!active_) return Code::kOk;
  if (take_back() != Code::kOk) return Code::kHalTimeout;  // the holder still has the bus
  flush_owed_sync();
  running_ = false;
  prepared_ = false;
  const Cia402Fault keep = fault_;
  Code result = Code::kOk;
  for (int d = 0; d < cfg_.drives; ++d) {
    if (!power_.shut_down(d)) result = Code::kHalTimeout;
  }
  nmt_.stop_all();
  if (result == Code::kOk) fault_ = keep;
  active_ = false;
  return result;
}


}  // namespace aslpd::cia402
