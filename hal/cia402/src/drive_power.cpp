// DrivePower (master/drive_power.hpp): the CiA 402 power state machine per drive, the
// preload and the holding brake, over SDO.
#include "aslpd/cia402/master/drive_power.hpp"

#include <cmath>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/master/nmt_supervisor.hpp"
#include "aslpd/cia402/master/sdo_client.hpp"
#include "try_error.hpp"

namespace aslpd::cia402 {

namespace {
constexpr std::uint32_t kBrakeBit = 0x1u;  // 0x60FE:1/2 bit 0, "set brake" (CiA 402)
}  // namespace

void DrivePower::configure(int drives) {
  g_q_rad_.setZero(drives);
  g_torque_Nm_.setZero(drives);
}

PowerState DrivePower::observe(int d, std::uint16_t statusword) {
  statusword_[d] = statusword;
  const PowerState st = decode_statusword(statusword);
  info_[d].state = st;
  return st;
}

std::uint16_t DrivePower::reaction_controlword(int d) const {
  return link_.cfg().drive[d].reaction == SafeStopReaction::kQuickStop
             ? controlword::kQuickStop
             : controlword::kDisableVoltage;
}

Error DrivePower::wait_state(int d, PowerState wanted) {
  const std::int64_t until = link_.now_ns() + Link::ns(link_.cfg().drive[d].state_timeout_s);
  std::uint32_t sw = 0;
  for (;;) {
    ASLPD_TRY(sdo_.read(d, 0x6041, 0, sw));
    const PowerState st = observe(d, static_cast<std::uint16_t>(sw));
    if (st == wanted) return Error::kNone;
    if (link_.now_ns() >= until) {
      Cia402Fault& fault = link_.fault();
      link_.fail(Error::kStateTimeout, d);
      fault.state = st;
      fault.wanted = wanted;
      fault.statusword = statusword_[d];
      return Error::kStateTimeout;
    }
  }
}

std::int16_t DrivePower::hold_pm(int d, const double* q_rad, bool& ok) {
  ok = true;
  if (gravity_ == nullptr) return 0;
  const Cia402Config& cfg = link_.cfg();
  for (int i = 0; i < cfg.drives; ++i) g_q_rad_(i) = q_rad[i];
  gravity_->holding_torque(g_q_rad_, g_torque_Nm_);
  const JointVector& t = g_torque_Nm_;
  const DriveConfig& dc = cfg.drive[d];
  const double torque = t.size() == cfg.drives ? t(d) : std::nan("");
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
Error DrivePower::preload_torque(int d) {
  preload_pm_[d] = 0;
  if (gravity_ == nullptr) return Error::kNone;
  const Cia402Config& cfg = link_.cfg();
  double q[kMaxDrives]{};
  for (int i = 0; i < cfg.drives; ++i) {
    std::uint32_t counts = 0;
    ASLPD_TRY(sdo_.read(i, 0x6064, 0, counts));
    const JointScale& s = cfg.drive[i].scale;
    q[i] = static_cast<double>(s.sign) * static_cast<double>(static_cast<std::int32_t>(counts)) *
               s.position_lsb_rad() +
           s.position_offset_rad;
  }
  bool ok = true;
  const std::int16_t pm = hold_pm(d, q, ok);
  if (!ok) {
    Cia402Fault& fault = link_.fault();
    link_.fail(Error::kTorqueLimit, d);
    fault.value = g_torque_Nm_.size() == cfg.drives ? g_torque_Nm_(d) : 0.0;
    fault.limit = cfg.drive[d].max_torque_Nm;
    return Error::kTorqueLimit;
  }
  ASLPD_TRY(sdo_.write(d, 0x6071, 0, static_cast<std::uint16_t>(pm), 2));
  preload_pm_[d] = pm;
  last_pm_[d] = pm;
  return Error::kNone;
}

// 0x60FE:1 bit 0 ("set brake"): 1 applies the holding brake. Then waits wait_s (the brake's
// mechanical time) with the heartbeat served, so nothing moves before it has acted.
Error DrivePower::set_brake(int d, bool applied, double wait_s) {
  if (!link_.cfg().drive[d].brake_control) return Error::kNone;
  ASLPD_TRY(sdo_.write(d, 0x60FE, 1, applied ? kBrakeBit : 0u, 4));
  if (wait_s > 0.0) {
    const Cia402Fault keep = link_.fault();
    (void)nmt_.idle(wait_s);
    link_.fault() = keep;
  }
  return Error::kNone;
}

Error DrivePower::enable_drive(int d) {
  std::uint32_t sw = 0;
  ASLPD_TRY(sdo_.read(d, 0x6041, 0, sw));
  PowerState st = decode_statusword(static_cast<std::uint16_t>(sw));
  if (st == PowerState::kFault || st == PowerState::kFaultReactionActive) {
    // Fault-report policy (fault_report.cpp): no reset at bring-up without clear_faults.
    if (fault_gate_ != nullptr) ASLPD_TRY(fault_gate_(gate_ctx_, d, static_cast<std::uint16_t>(sw)));
    ASLPD_TRY(sdo_.write(d, 0x6040, 0, controlword::kDisableVoltage, 2));
    ASLPD_TRY(sdo_.write(d, 0x6040, 0, controlword::kFaultReset, 2));  // rising edge of bit 7
    if (wait_state(d, PowerState::kSwitchOnDisabled) != Error::kNone) {
      link_.fault().error = Error::kDriveInFault;
      return Error::kDriveInFault;
    }
    st = PowerState::kSwitchOnDisabled;
  }
  if (st != PowerState::kOperationEnabled) {
    // No torque from an earlier run may act when the power stage comes on; the holding
    // torque is written just before "enable operation" (preload_torque).
    ASLPD_TRY(sdo_.write(d, 0x6071, 0, 0, 2));
    ASLPD_TRY(sdo_.write(d, 0x6060, 0, static_cast<std::uint8_t>(kModeCst), 1));
    if (st == PowerState::kQuickStopActive) {
      ASLPD_TRY(sdo_.write(d, 0x6040, 0, controlword::kDisableVoltage, 2));
      ASLPD_TRY(wait_state(d, PowerState::kSwitchOnDisabled));
    }
    ASLPD_TRY(sdo_.write(d, 0x6040, 0, controlword::kShutdown, 2));
    ASLPD_TRY(wait_state(d, PowerState::kReadyToSwitchOn));
    ASLPD_TRY(sdo_.write(d, 0x6040, 0, controlword::kSwitchOn, 2));
    ASLPD_TRY(wait_state(d, PowerState::kSwitchedOn));
    ASLPD_TRY(preload_torque(d));
    ASLPD_TRY(sdo_.write(d, 0x6040, 0, controlword::kEnableOperation, 2));
    ASLPD_TRY(wait_state(d, PowerState::kOperationEnabled));
  }
  std::uint32_t mode = 0;
  ASLPD_TRY(sdo_.read(d, 0x6061, 0, mode));
  info_[d].mode_display = static_cast<std::int8_t>(mode & 0xFFu);
  if (info_[d].mode_display != kModeCst) {
    link_.fail(Error::kModeNotReached, d);
    link_.fault().value = static_cast<double>(info_[d].mode_display);
    return Error::kModeNotReached;
  }
  // Only now, with the power stage on and the holding torque in force, may the brake open.
  return set_brake(d, false, link_.cfg().drive[d].brake_release_s);
}

bool DrivePower::shut_down(int d) {
  std::uint32_t sw = 0;
  if (sdo_.read(d, 0x6041, 0, sw) != Error::kNone) return false;
  bool ok = true;
  const PowerState st = decode_statusword(static_cast<std::uint16_t>(sw));
  // The brake holds the arm before the power stage goes off (and stays applied).
  if (set_brake(d, true,
                st == PowerState::kOperationEnabled ? link_.cfg().drive[d].brake_apply_s : 0.0) !=
      Error::kNone) {
    ok = false;
  }
  if (st == PowerState::kOperationEnabled) {
    // Orderly: the configured stop reaction first, then the power stage off.
    (void)sdo_.write(d, 0x6040, 0, reaction_controlword(d), 2);
  }
  if (st != PowerState::kFault) {
    if (sdo_.write(d, 0x6040, 0, controlword::kDisableVoltage, 2) != Error::kNone ||
        wait_state(d, PowerState::kSwitchOnDisabled) != Error::kNone) {
      ok = false;
    }
  }
  return ok;
}


}  // namespace aslpd::cia402
