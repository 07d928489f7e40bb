// The holding brake under the master's control (brake_control, issue 14) travels in the
// cyclic RPDO: 0x60FE:01 (digital outputs, bit 0 "set brake") is RPDO1's third entry, so the
// safe stop never waits on an SDO round trip before its stop frame. Before, the brake was
// applied by one blocking SDO per drive ahead of the quick-stop frames: a slow or silent
// drive delayed every drive's stop by up to sdo_timeout_s x (1 + retries).
//
//  - Bring-up (plan_pdos): RPDO1 = controlword, target torque, 0x60FE:01. A drive that
//    refuses the third entry (an abort while mapping it: not mappable, PDO length exceeded)
//    or whose fixed RPDO1 lacks it is refused (kBrakeNotMappable) before NMT start: its
//    brake stays its own (brake control: false), nothing half-owned.
//  - Run: write_torque's encode_rpdo leaves the brake bits 0 (released: the brake was
//    opened over SDO once the drive was in "operation enabled" with the holding torque in
//    force, enable_drive).
//  - Safe stop (SafeStop, safe_stop.cpp): the stop frames and their SYNC go out first, then
//    the same frames with the brake bit set, and a SYNC. A drive whose
//    power stage goes off applies its brake by itself anyway (CiA 402 brake logic); the bit
//    keeps it applied once the master owns it, also after the drive comes back on.
//
// Costs: bring-up: none beyond the one mapping entry (an SDO write). Safe stop (fault path
// only): one RPDO per brake drive plus a SYNC, each retried every 200 us until the deadline
// if refused. No heap, no exceptions, no text.
#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

Error Cia402Hal::brake_mapping_error(int d, Error e) {
  if (!cfg_.drive[d].brake_control) return e;
  const bool fixed_without = e == Error::kBrakeNotMappable;
  // The entry write (0x1600:03) refused, or the count that includes it (0x1600:00 = 3) as
  // "cannot be mapped" / "PDO length exceeded".
  const bool entry_refused = e == Error::kSdoAbort && fault_.index == 0x1600 &&
                             fault_.write &&
                             (fault_.sub == 3 || (fault_.sub == 0 && (fault_.abort_code == 0x06040041u ||
                                                                     fault_.abort_code == 0x06040042u)));
  if (!fixed_without && !entry_refused) return e;
  const std::uint32_t code = entry_refused ? fault_.abort_code : 0;
  fault_ = {};
  fail(Error::kBrakeNotMappable, d);
  fault_.index = 0x1600;
  fault_.sub = 3;
  fault_.abort_code = code;
  return Error::kBrakeNotMappable;
}

}  // namespace aslpd::cia402
