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
//  - Safe stop: the stop frames and their SYNC go out first (request_safe_stop), then
//    apply_brakes_by_pdo: the same frames with the brake bit set, and a SYNC. A drive whose
//    power stage goes off applies its brake by itself anyway (CiA 402 brake logic); the bit
//    keeps it applied once the master owns it, also after the drive comes back on.
//
// Costs: bring-up: none beyond the one mapping entry (an SDO write). Safe stop (fault path
// only): one RPDO per brake drive plus a SYNC, each retried every 200 us until the deadline
// if refused. No heap, no exceptions, no text.
#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

namespace {
constexpr std::uint64_t kSetBrake = 0x1u;  // 0x60FE:01 bit 0
}  // namespace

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

void Cia402Hal::apply_brakes_by_pdo(std::int64_t deadline_ns) {
  bool any = false;
  for (int d = 0; d < cfg_.drives; ++d) {
    const PdoSlot& s = plan_[d].brake;
    if (!cfg_.drive[d].brake_control || s.pdo < 0) continue;
    Frame f = stop_frame_[d];
    if (f.len == 0) f = encode_rpdo(plan_[d], controlword::kDisableVoltage, 0);  // in Fault: no stop frame
    const std::size_t byte = s.bit / 8u;
    f.data[byte] = static_cast<std::uint8_t>(f.data[byte] | (kSetBrake << (s.bit % 8u)));
    (void)send_until(f, deadline_ns);
    any = true;
  }
  if (!any) return;
  (void)send_until(sync(), deadline_ns);
  ++counters_.syncs_sent;
  ++sync_total_;
}

}  // namespace aslpd::cia402
