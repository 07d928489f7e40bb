// The CiA 402 power state machine and the NMT / boot life of each node: controlword
// transitions (from SDO at once, from RPDO at SYNC), the statusword, quick stop per 0x605A,
// faults with EMCY and fault reset, the 0x6007 reaction to a lost master, the drive's own
// brake latch when its power stage goes off, boot-up (slow-boot: late), NMT commands, and
// the faulted-at-boot personality's fault after boot-up. Cost: O(1) per event (plus the
// event TPDOs of a state change, O(PDOs x mapped objects)).
#include "node.hpp"

namespace aslpd::sim {

using namespace vd;

namespace {
// 0x1001 for an error code (CiA 301: bit 0 generic, bit 1 current, bit 4 communication).
std::uint8_t error_register(std::uint32_t code) {
  return (code & 0xF000u) == 0x8000u   ? 0x11
         : (code & 0xF000u) == 0x2000u ? 0x03
                                       : 0x01;
}
}  // namespace

void VirtualDrives::emcy(int i, std::uint16_t code) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.last_emcy = code;
  const std::uint8_t reg = code == 0 ? 0 : error_register(code);
  n.set(0x1001, 0, reg);
  n.set(0x603F, 0, code);
  if (n.nmt != 0x05 && n.nmt != 0x7F) return;  // EMCY only in pre-operational / operational
  CanFrame f = frame(0x080u + n.p.node_id, 8);
  f.data[0] = static_cast<std::uint8_t>(code & 0xFFu);
  f.data[1] = static_cast<std::uint8_t>(code >> 8);
  f.data[2] = reg;
  emit(f);
  ++counters_.emcys_sent;
}

void VirtualDrives::set_state(int i, DriveState s) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool entering = s == DriveState::kOperationEnabled && n.state != s;
  const auto powered = [](DriveState x) {
    return x == DriveState::kOperationEnabled || x == DriveState::kQuickStopActive;
  };
  // Wall mode: a fault / quick stop with a ramp option keeps the power stage on until the
  // torque has ramped to zero (fault_reaction.cpp); any other change ends a ramp.
  const bool ramp = wall() && begin_ramp(i, s);
  if (!ramp) {
    // Power stage off: brake on (a ramp still running counts as powered).
    if ((powered(n.state) || n.ramping) && !powered(s)) n.brake_forced = true;
    n.ramping = false;
  }
  if (entering) n.brake_forced = false;
  if (wall() && n.state == DriveState::kOperationEnabled && s != n.state) begin_stop(i);
  if (entering) n.stop_active = false;
  n.state = s;
  if (s != DriveState::kOperationEnabled) {
    n.active_torque_pm = 0;
    n.limit_active = false;
  }
  if (entering) {
    // The power stage comes on with the target torque in force now (limited by 0x6072):
    // what a vertical arm gets in the first instant. Recorded for the tests (and 0x2F01).
    n.active_torque_pm = n.applied_torque_pm(n.limit_active);
    n.enable_torque_pm = n.active_torque_pm;
    ++n.enables;
    n.set(0x2F01, 0, static_cast<std::uint16_t>(n.enable_torque_pm));
  }
  n.set(0x6041, 0, n.statusword());
  check_brake(i);
  update_hold();
  emit_events(i);
}

// An open master-controlled brake on a node whose power stage is not on: the arm would
// fall (the simulation still holds it, but counts the moment for the tests).
void VirtualDrives::check_brake(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool drop =
      n.master_brake() && !n.brake_applied() && n.state != DriveState::kOperationEnabled;
  if (drop && !n.dropping) ++n.brake_drops;
  n.dropping = drop;
  const bool applied = n.brake_applied();
  if (applied && !n.brake_was_applied) {
    n.brake_applied_ns = now_ns_;
    n.brake_grip_ns = now_ns_ + static_cast<std::int64_t>(n.p.brake_engage_s * 1e9);
  }
  n.brake_was_applied = applied;
}

void VirtualDrives::enter_fault(int i, std::uint16_t code) {
  emcy(i, code);
  set_state(i, DriveState::kFault);
}

void VirtualDrives::abort_connection(int i, std::uint16_t code) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const std::int16_t option = n.abort_option();
  if (option == 1) {
    enter_fault(i, code);
    return;
  }
  emcy(i, code);
  if (n.state == DriveState::kNotReady || n.state == DriveState::kSwitchOnDisabled ||
      n.state == DriveState::kFault) {
    return;
  }
  if (option == 2) set_state(i, DriveState::kSwitchOnDisabled);
  if (option == 3) controlword(i, 0x0002);
}

void VirtualDrives::controlword(int i, std::uint16_t cw) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool reset_edge = (cw & 0x80u) != 0 && (n.last_cw & 0x80u) == 0;
  n.last_cw = cw;
  n.set(0x6040, 0, cw);
  const DriveState s = n.state;
  if (s == DriveState::kFault) {
    if (reset_edge && !n.ramping) {  // no fault reset while the fault reaction runs
      n.set(0x603F, 0, 0);
      n.set(0x1001, 0, 0);
      if (n.is(Personality::kFaultedAtBoot)) {
        // The boot fault is gone for good; "error reset / no error" EMCY (code 0x0000).
        n.boot_fault_cleared = true;
        n.last_emcy = 0;
        if (n.nmt == 0x05 || n.nmt == 0x7F) {
          emit(frame(0x080u + n.p.node_id, 8));
          ++counters_.emcys_sent;
        }
      }
      set_state(i, DriveState::kSwitchOnDisabled);
    }
    return;
  }
  if ((cw & 0x80u) != 0) return;  // fault reset bit set outside fault: no transition
  const bool disable_voltage = (cw & 0x02u) == 0;
  const bool quick_stop = !disable_voltage && (cw & 0x04u) == 0;
  const bool shutdown = (cw & 0x07u) == 0x06u;
  const bool switch_on = (cw & 0x0Fu) == 0x07u;
  const bool enable = (cw & 0x0Fu) == 0x0Fu;
  switch (s) {
    case DriveState::kSwitchOnDisabled:
      if (shutdown) set_state(i, DriveState::kReady);
      break;
    case DriveState::kReady:
      if (disable_voltage || quick_stop)
        set_state(i, DriveState::kSwitchOnDisabled);
      else if (switch_on)
        set_state(i, DriveState::kSwitchedOn);
      else if (enable)
        set_state(i, DriveState::kOperationEnabled);
      break;
    case DriveState::kSwitchedOn:
      if (disable_voltage || quick_stop)
        set_state(i, DriveState::kSwitchOnDisabled);
      else if (shutdown)
        set_state(i, DriveState::kReady);
      else if (enable)
        set_state(i, DriveState::kOperationEnabled);
      break;
    case DriveState::kOperationEnabled:
      if (disable_voltage)
        set_state(i, DriveState::kSwitchOnDisabled);
      else if (quick_stop)
        begin_quick_stop(i);  // fault_reaction.cpp
      else if (shutdown)
        set_state(i, DriveState::kReady);
      else if (switch_on)
        set_state(i, DriveState::kSwitchedOn);
      break;
    case DriveState::kQuickStopActive:
      if (disable_voltage)
        set_state(i, DriveState::kSwitchOnDisabled);
      else if (enable)
        set_state(i, DriveState::kOperationEnabled);
      break;
    default:
      break;
  }
}

void VirtualDrives::boot_node(int i, bool whole_node, std::int64_t now_ns) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.comm_defaults();
  // 0x1001 is the live error register, not a stored setting: a reset of the communication
  // leaves a latched fault (0x603F) in it, as a real drive does.
  if (!whole_node && n.get(0x603F, 0) != 0) n.set(0x1001, 0, error_register(n.get(0x603F, 0)));
  if (whole_node) {
    n.app_defaults();
    n.state = DriveState::kNotReady;
    n.limit_active = false;
    // Power-on: the drive's own brake logic holds the (unpowered) axis.
    n.brake_forced = true;
    n.brake_was_applied = true;
    n.brake_applied_ns = now_ns;
    n.brake_grip_ns = now_ns;  // applied before power-on: gripped already
    n.ramping = false;
    n.stop_active = false;
    // faulted-at-boot: the over-current fault is there at every power-on / reset node
    // until a fault reset has cleared it.
    n.boot_fault_pending = n.is(Personality::kFaultedAtBoot) && !n.boot_fault_cleared;
  }
  for (int k = 0; k < kPdos; ++k) {
    n.rpdo_pending[k] = false;
    n.tpdo_sent[k] = false;
    n.tpdo_sync_count[k] = 0;
  }
  n.last_master_hb_ns = 0;
  n.hb_expired = false;
  n.last_rpdo_ns = 0;
  n.rpdo_expired = false;
  if (n.is(Personality::kSlowBoot)) {
    // Silent (NMT state initialising) until poll() sends the boot-up kSlowBootNs later. A
    // power stage that was on reacts to the lost communication now (no EMCY: not allowed
    // while initialising).
    n.nmt = 0x00;
    if (n.state == DriveState::kOperationEnabled || n.state == DriveState::kQuickStopActive) {
      abort_connection(i, 0x8130);
    }
    n.booting = true;
    n.boot_due_ns = now_ns + kSlowBootNs;
    return;
  }
  finish_boot(i, now_ns);
}

void VirtualDrives::finish_boot(int i, std::int64_t now_ns) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.booting = false;
  n.next_heartbeat_ns = now_ns;
  n.nmt = 0x7F;
  const bool boot_fault = n.boot_fault_pending;
  n.boot_fault_pending = false;
  if (n.state == DriveState::kNotReady && !boot_fault)
    set_state(i, DriveState::kSwitchOnDisabled);
  else if (n.state == DriveState::kOperationEnabled || n.state == DriveState::kQuickStopActive) {
    // Communication reset while the power stage is on: treat as the loss of the master.
    abort_connection(i, 0x8130);
  }
  CanFrame f = frame(0x700u + n.p.node_id, 1);
  f.data[0] = 0x00;
  emit(f);
  ++counters_.heartbeats_sent;
  // faulted-at-boot: in Fault from the boot-up on, its EMCY as soon as pre-operational.
  if (boot_fault) enter_fault(i, kBootFaultCode);
}

void VirtualDrives::on_nmt(const CanFrame& in, std::int64_t now_ns) {
  if (in.len != 2) {
    ++counters_.malformed;
    return;
  }
  ++counters_.nmt_commands;
  const std::uint8_t cmd = in.data[0];
  const std::uint8_t target = in.data[1];
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (target != 0 && target != n.p.node_id) continue;
    if (n.booting) continue;  // slow-boot: not listening yet
    const bool was_operational = n.nmt == 0x05;
    switch (cmd) {
      case 0x01:
        n.nmt = 0x05;
        for (int k = 0; k < kPdos; ++k) n.tpdo_sent[k] = false;
        emit_events(i);
        break;
      case 0x02:
      case 0x80:
        n.nmt = cmd == 0x02 ? 0x04 : 0x7F;
        if (was_operational && n.state == DriveState::kOperationEnabled)
          abort_connection(i, 0x8130);
        break;
      case 0x81:
        boot_node(i, true, now_ns);
        break;
      case 0x82:
        boot_node(i, false, now_ns);
        break;
      default:
        ++counters_.malformed;
        break;
    }
  }
}

}  // namespace aslpd::sim
