// Faults are not reset silently (issue 14). A drive found in Fault at bring-up is reported
// with what it says about itself, 0x603F (error code) and 0x1001 (error register), and the
// EMCYs it sent since its boot-up, and bring-up refuses (kFaultAtBringUp) before any drive
// is configured or enabled, unless the configuration says clear_faults (`aslpd run
// --clear-faults`): then the fault is reset by enable_drive's fault reset, said as a note.
// Before this policy enable_drive reset any fault it found, and the EMCYs of bring-up were
// dropped: an over-current a drive latched at power-up was cleared without anyone seeing it.
//
//  - check_boot_fault(d): bring_up, for every drive after check_drive, before any drive is
//    configured: 0x6041, and where it says Fault: 0x603F, 0x1001 (optional reads).
//  - fault_reset_gate(d, sw): DrivePower::enable_drive (through fault_gate_to), before its fault reset: at bring-up only with
//    clear_faults (a drive that went to Fault while being configured is refused the same
//    way). Between iterations (active) the reset stays as it was: the fault that put the
//    drive there was the run's reported fault.
//  - on_bringup_emcy: dispatch, for an EMCY before the drives are active: kept as a note
//    (kEmcyAtBringUp, the notes' fixed array; each code and register said once).
//
// Costs: bring-up only: one SDO read per drive (three for a faulted one), each bounded by
// sdo_timeout_s and retries; on_bringup_emcy is O(notes) (at most kMaxNotes). No heap, no
// exceptions, no text (format_safety_fault / _note build it after the fact, snprintf).
#include <cstdio>

#include "aslpd/cia402/cia402_hal.hpp"
#include "safety_policies.hpp"
#include "try_error.hpp"

namespace aslpd::cia402 {

namespace {

bool faulted(PowerState s) { return s == PowerState::kFault || s == PowerState::kFaultReactionActive; }

}  // namespace

void Cia402Hal::on_bringup_emcy(int d, std::uint16_t code, std::uint8_t error_register) {
  ++counters_.bringup_emcys;
  add_note(d, code, error_register, NoteKind::kEmcyAtBringUp, static_cast<double>(code),
           static_cast<double>(error_register));
}

Error Cia402Hal::fault_reset_gate(int d, std::uint16_t statusword) {
  if (active_) return Error::kNone;  // between iterations: the run reported the fault
  // What the drive says about its fault (optional objects: 0 where absent).
  std::uint32_t code = 0, reg = 0;
  bool present = false;
  ASLPD_TRY(read_optional(d, 0x603F, 0, code, present));
  ASLPD_TRY(read_optional(d, 0x1001, 0, reg, present));
  if (cfg_.clear_faults) {
    add_note(d, 0x603F, 0, NoteKind::kFaultCleared, static_cast<double>(code & 0xFFFFu),
             static_cast<double>(reg & 0xFFu));
    return Error::kNone;
  }
  // The EMCYs this drive sent during bring-up: how many, and the first (code, register).
  int emcys = 0;
  std::uint32_t first = 0;
  for (int i = 0; i < note_count_; ++i) {
    const Cia402Note& n = notes_[i];
    if (n.drive != d || n.kind != NoteKind::kEmcyAtBringUp) continue;
    if (emcys++ == 0) first = (static_cast<std::uint32_t>(n.index) << 8) | n.sub;
  }
  fail(Error::kFaultAtBringUp, d);
  fault_.statusword = statusword;
  fault_.state = decode_statusword(statusword);
  fault_.emcy_code = static_cast<std::uint16_t>(code & 0xFFFFu);
  fault_.error_register = static_cast<std::uint8_t>(reg & 0xFFu);
  fault_.value = static_cast<double>(emcys);
  fault_.abort_code = first;
  return Error::kFaultAtBringUp;
}

Error Cia402Hal::fault_gate_to(void* self, int d, std::uint16_t statusword) {
  return static_cast<Cia402Hal*>(self)->fault_reset_gate(d, statusword);
}

Error Cia402Hal::check_boot_fault(int d) {
  std::uint32_t sw = 0;
  ASLPD_TRY(sdo_read(d, 0x6041, 0, sw));
  power_.set_statusword(d, static_cast<std::uint16_t>(sw));
  info_[d].state = decode_statusword(power_.statusword(d));
  if (!faulted(info_[d].state)) return Error::kNone;
  return fault_reset_gate(d, power_.statusword(d));
}

namespace detail {

void format_safety_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept {
  switch (f.error) {
    case Error::kFaultAtBringUp: {
      // Compact: the CLI's line is 256 characters with the "drive ..." prefix.
      char emcy[64] = "no EMCY seen";
      if (f.value > 0.0) {
        std::snprintf(emcy, sizeof emcy, "EMCY 0x%04X/0x%02X seen%s",
                      static_cast<unsigned>(f.abort_code >> 8),
                      static_cast<unsigned>(f.abort_code & 0xFFu), f.value > 1.0 ? " (and more)" : "");
      }
      std::snprintf(buf, size,
                    "in fault at bring-up (statusword 0x%04X): 0x603F 0x%04X (%s), 0x1001 0x%02X; "
                    "%s; not reset (clear_faults: true or --clear-faults resets it)",
                    f.statusword, f.emcy_code, emcy_text(f.emcy_code), f.error_register, emcy);
      break;
    }
    case Error::kReactionRefused:
      if (f.index == 0x1007) {
        std::snprintf(buf, size,
                      "0x1007 synchronous window %s %.0f us, shorter than the SYNC period %.0f "
                      "us: the drive would discard our RPDOs, which go out late in the cycle "
                      "(sync_window_us: 0 switches it off)",
                      f.write ? "is read-only and holds" : "configured as", f.value, f.limit);
        break;
      }
      std::snprintf(buf, size, "0x%04X %s %.0f: refused, %s", f.index,
                    f.write ? "is read-only and holds" : "configured as", f.value,
                    reaction_refusal(f.index, static_cast<std::int16_t>(f.value), false));
      break;
    case Error::kBrakeNotMappable:
      std::snprintf(buf, size,
                    "brake_control: RPDO1 cannot carry 0x60FE:01 (digital outputs) as its third "
                    "entry (%s); brake control: false leaves the brake to the drive",
                    f.abort_code != 0 ? abort_text(f.abort_code) : "fixed mapping without it");
      break;
    case Error::kTorqueIgnored:
      std::snprintf(buf, size,
                    "drive %d ignores the target torque (statusword bit 12 = 0, statusword "
                    "0x%04X) at tick %lld%s; follows_command_bit: false if the drive does not "
                    "implement the bit",
                    f.drive + 1, f.statusword, static_cast<long long>(f.tick),
                    f.value > 0.0 ? " after it was set" : "");
      break;
    default:
      std::snprintf(buf, size, "%s", to_string(f.error));
      break;
  }
}

void format_safety_note(const Cia402Note& n, char* buf, std::size_t size) noexcept {
  switch (n.kind) {
    case NoteKind::kEmcyAtBringUp: {
      const auto code = static_cast<std::uint16_t>(n.drive_value);
      std::snprintf(buf, size, "EMCY 0x%04X (%s), error register 0x%02X, during bring-up", code,
                    emcy_text(code), static_cast<unsigned>(n.config_value));
      break;
    }
    case NoteKind::kFaultCleared: {
      const auto code = static_cast<std::uint16_t>(n.drive_value);
      std::snprintf(buf, size,
                    "in fault at bring-up (0x603F 0x%04X (%s), 0x1001 0x%02X): reset, as "
                    "clear_faults says",
                    code, emcy_text(code), static_cast<unsigned>(n.config_value));
      break;
    }
    case NoteKind::kReactionAccepted:
      std::snprintf(buf, size, "0x%04X is read-only; it holds %.0f (configuration %.0f), accepted",
                    n.index, n.drive_value, n.config_value);
      break;
    default:
      std::snprintf(buf, size, "note");
      break;
  }
}

}  // namespace detail


}  // namespace aslpd::cia402
