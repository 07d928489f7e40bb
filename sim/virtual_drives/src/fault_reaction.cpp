// Fault and quick-stop reactions of the power stage in wall-clock mode (issue 20): which
// reactions ramp the torque (0x605E fault reaction, 0x605A quick stop, reached directly or
// through 0x6007 on a lost master), the ramp's start, and its end (power stage off, the
// brake commanded, the final state). The ramp itself advances per internal step in
// wall_clock.cpp. In SYNC-locked mode none of this runs: the stop there is instantaneous
// (the frozen arm), exactly as before. Cost: O(1) per event, no heap.
//
// Modelling choice (header, "Wall-clock mode"): a CST drive has no velocity loop, so every
// "slow down" option (slow-down ramp, quick-stop ramp, current / voltage limit) ramps the
// *torque* to zero at 0x6087 (per mille of 0x6076 per second). What a real drive does in
// CST varies by vendor; a torque ramp is the reading that keeps the arm's behaviour a
// consequence of the configured objects rather than of a velocity loop we do not simulate.
#include "node.hpp"

namespace aslpd::sim {

const char* to_string(PlantClock c) { return c == PlantClock::kWall ? "wall" : "sync"; }

// Quick stop from operation enabled (controlword). SYNC-locked: as before, the option alone
// decides where the drive ends (0..4 switch on disabled, 5..8 quick stop active), at once.
// Wall mode: option 0 switches off at once; 1..8 pass through "quick stop active" while the
// torque ramps (set_state -> begin_ramp), ending in switch on disabled (1..4) or staying in
// quick stop active with the power stage on at zero torque (5..8: CST cannot hold a
// position, so an arm without its brake falls there; the drive's own brake logic applies).
void VirtualDrives::begin_quick_stop(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const auto option = static_cast<std::int16_t>(n.get(0x605A, 0));
  const bool stay = option >= 5 && option <= 8;
  if (wall() && option != 0) {
    set_state(i, DriveState::kQuickStopActive);
    if (n.ramping) n.ramp_final = stay ? DriveState::kQuickStopActive : DriveState::kSwitchOnDisabled;
    if (!n.ramping && !stay) set_state(i, DriveState::kSwitchOnDisabled);  // nothing to ramp
    return;
  }
  set_state(i, stay ? DriveState::kQuickStopActive : DriveState::kSwitchOnDisabled);
}

// Called by set_state (wall mode) before node i changes to `to`: true when the change starts
// (or continues) a torque ramp, the power stage staying on. A ramp needs a powered stage
// with torque, a non-zero 0x6087 and a ramp option: 0x605E != 0 for a fault, 0x605A != 0 for
// a quick stop (quick_stop() then sets the final state).
bool VirtualDrives::begin_ramp(int i, DriveState to) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool from_enabled = n.state == DriveState::kOperationEnabled;
  if (to == DriveState::kFault) {
    if (!from_enabled && !n.ramping) return false;
    if (static_cast<std::int16_t>(n.get(0x605E, 0)) == 0) return false;
  } else if (to == DriveState::kQuickStopActive) {
    if (!from_enabled) return n.ramping;
    if (static_cast<std::int16_t>(n.get(0x605A, 0)) == 0) return false;
  } else {
    return false;
  }
  if (!n.ramping) {
    // The torque in force now (CST, limited) is where the ramp starts.
    const bool cst = from_enabled && n.get(0x6061, 0) == 10;
    const double start_pm = cst ? static_cast<double>(n.active_torque_pm) : 0.0;
    if (start_pm == 0.0 || n.get(0x6087, 0) == 0) return false;
    n.ramp_torque_pm = start_pm;
    ++counters_.torque_ramps;
  }
  n.ramping = true;
  n.ramp_final = to;
  return true;
}

// The ramp reached zero torque: the power stage goes off (QSA options 5..8: stays on at zero
// torque), the brake is commanded by the usual logic (the latch brake_forced, check_brake),
// and the final state is entered with its statusword and event TPDOs.
void VirtualDrives::end_ramp(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.ramping = false;
  n.ramp_torque_pm = 0.0;
  if (n.ramp_final != n.state) {
    set_state(i, n.ramp_final);  // QSA -> switch on disabled: powered -> off, latch set
    return;
  }
  if (n.state != DriveState::kQuickStopActive) n.brake_forced = true;
  n.set(0x6041, 0, n.statusword());
  check_brake(i);
  update_hold();
  emit_events(i);
}

}  // namespace aslpd::sim
