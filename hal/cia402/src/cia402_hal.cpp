#include "aslpd/cia402/cia402_hal.hpp"

#include "drive_checks.hpp"
#include "safety_policies.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

namespace aslpd::cia402 {

namespace {

constexpr std::uint16_t kSimResetIndex = 0x2F00;  // virtual plant only (sim/virtual_drives)
constexpr std::uint32_t kBrakeBit = 0x1u;          // 0x60FE:1/2 bit 0, "set brake" (CiA 402)

std::uint32_t float_bits(double v) {
  const float f = static_cast<float>(v);
  std::uint32_t u = 0;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

bool safe_state(PowerState s) {
  return s == PowerState::kQuickStopActive || s == PowerState::kSwitchOnDisabled ||
         s == PowerState::kFault || s == PowerState::kFaultReactionActive ||
         s == PowerState::kReadyToSwitchOn || s == PowerState::kNotReadyToSwitchOn;
}

}  // namespace

const char* to_string(Error e) noexcept {
  switch (e) {
    case Error::kNone: return "no error";
    case Error::kConfigDriveCount: return "drive count outside 1..12";
    case Error::kConfigNodeId: return "node id outside 1..127, duplicate, or the master's own";
    case Error::kConfigScale: return "scale factor not positive and finite, or sign not +-1";
    case Error::kConfigLimit: return "limit not positive, or beyond what the PDO can carry";
    case Error::kConfigPeriod:
      return "SYNC period not positive (or not a whole microsecond count, or not encodable in 0x60C2)";
    case Error::kConfigBusLoad: return "cyclic PDOs exceed the allowed share of the bus";
    case Error::kConfigTimeout: return "timeout or heartbeat period out of range";
    case Error::kBootTimeout: return "no boot-up message";
    case Error::kSdoTimeout: return "SDO timeout";
    case Error::kSdoAbort: return "SDO abort";
    case Error::kSdoBadReply: return "unexpected SDO reply";
    case Error::kNotCia402: return "device is not a CiA 402 drive (0x1000)";
    case Error::kCstNotSupported: return "cyclic synchronous torque not supported (0x6502 bit 9)";
    case Error::kModeNotReached: return "mode of operation display (0x6061) is not 10 (CST)";
    case Error::kStateTimeout: return "power state machine stuck";
    case Error::kDriveInFault: return "fault reset did not clear the fault";
    case Error::kScaleMismatch: return "the drive's scale differs from the configuration";
    case Error::kRequiredObjectAbsent: return "a required object is absent";
    case Error::kReadOnlyMismatch: return "a read-only object holds another value than needed";
    case Error::kPdoMappingFixed: return "the drive's fixed PDO mapping lacks what the master needs";
    case Error::kVelocityUnit: return "the drive's velocity unit (0x60A9) cannot be decoded";
    case Error::kTpdoTimeout: return "TPDO of this SYNC missing";
    case Error::kEmcy: return "emergency message";
    case Error::kDriveFault: return "drive reports fault";
    case Error::kLeftOperation: return "drive left operation enabled";
    case Error::kUnexpectedBootUp:
      return "boot-up during the run (the drive rebooted, or a second node answers on its id)";
    case Error::kHeartbeatLost: return "heartbeat lost";
    case Error::kTorqueLimit: return "torque beyond the configured limit (not sent)";
    case Error::kPositionLimit: return "position beyond the configured limit";
    case Error::kVelocityLimit: return "velocity beyond the configured limit";
    case Error::kSendFailed: return "send failed";
    case Error::kReceiveFailed: return "receive failed";
    case Error::kBusOff: return "CAN controller bus-off";
    case Error::kOutOfOrder: return "call for a tick the lockstep is not at";
    case Error::kTxQueueFull: return "CAN TX queue full (ENOBUFS): frame not sent";
    case Error::kNetworkDown: return "CAN interface down (ENETDOWN)";
    case Error::kErrorPassive: return "CAN controller error-passive (the bus is failing)";
    case Error::kImplausibleFeedback: return "implausible feedback: position step beyond one period's motion";
    case Error::kLoopStalled: return "control loop stalled longer than the drives' RPDO deadline (s)";
    case Error::kMalformedFrames: return "frames of a wrong length on the drive's own ids";
    case Error::kSafeStopUnconfirmed: return "safe state not confirmed";
    // Safety policies (fault_report.cpp, drive_options.cpp, run_watch.cpp)
    case Error::kFaultAtBringUp: return "drive in fault at bring-up (not reset without clear_faults)";
    case Error::kReactionRefused: return "a fault-reaction object holds a value refused for an arm in gravity";
    case Error::kBrakeNotMappable: return "the drive's RPDO1 cannot carry the brake bit (0x60FE:01)";
    case Error::kTorqueIgnored: return "drive ignores the target torque (statusword bit 12 = 0)";
  }
  return "unknown error";
}

Code to_code(Error e) noexcept {
  switch (e) {
    case Error::kNone: return Code::kOk;
    case Error::kConfigDriveCount: return Code::kConfigJointCount;
    case Error::kConfigPeriod: return Code::kConfigRate;
    case Error::kConfigNodeId:
    case Error::kConfigScale:
    case Error::kConfigLimit:
    case Error::kConfigBusLoad:
    case Error::kConfigTimeout: return Code::kConfigLimitInvalid;
    case Error::kBootTimeout:
    case Error::kSdoTimeout:
    case Error::kStateTimeout:
    case Error::kTpdoTimeout:
    case Error::kHeartbeatLost:
    case Error::kSafeStopUnconfirmed: return Code::kHalTimeout;
    case Error::kPositionLimit: return Code::kPositionBound;
    case Error::kVelocityLimit: return Code::kVelocityBound;
    case Error::kSendFailed:
    case Error::kTxQueueFull:
    case Error::kTorqueLimit: return Code::kHalWriteFailed;
    case Error::kLoopStalled: return Code::kHalTimeout;
    case Error::kReceiveFailed:
    case Error::kOutOfOrder: return Code::kHalReadFailed;
    default: return Code::kHalDeviceFault;
  }
}

double JointScale::position_lsb_rad() const noexcept {
  return 2.0 * std::numbers::pi / (increments_per_rev * gear_ratio);
}
double JointScale::velocity_lsb_rad_s() const noexcept {
  return 2.0 * std::numbers::pi / (velocity_units_per_rev_s * gear_ratio);
}
double JointScale::torque_lsb_Nm() const noexcept { return rated_torque_mNm * 1e-6 * gear_ratio; }

const char* format_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept {
  if (size == 0) return buf;
  int n = 0;
  if (f.drive >= 0) {
    n = std::snprintf(buf, size, "drive %d (node %u, joint %d): ", f.drive + 1,
                      static_cast<unsigned>(f.node), f.drive + 1);
  } else if (f.error >= Error::kTpdoTimeout) {
    // A fault of the bus or of our own loop concerns every drive.
    n = std::snprintf(buf, size, "every drive: ");
  }
  if (n < 0 || static_cast<std::size_t>(n) >= size) return buf;
  char* p = buf + n;
  const std::size_t left = size - static_cast<std::size_t>(n);
  switch (f.error) {
    case Error::kSdoAbort:
      std::snprintf(p, left, "SDO abort 0x%08X (%s) %s 0x%04X:%02X", f.abort_code,
                    abort_text(f.abort_code), f.write ? "writing" : "reading", f.index, f.sub);
      break;
    case Error::kSdoTimeout:
    case Error::kSdoBadReply:
      std::snprintf(p, left, "%s %s 0x%04X:%02X", to_string(f.error),
                    f.write ? "writing" : "reading", f.index, f.sub);
      break;
    case Error::kEmcy:
      std::snprintf(p, left, "EMCY 0x%04X (%s), error register 0x%02X, at tick %lld", f.emcy_code,
                    emcy_text(f.emcy_code), f.error_register, static_cast<long long>(f.tick));
      break;
    case Error::kDriveFault:
    case Error::kLeftOperation:
      std::snprintf(p, left, "%s: statusword 0x%04X (%s) at tick %lld", to_string(f.error),
                    f.statusword, to_string(f.state), static_cast<long long>(f.tick));
      break;
    case Error::kStateTimeout:
      std::snprintf(p, left, "power state machine stuck in '%s' (statusword 0x%04X) waiting for '%s'",
                    to_string(f.state), f.statusword, to_string(f.wanted));
      break;
    case Error::kTorqueLimit:
    case Error::kPositionLimit:
    case Error::kVelocityLimit:
    case Error::kImplausibleFeedback:
    case Error::kLoopStalled:
      std::snprintf(p, left, "%s: %g (limit %g) at tick %lld", to_string(f.error), f.value, f.limit,
                    static_cast<long long>(f.tick));
      break;
    case Error::kMalformedFrames:
      std::snprintf(p, left, "%s (id 0x%03X, %u bytes) at tick %lld", to_string(f.error),
                    static_cast<unsigned>(f.value), static_cast<unsigned>(f.limit),
                    static_cast<long long>(f.tick));
      break;
    case Error::kScaleMismatch:
    case Error::kRequiredObjectAbsent:
    case Error::kReadOnlyMismatch:
    case Error::kPdoMappingFixed:
    case Error::kVelocityUnit:
      detail::format_check_fault(f, p, left);
      break;
    // Safety policies: their text is in fault_report.cpp.
    case Error::kFaultAtBringUp:
    case Error::kReactionRefused:
    case Error::kBrakeNotMappable:
    case Error::kTorqueIgnored:
      detail::format_safety_fault(f, p, left);
      break;
    case Error::kConfigBusLoad:
      if (f.drive >= 0) {
        detail::format_check_fault(f, p, left);  // bring-up: the drive's PDO plan
      } else {
        std::snprintf(p, left, "%s", to_string(f.error));
      }
      break;
    case Error::kConfigPeriod:
      if (f.value > 0.0) {
        detail::format_check_fault(f, p, left);
      } else {
        std::snprintf(p, left, "%s", to_string(f.error));
      }
      break;
    case Error::kModeNotReached:
    case Error::kCstNotSupported:
    case Error::kNotCia402:
      std::snprintf(p, left, "%s (read 0x%X)", to_string(f.error), static_cast<unsigned>(f.value));
      break;
    default:
      if (f.tick >= 0) {
        std::snprintf(p, left, "%s at tick %lld", to_string(f.error), static_cast<long long>(f.tick));
      } else {
        std::snprintf(p, left, "%s", to_string(f.error));
      }
      break;
  }
  return buf;
}

Cia402Hal::Cia402Hal(CanBus& bus, const Cia402Config& cfg) noexcept : bus_(bus), cfg_(cfg) {}

int Cia402Hal::drive_of(std::uint8_t node) const {
  for (int d = 0; d < cfg_.drives; ++d) {
    if (cfg_.drive[d].node_id == node) return d;
  }
  return -1;
}

Code Cia402Hal::fail(Error e, int drive) {
  if (fault_.error == Error::kNone) {
    fault_.error = e;
    fault_.drive = drive;
    fault_.node = drive >= 0 ? cfg_.drive[drive].node_id : 0;
  }
  return to_code(e);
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
  if (gravity_ != nullptr && gravity_->joints() != cfg_.drives) {
    return bad(Error::kConfigDriveCount);
  }
  g_q_rad_.setZero(cfg_.drives);
  g_torque_Nm_.setZero(cfg_.drives);
  for (int d = 0; d < cfg_.drives; ++d) {
    plan_[d] = default_plan(cfg_.drive[d].node_id, cfg_.statusword_cyclic);
  }
  load_ = cia402::bus_load(cfg_.drives, cfg_.statusword_cyclic, period_s, cfg_.bitrate_bps,
                           cfg_.master_heartbeat_period_s);
  if (load_.load > cfg_.max_bus_load) {
    fault_.value = load_.load;
    fault_.limit = cfg_.max_bus_load;
    return bad(Error::kConfigBusLoad);
  }
  period_s_ = period_s;
  configured_ = true;
  return Code::kOk;
}

namespace {
// What a bus result means to us; `other` for a plain I/O error.
Error bus_error(BusResult r, Error other) {
  switch (r) {
    case BusResult::kOk: return Error::kNone;
    case BusResult::kBusOff: return Error::kBusOff;
    case BusResult::kTxQueueFull: return Error::kTxQueueFull;
    case BusResult::kNetworkDown: return Error::kNetworkDown;
    case BusResult::kErrorPassive: return Error::kErrorPassive;
    default: return other;
  }
}
}  // namespace

Error Cia402Hal::send(const Frame& f) {
  const BusResult r = bus_.send(f, bus_.now_ns() + 100'000'000);
  if (r != BusResult::kOk) return bus_error(r, Error::kSendFailed);
  ++counters_.frames_sent;
  return Error::kNone;
}

Error Cia402Hal::send_until(const Frame& f, std::int64_t deadline_ns) {
  for (;;) {
    const Error e = send(f);
    if (e == Error::kNone || e == Error::kBusOff) return e;  // bus-off: no retry loop
    const std::int64_t now = bus_.now_ns();
    if (now >= deadline_ns) return e;
    // 200 us: about two frames' time at 1 Mbit/s, for the queue to drain.
    const std::int64_t wake = now + 200'000 < deadline_ns ? now + 200'000 : deadline_ns;
    if (bus_.receive(rx_, wake) == BusResult::kOk) dispatch(rx_, bus_.now_ns());
  }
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

void Cia402Hal::service_heartbeat(std::int64_t now_ns) {
  if (now_ns < next_heartbeat_ns_) return;
  (void)send(heartbeat(cfg_.master_node_id, NmtState::kOperational));
  next_heartbeat_ns_ += ns(cfg_.master_heartbeat_period_s);
  if (next_heartbeat_ns_ <= now_ns) next_heartbeat_ns_ = now_ns + ns(cfg_.master_heartbeat_period_s);
}

bool Cia402Hal::check_heartbeats(std::int64_t now_ns) {
  for (int d = 0; d < cfg_.drives; ++d) {
    if (last_heartbeat_ns_[d] > 0 &&
        now_ns - last_heartbeat_ns_[d] > ns(cfg_.drive[d].heartbeat_timeout_s)) {
      fail(Error::kHeartbeatLost, d);
      return false;
    }
  }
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
      ++counters_.heartbeats_received;
      last_heartbeat_ns_[d] = now_ns;
      info_[d].nmt = st;
      if (st == NmtState::kBootUp) {
        info_[d].booted = true;
        // After bring-up a boot-up means the drive lost its configuration (or another node
        // answers on its id), also between iterations, when no fault is recorded:
        // prepare_iteration refuses to start on it (reboot_seen_ outlives its fault reset).
        if (active_) reboot_seen_[d] = true;
        if (running_) record(Error::kUnexpectedBootUp);
      } else if (running_ && st != NmtState::kOperational) {
        record(Error::kLeftOperation);
      }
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
      if (!sdo_pending_ || d != sdo_drive_) {
        ++counters_.unexpected;
        return;
      }
      sdo_parse_ = parse_sdo_reply(f, node, sdo_reply_);
      sdo_done_ = true;
      return;
    }
    default:
      ++counters_.unexpected;
      return;
  }
}

// Tells the server we gave up (CiA 301: abort transfer with 0x05040000, SDO timed out).
void Cia402Hal::send_sdo_abort(int d, std::uint16_t index, std::uint8_t sub) {
  Frame ab = sdo_upload(cfg_.drive[d].node_id, index, sub);
  ab.data[0] = 0x80;
  ab.data[4] = 0x00;
  ab.data[5] = 0x00;
  ab.data[6] = 0x04;
  ab.data[7] = 0x05;
  (void)send(ab);
}

// One SDO transfer with the drive's timeout and retries (never retried after an abort).
Error Cia402Hal::sdo_transfer(int d, const Frame& req, std::uint16_t index, std::uint8_t sub,
                              bool write) {
  const DriveConfig& dc = cfg_.drive[d];
  const SdoReply::Kind expected = write ? SdoReply::Kind::kDownloadOk : SdoReply::Kind::kUploadOk;
  const auto note = [&](Error e) {
    if (fault_.error == Error::kNone) {
      fail(e, d);
      fault_.index = index;
      fault_.sub = sub;
      fault_.write = write;
      fault_.abort_code = e == Error::kSdoAbort ? sdo_reply_.value : 0;
    }
    return e;
  };
  for (int attempt = 0; attempt <= dc.sdo_retries; ++attempt) {
    if (attempt > 0) ++counters_.sdo_retries;
    sdo_pending_ = true;
    sdo_drive_ = d;
    sdo_done_ = false;
    if (const Error e = send(req); e != Error::kNone) {
      sdo_pending_ = false;
      return note(e);
    }
    ++counters_.sdo_requests;
    const std::int64_t until = bus_.now_ns() + ns(dc.sdo_timeout_s);
    for (;;) {
      service_heartbeat(bus_.now_ns());
      const std::int64_t wake = next_heartbeat_ns_ < until ? next_heartbeat_ns_ : until;
      const BusResult r = bus_.receive(rx_, wake);
      if (r == BusResult::kTimeout) {
        if (bus_.now_ns() >= until) break;
        continue;
      }
      if (r != BusResult::kOk) {
        sdo_pending_ = false;
        return note(r == BusResult::kBusOff ? Error::kBusOff : Error::kReceiveFailed);
      }
      dispatch(rx_, bus_.now_ns());
      if (!sdo_done_) continue;
      sdo_done_ = false;
      if (sdo_parse_ != Parse::kOk || sdo_reply_.index != index || sdo_reply_.sub != sub) {
        continue;  // late reply to an earlier attempt, or noise: keep waiting
      }
      sdo_pending_ = false;
      if (sdo_reply_.kind == SdoReply::Kind::kAbort) return note(Error::kSdoAbort);
      if (sdo_reply_.kind != expected) return note(Error::kSdoBadReply);
      return Error::kNone;
    }
  }
  sdo_pending_ = false;
  send_sdo_abort(d, index, sub);
  return note(Error::kSdoTimeout);
}

Error Cia402Hal::sdo_write(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                           std::uint8_t size) {
  return sdo_transfer(d, sdo_download(cfg_.drive[d].node_id, index, sub, value, size), index, sub,
                      true);
}

Error Cia402Hal::sdo_read(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
  const Error e = sdo_transfer(d, sdo_upload(cfg_.drive[d].node_id, index, sub), index, sub, false);
  if (e == Error::kNone) value = sdo_reply_.value;
  return e;
}

#define ASLPD_TRY(expr)                                     \
  do {                                                      \
    if (const Error e_ = (expr); e_ != Error::kNone) return e_; \
  } while (0)

Error Cia402Hal::wait_boot_ups() {
  const std::int64_t start = bus_.now_ns();
  // Boot-ups queued before our reset (a drive that powered up earlier) say nothing
  // about the reset we are about to ask for: drain them first.
  while (bus_.receive(rx_, bus_.now_ns()) == BusResult::kOk) dispatch(rx_, bus_.now_ns());
  for (int d = 0; d < cfg_.drives; ++d) info_[d].booted = false;
  // Each of our nodes, never the broadcast (node 0): other nodes may share the bus.
  for (int d = 0; d < cfg_.drives; ++d) {
    ASLPD_TRY(send(nmt(NmtCommand::kResetCommunication, cfg_.drive[d].node_id)));
  }
  for (;;) {
    int missing = -1;
    for (int d = 0; d < cfg_.drives; ++d) {
      if (!info_[d].booted) {
        missing = d;
        break;
      }
    }
    if (missing < 0) return Error::kNone;
    const std::int64_t until = start + ns(cfg_.drive[missing].boot_timeout_s);
    const std::int64_t now = bus_.now_ns();
    if (now >= until) {
      fail(Error::kBootTimeout, missing);
      return Error::kBootTimeout;
    }
    service_heartbeat(now);
    const std::int64_t wake = next_heartbeat_ns_ < until ? next_heartbeat_ns_ : until;
    const BusResult r = bus_.receive(rx_, wake);
    if (r == BusResult::kOk) dispatch(rx_, bus_.now_ns());
    else if (r != BusResult::kTimeout) {
      fail(r == BusResult::kBusOff ? Error::kBusOff : Error::kReceiveFailed, missing);
      return fault_.error;
    }
  }
}

// Writes the configuration to a drive check_drive() has confirmed (identity, scale, PDOs).
Error Cia402Hal::configure_drive(int d) {
  const DriveConfig& dc = cfg_.drive[d];
  const std::uint8_t n = dc.node_id;
  ASLPD_TRY(plan_pdos(d));  // pdo_setup.cpp: ours, or the drive's fixed mapping followed
  // The PDOs we do not use must not load the bus: those that exist are invalidated (one
  // that said it exists but refuses the write as absent is skipped the same way).
  bool present = false;
  for (std::uint16_t k = 0; k < 4; ++k) {
    for (const std::uint16_t base : {std::uint16_t{0x1400}, std::uint16_t{0x1800}}) {
      const bool used = base == 0x1400 ? k == 0 : k <= 1;
      const std::uint8_t mask = base == 0x1400 ? rpdo_present_[d] : tpdo_present_[d];
      if (used || (mask & (1u << k)) == 0) continue;
      const auto comm = static_cast<std::uint16_t>(base + k);
      const std::uint32_t cob = (base == 0x1400 ? cob::kRpdo1 : cob::kTpdo1) + 0x100u * k + n;
      ASLPD_TRY(write_checked(d, comm, 1, cob::kPdoInvalid | cob, 4, true, present));
      if (!present) add_note(d, comm, 0, NoteKind::kAbsent);
    }
  }
  // Timing: cycle period (us) and interpolation period = mantissa * 10^exponent s (exact:
  // configure() refused a period 0x60C2 cannot encode). Read-only ones must hold it already.
  const auto us = static_cast<std::uint32_t>(std::llround(period_s_ * 1e6));
  ASLPD_TRY(write_checked(d, 0x1006, 0, us, 4, true, present));
  if (!present) add_note(d, 0x1006, 0, NoteKind::kAbsent);
  ASLPD_TRY(set_interpolation_period(d, us));
  // Limits from the configuration (0x6072 from the confirmed scale, see check_drive).
  ASLPD_TRY(sdo_write(d, 0x6072, 0, static_cast<std::uint32_t>(max_torque_pm_[d]), 2));
  const double motor_rev_s = dc.max_velocity_rad_s * dc.scale.gear_ratio / (2.0 * std::numbers::pi);
  ASLPD_TRY(write_checked(d, 0x6080, 0, static_cast<std::uint32_t>(std::ceil(motor_rev_s * 60.0)), 4,
                          true, present));
  if (!present) {
    // 0x607F (max profile velocity) is in the units of 0x606C.
    const double units = std::ceil(motor_rev_s * dc.scale.velocity_units_per_rev_s);
    const auto v = static_cast<std::uint32_t>(units < 4294967295.0 ? units : 4294967295.0);
    ASLPD_TRY(write_checked(d, 0x607F, 0, v, 4, true, present));
    if (present) add_note(d, 0x6080, 0, NoteKind::kMaxSpeedFromProfile, static_cast<double>(v));
    else add_note(d, 0x6080, 0, NoteKind::kAbsent);
  }
  // Fault-reaction policy (drive_options.cpp): 0x605A, 0x605B, 0x605C, 0x605E, 0x1007.
  ASLPD_TRY(configure_reactions(d));
  ASLPD_TRY(write_checked(d, 0x6007, 0, static_cast<std::uint16_t>(dc.abort_connection_option), 2,
                          true, present));
  if (!present) add_note(d, 0x6007, 0, NoteKind::kAbsent);
  if (dc.brake_control) {
    // Brake output under our control, and applied: it stays so until operation enabled.
    // "Set brake" first, then the mask that hands the output to us: never open in between.
    ASLPD_TRY(sdo_write(d, 0x60FE, 1, kBrakeBit, 4));
    ASLPD_TRY(sdo_write(d, 0x60FE, 2, kBrakeBit, 4));
  }
  // Watchdogs: the drive consumes our heartbeat, and produces its own.
  const auto hb_ms = static_cast<std::uint32_t>(std::lround(cfg_.master_heartbeat_timeout_s * 1e3));
  ASLPD_TRY(sdo_write(d, 0x1016, 1, (static_cast<std::uint32_t>(cfg_.master_node_id) << 16) | hb_ms, 4));
  ASLPD_TRY(sdo_write(d, 0x1017, 0,
                      static_cast<std::uint32_t>(std::lround(cfg_.drive_heartbeat_period_s * 1e3)), 2));
  return Error::kNone;
}

Error Cia402Hal::wait_state(int d, PowerState wanted) {
  const std::int64_t until = bus_.now_ns() + ns(cfg_.drive[d].state_timeout_s);
  std::uint32_t sw = 0;
  for (;;) {
    ASLPD_TRY(sdo_read(d, 0x6041, 0, sw));
    statusword_[d] = static_cast<std::uint16_t>(sw);
    const PowerState st = decode_statusword(statusword_[d]);
    info_[d].state = st;
    if (st == wanted) return Error::kNone;
    if (bus_.now_ns() >= until) {
      fail(Error::kStateTimeout, d);
      fault_.state = st;
      fault_.wanted = wanted;
      fault_.statusword = statusword_[d];
      return Error::kStateTimeout;
    }
  }
}

// Per mille that holds the arm at q_rad (one entry per drive) for drive d, round to nearest;
// ok = false when the model gives a non-finite torque or one beyond max_torque_Nm.
std::int16_t Cia402Hal::hold_pm(int d, const double* q_rad, bool& ok) {
  ok = true;
  if (gravity_ == nullptr) return 0;
  for (int i = 0; i < cfg_.drives; ++i) g_q_rad_(i) = q_rad[i];
  gravity_->holding_torque(g_q_rad_, g_torque_Nm_);
  const JointVector& t = g_torque_Nm_;
  const DriveConfig& dc = cfg_.drive[d];
  const double torque = t.size() == cfg_.drives ? t(d) : std::nan("");
  if (!(std::fabs(torque) <= dc.max_torque_Nm)) {
    ok = false;
    return 0;
  }
  return static_cast<std::int16_t>(
      std::llround(static_cast<double>(dc.scale.sign) * torque / dc.scale.torque_lsb_Nm()));
}

// The power stage must come on holding the arm: read where every joint is (0x6064; the
// brakes hold it at rest), ask the model, write the holding torque to 0x6071 by SDO. SDO,
// not RPDO: it is confirmed and ordered with the controlword writes on the same channel,
// whereas an RPDO acts only at a SYNC, which would also step every synchronous drive.
Error Cia402Hal::preload_torque(int d) {
  preload_pm_[d] = 0;
  if (gravity_ == nullptr) return Error::kNone;
  double q[kMaxDrives]{};
  for (int i = 0; i < cfg_.drives; ++i) {
    std::uint32_t counts = 0;
    ASLPD_TRY(sdo_read(i, 0x6064, 0, counts));
    const JointScale& s = cfg_.drive[i].scale;
    q[i] = static_cast<double>(s.sign) * static_cast<double>(static_cast<std::int32_t>(counts)) *
               s.position_lsb_rad() +
           s.position_offset_rad;
  }
  bool ok = true;
  const std::int16_t pm = hold_pm(d, q, ok);
  if (!ok) {
    fail(Error::kTorqueLimit, d);
    fault_.value = g_torque_Nm_.size() == cfg_.drives ? g_torque_Nm_(d) : 0.0;
    fault_.limit = cfg_.drive[d].max_torque_Nm;
    return Error::kTorqueLimit;
  }
  ASLPD_TRY(sdo_write(d, 0x6071, 0, static_cast<std::uint16_t>(pm), 2));
  preload_pm_[d] = pm;
  last_pm_[d] = pm;
  return Error::kNone;
}

// 0x60FE:1 bit 0 ("set brake"): 1 applies the holding brake. Then waits wait_s (the brake's
// mechanical time) with the heartbeat served, so nothing moves before it has acted.
Error Cia402Hal::set_brake(int d, bool applied, double wait_s) {
  if (!cfg_.drive[d].brake_control) return Error::kNone;
  ASLPD_TRY(sdo_write(d, 0x60FE, 1, applied ? kBrakeBit : 0u, 4));
  if (wait_s > 0.0) {
    const Cia402Fault keep = fault_;
    (void)service(wait_s);
    fault_ = keep;
  }
  return Error::kNone;
}

Error Cia402Hal::enable_drive(int d) {
  std::uint32_t sw = 0;
  ASLPD_TRY(sdo_read(d, 0x6041, 0, sw));
  PowerState st = decode_statusword(static_cast<std::uint16_t>(sw));
  if (st == PowerState::kFault || st == PowerState::kFaultReactionActive) {
    // Fault-report policy (fault_report.cpp): no reset at bring-up without clear_faults.
    ASLPD_TRY(fault_reset_gate(d, static_cast<std::uint16_t>(sw)));
    ASLPD_TRY(sdo_write(d, 0x6040, 0, controlword::kDisableVoltage, 2));
    ASLPD_TRY(sdo_write(d, 0x6040, 0, controlword::kFaultReset, 2));  // rising edge of bit 7
    if (wait_state(d, PowerState::kSwitchOnDisabled) != Error::kNone) {
      fault_.error = Error::kDriveInFault;
      return Error::kDriveInFault;
    }
    st = PowerState::kSwitchOnDisabled;
  }
  if (st != PowerState::kOperationEnabled) {
    // No torque from an earlier run may act when the power stage comes on; the holding
    // torque is written just before "enable operation" (preload_torque).
    ASLPD_TRY(sdo_write(d, 0x6071, 0, 0, 2));
    ASLPD_TRY(sdo_write(d, 0x6060, 0, static_cast<std::uint8_t>(kModeCst), 1));
    if (st == PowerState::kQuickStopActive) {
      ASLPD_TRY(sdo_write(d, 0x6040, 0, controlword::kDisableVoltage, 2));
      ASLPD_TRY(wait_state(d, PowerState::kSwitchOnDisabled));
    }
    ASLPD_TRY(sdo_write(d, 0x6040, 0, controlword::kShutdown, 2));
    ASLPD_TRY(wait_state(d, PowerState::kReadyToSwitchOn));
    ASLPD_TRY(sdo_write(d, 0x6040, 0, controlword::kSwitchOn, 2));
    ASLPD_TRY(wait_state(d, PowerState::kSwitchedOn));
    ASLPD_TRY(preload_torque(d));
    ASLPD_TRY(sdo_write(d, 0x6040, 0, controlword::kEnableOperation, 2));
    ASLPD_TRY(wait_state(d, PowerState::kOperationEnabled));
  }
  std::uint32_t mode = 0;
  ASLPD_TRY(sdo_read(d, 0x6061, 0, mode));
  info_[d].mode_display = static_cast<std::int8_t>(mode & 0xFFu);
  if (info_[d].mode_display != kModeCst) {
    fail(Error::kModeNotReached, d);
    fault_.value = static_cast<double>(info_[d].mode_display);
    return Error::kModeNotReached;
  }
  // Only now, with the power stage on and the holding torque in force, may the brake open.
  return set_brake(d, false, cfg_.drive[d].brake_release_s);
}

Error Cia402Hal::bring_up() {
  next_heartbeat_ns_ = bus_.now_ns();
  for (int d = 0; d < cfg_.drives; ++d) last_heartbeat_ns_[d] = 0;
  ASLPD_TRY(wait_boot_ups());
  // Every drive is checked before any is configured: a drive that refuses (scale, absent
  // object) leaves every drive as it booted, with nothing that carries a torque sent.
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(check_drive(d));
  // Fault-report policy (fault_report.cpp): a drive in Fault refuses before any is configured.
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(check_boot_fault(d));
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(configure_drive(d));
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(send(nmt(NmtCommand::kStart, cfg_.drive[d].node_id)));
  for (int d = 0; d < cfg_.drives; ++d) ASLPD_TRY(enable_drive(d));
  return Error::kNone;
}

Code Cia402Hal::activate() {
  if (!configured_) return Code::kConfigNotConfigured;
  fault_ = {};
  running_ = false;
  active_ = false;
  for (int d = 0; d < kMaxDrives; ++d) reboot_seen_[d] = false;
  note_count_ = 0;
  notes_dropped_ = 0;
  const Error e = bring_up();
  if (e != Error::kNone) {
    // Leave nothing half-enabled: the safe-stop reaction over SDO, best effort.
    const Cia402Fault keep = fault_;
    for (int d = 0; d < cfg_.drives; ++d) {
      (void)sdo_write(d, 0x6040, 0,
                      cfg_.drive[d].reaction == SafeStopReaction::kQuickStop
                          ? controlword::kQuickStop
                          : controlword::kDisableVoltage,
                      2);
    }
    fault_ = keep;
    return to_code(e);
  }
  active_ = true;
  safe_stopped_ = false;
  return Code::kOk;
}

Code Cia402Hal::prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) {
  if (!configured_) return Code::kConfigNotConfigured;
  if (!active_) return Code::kConfigState;
  const int n = cfg_.drives;
  if (q0_rad.size() != n || qdot0_rad_s.size() != n) return Code::kConfigJointCount;
  const bool was_prepared = prepared_;
  running_ = false;
  prepared_ = false;
  fault_ = {};
  // The TPDOs of the last SYNC (write_torque sent it) may still be on their way (over a
  // real bus they are): wait for them (bounded), or they would pass for SYNC 0's below.
  // Back to back iterations without a reset (the return move) have no SDO traffic here
  // that would otherwise give them time to arrive.
  if (was_prepared && !safe_stopped_ && sync_sent_ >= 0) {
    const std::uint32_t all = (n >= 32) ? 0xFFFFFFFFu : ((1u << n) - 1u);
    const std::int64_t until = bus_.now_ns() + ns(cfg_.tpdo_timeout_s);
    while (got_mask_ != all && bus_.receive(rx_, until) == BusResult::kOk) {
      dispatch(rx_, bus_.now_ns());
    }
  }
  // Drain what else arrived, noting statuswords and EMCYs.
  while (bus_.receive(rx_, bus_.now_ns()) == BusResult::kOk) dispatch(rx_, bus_.now_ns());
  if (fault_.error != Error::kNone) return to_code(fault_.error);
  for (int d = 0; d < n; ++d) {
    if (info_[d].state != PowerState::kOperationEnabled || safe_stopped_) {
      if (const Error e = enable_drive(d); e != Error::kNone) return to_code(e);
    }
  }
  if (cfg_.simulation_reset) {
    for (int d = 0; d < n; ++d) {
      if (const Error e = sdo_write(d, kSimResetIndex, 1, float_bits(q0_rad(d)), 4); e != Error::kNone) {
        return to_code(e);
      }
      if (const Error e = sdo_write(d, kSimResetIndex, 2, float_bits(qdot0_rad_s(d)), 4);
          e != Error::kNone) {
        return to_code(e);
      }
    }
    if (const Error e = sdo_write(0, kSimResetIndex, 3, 1, 1); e != Error::kNone) return to_code(e);
  }
  for (int d = 0; d < n; ++d) {
    have_prev_[d] = false;
    malformed_[d] = 0;
  }
  // A boot-up since bring-up, seen by any receive above or between the iterations: the
  // drive is pre-operational with its defaults, not the drive we configured. Checked last,
  // after every receive of this call, so none can slip in before running_ is set.
  for (int d = 0; d < n; ++d) {
    if (reboot_seen_[d]) {
      const Code c = fail(Error::kUnexpectedBootUp, d);
      fault_.tick = 0;  // refused before SYNC 0 of the iteration
      return c;
    }
  }
  safe_stopped_ = false;
  safe_stop_sync_ = -1;
  safe_stop_tick_ = -1;
  have_tick_ = -1;
  got_mask_ = 0;
  reset_statusword_watch();  // statusword bit 11/12 policy (run_watch.cpp): per iteration
  running_ = true;
  // Stamped before the send: a stop (SIGSTOP) taken on the way out of the syscall must
  // still count as a pause.
  const std::int64_t t_sync = bus_.now_ns();
  if (const Error e = send(sync()); e != Error::kNone) return fail(e, -1);
  last_sync_ns_ = t_sync;
  ++counters_.syncs_sent;
  ++sync_total_;
  sync_sent_ = 0;
  prepared_ = true;
  return Code::kOk;
}

Code Cia402Hal::read_state(Tick k, hal::JointState& out) {
  if (!prepared_) return Code::kConfigState;
  if (safe_stopped_) return Code::kHalSafeStopped;
  const int n = cfg_.drives;
  if (k != have_tick_) {
    if (k != sync_sent_) {
      // Not the SYNC we are at: hand back what we have, labelled with its true tick.
      out.sample_tick = have_tick_;
      return Code::kOk;
    }
    const std::uint32_t all = (n >= 32) ? 0xFFFFFFFFu : ((1u << n) - 1u);
    const std::int64_t until = bus_.now_ns() + ns(cfg_.tpdo_timeout_s);
    while (got_mask_ != all) {
      const BusResult r = bus_.receive(rx_, until);
      if (r == BusResult::kTimeout) {
        if (stalled(bus_.now_ns(), k)) return to_code(fault_.error);  // we slept, not the drive
        int missing = 0;
        while (missing < n && (got_mask_ & (1u << missing)) != 0) ++missing;
        const Code c = fail(Error::kTpdoTimeout, missing);
        fault_.tick = k;
        return c;
      }
      if (r != BusResult::kOk) {
        const Code c = fail(bus_error(r, Error::kReceiveFailed), -1);
        fault_.tick = k;
        return c;
      }
      const std::int64_t now = bus_.now_ns();
      dispatch(rx_, now);
      if (fault_.error != Error::kNone) return to_code(fault_.error);
    }
    const std::int64_t now = bus_.now_ns();
    // Woken after a pause longer than the drives' RPDO deadline: they have stopped by
    // themselves (or are about to); these samples must not drive a new command.
    if (stalled(now, k)) return to_code(fault_.error);
    if (!check_heartbeats(now)) {
      fault_.tick = k;
      return to_code(fault_.error);
    }
    // Statusword bit 12/11 policy (run_watch.cpp): a drive ignoring the torque is a fault.
    if (!watch_statusword(k)) return to_code(fault_.error);
    if (fault_.error != Error::kNone) return to_code(fault_.error);
    // Convert once per new sample (a second read of the same tick returns the same values).
    for (int d = 0; d < n; ++d) {
      const DriveConfig& dc = cfg_.drive[d];
      const double sign = static_cast<double>(dc.scale.sign);
      const double q = sign * static_cast<double>(tpdo_[d].position) * dc.scale.position_lsb_rad() +
                       dc.scale.position_offset_rad;
      double v = sign * static_cast<double>(tpdo_[d].velocity) * dc.scale.velocity_lsb_rad_s();
      const double step_rad =
          static_cast<double>(static_cast<std::int64_t>(tpdo_[d].position) - prev_position_[d]) *
          dc.scale.position_lsb_rad();
      if (have_prev_[d] && !(std::fabs(step_rad) <= max_step_rad_[d])) {
        const Code c = fail(Error::kImplausibleFeedback, d);
        fault_.tick = k;
        fault_.value = step_rad;
        fault_.limit = max_step_rad_[d];
        return c;
      }
      if (dc.velocity_from_position && have_prev_[d]) v = sign * step_rad / period_s_;
      have_prev_[d] = true;
      prev_position_[d] = tpdo_[d].position;
      if (!(q >= dc.min_position_rad && q <= dc.max_position_rad)) {
        const Code c = fail(Error::kPositionLimit, d);
        fault_.tick = k;
        fault_.value = q;
        fault_.limit = q < dc.min_position_rad ? dc.min_position_rad : dc.max_position_rad;
        return c;
      }
      if (!(std::fabs(v) <= dc.max_velocity_rad_s)) {
        const Code c = fail(Error::kVelocityLimit, d);
        fault_.tick = k;
        fault_.value = v;
        fault_.limit = dc.max_velocity_rad_s;
        return c;
      }
      q_rad_[d] = q;
      qdot_rad_s_[d] = v;
    }
    have_tick_ = k;
  }
  out.q_rad.resize(n);
  out.qdot_rad_s.resize(n);
  for (int d = 0; d < n; ++d) {
    out.q_rad(d) = q_rad_[d];
    out.qdot_rad_s(d) = qdot_rad_s_[d];
  }
  out.sample_tick = have_tick_;
  return Code::kOk;
}

Code Cia402Hal::write_torque(Tick k, const JointVector& torque_Nm) {
  if (!prepared_) return Code::kConfigState;
  if (safe_stopped_) return Code::kHalSafeStopped;
  const int n = cfg_.drives;
  if (torque_Nm.size() != n) return Code::kConfigJointCount;
  if (k != have_tick_) {
    const Code c = fail(Error::kOutOfOrder, -1);
    fault_.tick = k;
    return c;
  }
  // Paused between the read and this write (SIGSTOP, host stall): do not resume blindly.
  // t_cmd is taken before the sends: the drives' deadlines run from these RPDOs, and a
  // stop taken inside a send() must still count as a pause at the next check.
  const std::int64_t t_cmd = bus_.now_ns();
  if (stalled(t_cmd, k)) return to_code(fault_.error);
  Frame frames[kMaxDrives];
  std::int16_t pms[kMaxDrives]{};
  for (int d = 0; d < n; ++d) {
    const DriveConfig& dc = cfg_.drive[d];
    const double t = torque_Nm(d);
    if (!(std::fabs(t) <= dc.max_torque_Nm)) {
      const Code c = fail(Error::kTorqueLimit, d);
      fault_.tick = k;
      fault_.value = t;
      fault_.limit = dc.max_torque_Nm;
      return c;  // nothing of this tick is sent: the drives keep last tick's command
    }
    // Round to nearest: truncation would bias every command towards zero by half a step.
    const long long pm = std::llround(static_cast<double>(dc.scale.sign) * t / dc.scale.torque_lsb_Nm());
    pms[d] = static_cast<std::int16_t>(pm);
    frames[d] = encode_rpdo(plan_[d], controlword::kEnableOperation, pms[d]);
  }
  for (int d = 0; d < n; ++d) last_pm_[d] = pms[d];
  for (int d = 0; d < n; ++d) {
    // Again before every send: a SIGSTOP takes effect on the way out of a syscall, so a
    // stop inside the previous drive's send() wakes up here, not before the check above
    // (seen in CI's fault matrix: a torque command to node 2 after the drives had stopped).
    if (d > 0 && stalled(bus_.now_ns(), k)) return to_code(fault_.error);
    if (const Error e = send(frames[d]); e != Error::kNone) {
      const Code c = fail(e, d);
      fault_.tick = k;
      return c;
    }
  }
  service_heartbeat(bus_.now_ns());
  got_mask_ = 0;
  if (stalled(bus_.now_ns(), k)) return to_code(fault_.error);  // no SYNC to act on it either
  if (const Error e = send(sync()); e != Error::kNone) {
    const Code c = fail(e, -1);
    fault_.tick = k;
    return c;
  }
  last_sync_ns_ = t_cmd;
  ++counters_.syncs_sent;
  ++sync_total_;
  sync_sent_ = k + 1;
  return Code::kOk;
}

Code Cia402Hal::request_safe_stop(const FaultDetail& why) {
  (void)why;
  if (!active_ || safe_stopped_) return Code::kOk;
  safe_stopped_ = true;
  running_ = false;
  ++counters_.safe_stops;
  const int n = cfg_.drives;
  // A refused frame (TX queue full) is retried within safe_stop_confirm_s: the stop must
  // get out if the bus can carry it at all.
  const std::int64_t until = bus_.now_ns() + ns(cfg_.safe_stop_confirm_s);
  for (int d = 0; d < n; ++d) {
    stop_frame_[d] = Frame{};  // brake policy (brake_pdo.cpp): len 0 = no stop frame sent
    const PowerState st = decode_statusword(statusword_[d]);
    if (st == PowerState::kFault || st == PowerState::kFaultReactionActive) continue;
    const std::uint16_t cw = cfg_.drive[d].reaction == SafeStopReaction::kQuickStop
                                 ? controlword::kQuickStop
                                 : controlword::kDisableVoltage;
    // Not zero with the quick stop: a drive that keeps applying 0x6071 while it ramps (or
    // in "quick stop active", options 5..8) must keep holding the arm. The holding torque at
    // the last measured position, else the last command (docs/cia402.md, safe stop).
    bool hold_ok = false;
    std::int16_t pm = have_tick_ >= 0 ? hold_pm(d, q_rad_, hold_ok) : 0;
    if (!hold_ok || gravity_ == nullptr) pm = last_pm_[d];
    stop_frame_[d] = encode_rpdo(plan_[d], cw, pm);
    (void)send_until(stop_frame_[d], until);
  }
  // The SYNC makes the synchronous RPDO act now, not one period later than needed.
  (void)send_until(sync(), until);
  ++counters_.syncs_sent;
  ++sync_total_;
  safe_stop_sync_ = sync_total_;
  safe_stop_tick_ = sync_sent_;
  // Brake policy (brake_pdo.cpp): then the brake bit in the RPDO, with its own SYNC.
  apply_brakes_by_pdo(until);
  // Confirmation from the statusword events (TPDO2), bounded.
  const auto confirmed = [&]() {
    int c = 0;
    for (int d = 0; d < n; ++d) c += safe_state(decode_statusword(statusword_[d])) ? 1 : 0;
    return c;
  };
  while (confirmed() < n) {
    const BusResult r = bus_.receive(rx_, until);
    if (r != BusResult::kOk) break;
    dispatch(rx_, bus_.now_ns());
  }
  Code result = Code::kOk;
  if (confirmed() < n) {
    // Fallback: the controlword over SDO (acts at once, asynchronous).
    for (int d = 0; d < n; ++d) {
      if (safe_state(decode_statusword(statusword_[d]))) continue;
      const std::uint16_t cw = cfg_.drive[d].reaction == SafeStopReaction::kQuickStop
                                   ? controlword::kQuickStop
                                   : controlword::kDisableVoltage;
      const Cia402Fault keep = fault_;
      std::uint32_t sw = 0;
      if (sdo_write(d, 0x6040, 0, cw, 2) == Error::kNone && sdo_read(d, 0x6041, 0, sw) == Error::kNone) {
        statusword_[d] = static_cast<std::uint16_t>(sw);
      }
      fault_ = keep;
      if (!safe_state(decode_statusword(statusword_[d]))) {
        if (fault_.error == Error::kNone) fail(Error::kSafeStopUnconfirmed, d);
        result = Code::kHalTimeout;
      }
    }
  }
  safe_confirmed_ = confirmed();
  for (int d = 0; d < n; ++d) info_[d].state = decode_statusword(statusword_[d]);
  return result;
}

Code Cia402Hal::service(double for_s) {
  const std::int64_t until = bus_.now_ns() + ns(for_s);
  for (;;) {
    const std::int64_t now = bus_.now_ns();
    if (now >= until) break;
    service_heartbeat(now);
    const std::int64_t wake = next_heartbeat_ns_ < until ? next_heartbeat_ns_ : until;
    if (bus_.receive(rx_, wake) == BusResult::kOk) dispatch(rx_, bus_.now_ns());
  }
  if (active_ && !check_heartbeats(bus_.now_ns())) return to_code(fault_.error);
  return fault_.error == Error::kNone ? Code::kOk : to_code(fault_.error);
}

Code Cia402Hal::deactivate() {
  if (!active_) return Code::kOk;
  running_ = false;
  prepared_ = false;
  const Cia402Fault keep = fault_;
  Code result = Code::kOk;
  for (int d = 0; d < cfg_.drives; ++d) {
    std::uint32_t sw = 0;
    if (sdo_read(d, 0x6041, 0, sw) != Error::kNone) {
      result = Code::kHalTimeout;
      continue;
    }
    PowerState st = decode_statusword(static_cast<std::uint16_t>(sw));
    // The brake holds the arm before the power stage goes off (and stays applied).
    if (set_brake(d, true, st == PowerState::kOperationEnabled ? cfg_.drive[d].brake_apply_s : 0.0) !=
        Error::kNone) {
      result = Code::kHalTimeout;
    }
    if (st == PowerState::kOperationEnabled) {
      // Orderly: the configured stop reaction first, then the power stage off.
      const std::uint16_t cw = cfg_.drive[d].reaction == SafeStopReaction::kQuickStop
                                   ? controlword::kQuickStop
                                   : controlword::kDisableVoltage;
      (void)sdo_write(d, 0x6040, 0, cw, 2);
    }
    if (st != PowerState::kFault) {
      if (sdo_write(d, 0x6040, 0, controlword::kDisableVoltage, 2) != Error::kNone ||
          wait_state(d, PowerState::kSwitchOnDisabled) != Error::kNone) {
        result = Code::kHalTimeout;
      }
    }
  }
  for (int d = 0; d < cfg_.drives; ++d) (void)send(nmt(NmtCommand::kStop, cfg_.drive[d].node_id));
  if (result == Code::kOk) fault_ = keep;
  active_ = false;
  return result;
}

#undef ASLPD_TRY

}  // namespace aslpd::cia402
