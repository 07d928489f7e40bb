// One virtual drive: its object dictionary (object_dictionary.hpp) and its runtime state
// (NMT, power state, PDO buffers, timers, brake, held SDO replies), with the few rules that
// read both: the statusword, the torque the power stage applies, the brake. Internal to
// sim/virtual_drives; the concerns that act on a node are in their own files (sdo_server,
// pdo_engine, state_machine, physics_coupling). Memory: fixed arrays, ~2.5 KB per node.
#pragma once

#include <cstdint>

#include "aslpd/sim/virtual_drives.hpp"
#include "object_dictionary.hpp"

namespace aslpd::sim {

using vd::Entry;
using vd::kPdos;

struct VirtualDrives::Node : vd::ObjectDictionary {
  std::uint8_t nmt = 0x00;
  DriveState state = DriveState::kNotReady;
  std::uint16_t last_cw = 0;
  bool rpdo_pending[kPdos]{};
  std::uint8_t rpdo_data[kPdos][8]{};
  std::uint8_t tpdo_last[kPdos][8]{};
  bool tpdo_sent[kPdos]{};
  std::uint32_t tpdo_sync_count[kPdos]{};
  std::int16_t active_torque_pm = 0;
  std::int16_t enable_torque_pm = 0;  // 0x6071 in force at the last entry to operation enabled
  std::uint32_t enables = 0;
  std::uint32_t brake_drops = 0;  // moments the arm had neither power stage nor brake
  bool dropping = false;
  // The drive's own brake latch: set when the power stage goes off (and at power-on), so a
  // master-owned brake is applied whatever 0x60FE:1 says until the master writes 0x60FE:1
  // by SDO or the power stage comes on again (a real drive never leaves a disabled axis
  // unbraked; stale cyclic RPDO data of a master that missed the fault do not release it).
  bool brake_forced = true;
  bool brake_was_applied = true;
  std::int64_t brake_applied_ns = 0;
  bool limit_active = false;        // statusword bit 11: the applied torque was clipped
  bool boot_fault_pending = false;  // faulted-at-boot: fault after the next boot-up
  bool boot_fault_cleared = false;  // faulted-at-boot: a fault reset cleared it for good
  std::int64_t next_heartbeat_ns = 0;
  std::int64_t last_master_hb_ns = 0;  // 0: consumer not started
  bool hb_expired = false;
  std::int64_t last_rpdo_ns = 0;  // 0: RPDO monitor not started
  bool rpdo_expired = false;
  bool silent_tpdo = false;
  bool silent_heartbeat = false;
  std::uint16_t last_emcy = 0;
  float q0 = 0.0f, qdot0 = 0.0f;
  // Held SDO replies, oldest first: kSlowSdo holds one (the master has one in flight), the
  // slow-sdo personality up to kHeldSdo (every reply late, even a master's retry's).
  static constexpr int kHeldSdo = 4;
  int sdo_held = 0;
  CanFrame sdo_reply[kHeldSdo]{};
  std::int64_t sdo_due_ns[kHeldSdo]{};
  bool booting = false;  // slow-boot: reset done, boot-up not yet sent
  std::int64_t boot_due_ns = 0;
  std::int32_t position_jump = 0;  // kAbsurdTpdo: added to the next TPDO's 0x6064
  // Wall mode (wall_clock.cpp, fault_reaction.cpp). The brake grips brake_engage_s after it
  // was commanded (brake_grip_ns; at power-on it is gripped already).
  std::int64_t brake_grip_ns = 0;
  // A ramped fault / quick-stop reaction: the power stage is still on, its torque ramps to
  // zero with 0x6087; ramp_final is the state it ends in (fault, switch on disabled, QSA).
  bool ramping = false;
  double ramp_torque_pm = 0.0;
  DriveState ramp_final = DriveState::kFault;
  // The stop monitor of this node's joint: from leaving operation enabled to re-entering it.
  bool stop_active = false;
  bool stop_still = false;           // standstill reached
  double stop_q_rad = 0.0;           // the joint's position when the stop began
  std::int64_t stop_start_ns = 0;
  std::int64_t still_since_ns = -1;  // |qdot| below the threshold since (-1: not)

  bool master_brake() { return (get(0x60FE, 2) & 1u) != 0; }
  // Applied: the master's output bit when it owns the brake, else the drive's own logic
  // (applied whenever the power stage is not in operation enabled).
  // Whatever the owner, the drive's own latch (power stage went off) applies it too.
  // Wall mode: during a ramped reaction the power stage is still on, so the drive's own
  // logic does not apply the brake before the ramp's end (never true in SYNC-locked mode).
  bool brake_applied() {
    if (ramping && !master_brake()) return false;
    return master_brake() ? brake_forced || (get(0x60FE, 1) & 1u) != 0
                          : state != DriveState::kOperationEnabled;
  }
  // The torque (per mille of 0x6076) the power stage applies from 0x6071, and whether it was
  // clipped (statusword bit 11): by 0x6072, or by current-limit's internal limit below it.
  // torque-ignored applies none (a drive in the wrong internal mode).
  std::int16_t applied_torque_pm(bool& clipped) {
    clipped = false;
    if (is(Personality::kTorqueIgnored)) return 0;
    auto pm = static_cast<std::int32_t>(static_cast<std::int16_t>(get(0x6071, 0)));
    auto max = static_cast<std::int32_t>(get(0x6072, 0));
    if (is(Personality::kCurrentLimit) && max > kCurrentLimitPermille) max = kCurrentLimitPermille;
    if (pm > max || pm < -max) {
      clipped = true;
      pm = pm > max ? max : -max;
    }
    return static_cast<std::int16_t>(pm);
  }
  std::uint16_t statusword() {
    switch (state) {
      case DriveState::kNotReady:
        return 0x0000;
      case DriveState::kSwitchOnDisabled:
        return 0x0240;
      case DriveState::kReady:
        return 0x0231;
      case DriveState::kSwitchedOn:
        return 0x0233;
      case DriveState::kOperationEnabled: {
        // Bit 12 in CST: "drive follows the command value" (target torque used); bit 11
        // internal limit active.
        const bool follows = get(0x6061, 0) == 10 && !is(Personality::kTorqueIgnored);
        return static_cast<std::uint16_t>(0x0237u | (follows ? 0x1000u : 0u) |
                                          (limit_active ? 0x0800u : 0u));
      }
      case DriveState::kQuickStopActive:
        return 0x0217;
      case DriveState::kFault:
        // Wall mode: "fault reaction active" while the reaction ramps the torque.
        return ramping ? 0x021F : 0x0208;
    }
    return 0;
  }
};

}  // namespace aslpd::sim
