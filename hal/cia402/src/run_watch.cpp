// Statusword bits 12 and 11 during the run (issue 14), read on the tick path from the last
// statusword each drive sent (TPDO2, event-driven or every SYNC; the SDO reads of the enable
// sequence leave the last one in statusword_).
//  - Bit 12 in CST, "drive follows the command value": 1 = the target torque is used. A drive
//    that keeps it 0 in "operation enabled" ignores every torque we send: the arm is not
//    controlled and learning would integrate an error it cannot act on. It must be set by
//    SYNC follows_command_syncs of the iteration and stay set, else kTorqueIgnored (a run
//    fault: the executive requests the safe stop; nothing more is learned). A drive that does
//    not implement the bit says so in its configuration (follows_command_bit: false).
//  - Bit 11, "internal limit active": the drive clips the torque (current limit, 0x6072).
//    Not a fault (the controller saturates the same way), but the command was not applied as
//    sent: counted per drive per iteration (limit_ticks), reported by `aslpd run`.
// Costs: watch_statusword: per drive two bit tests, an add and a compare; no allocation, no
// branches on anything but the bits and the configuration. reset: O(kMaxDrives).
#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

namespace {
constexpr std::uint16_t kInternalLimit = 0x0800;  // statusword bit 11
}  // namespace

void Cia402Hal::reset_statusword_watch() {
  follows_seen_ = 0;
  for (int d = 0; d < kMaxDrives; ++d) limit_ticks_[d] = 0;
}

bool Cia402Hal::watch_statusword(Tick k) {
  for (int d = 0; d < cfg_.drives; ++d) {
    const std::uint16_t sw = power_.statusword(d);
    if ((sw & kInternalLimit) != 0) ++limit_ticks_[d];
    if (!cfg_.drive[d].follows_command_bit) continue;
    const std::uint32_t bit = 1u << d;
    if ((sw & statusword::kFollowsCommand) != 0) {
      follows_seen_ |= bit;
      continue;
    }
    const bool dropped = (follows_seen_ & bit) != 0;
    if (dropped || k >= cfg_.follows_command_syncs) {
      fail(Error::kTorqueIgnored, d);
      fault_.tick = k;
      fault_.statusword = sw;
      fault_.value = dropped ? 1.0 : 0.0;
      fault_.limit = cfg_.follows_command_syncs;
      return false;
    }
  }
  return true;
}

}  // namespace aslpd::cia402
