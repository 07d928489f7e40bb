// The objects that decide what a drive does to the arm when something goes wrong (issue 14),
// configured at bring-up or, where read-only, verified: the value must be one the master
// accepts for an arm in gravity whose holding brake the drive applies when its power stage
// goes off (docs/cia402.md, "Fault reactions").
//
//   0x605A quick stop option   the master's safe stop and deactivate use quick stop.
//                              1..4: ramp (slow-down / quick-stop / current / voltage
//                              limit), then power stage off, brake applied; 5..8: the same,
//                              then stay in "quick stop active" holding. Default 2.
//   0x605B shutdown option     transition 8 (operation enabled -> ready to switch on).
//   0x605C disable operation   transition 5 (operation enabled -> switched on).
//                              1: slow down, then power stage off (the drive stops the axis
//                              before its brake engages: no brake wear, no drop during the
//                              brake's engage time); 0: power stage off at once, the brake
//                              catches a moving axis (accepted where read-only). Default 1.
//   0x605E fault reaction      2 quick-stop ramp (default), 1 slow-down ramp, 3/4 current /
//                              voltage limit: each ends with the power stage off and brake on.
//   0 for 0x605A / 0x605E is "disable drive function, motor free to rotate": the arm in
//   gravity falls until the brake catches it (if at all). Refused, configured or
//   read-only, unless the drive's `coast_allowed` says so. Negative values are
//   manufacturer-specific: what the drive does is unknown to the master, refused.
//   0x1007 synchronous window  0 (off) by default: our RPDOs go out right before the next
//                              SYNC, late in the cycle; a drive with a window shorter than
//                              the period would discard them (and stop on its RPDO timer).
//                              A read-only window below the period refuses bring-up.
// 0x605A is required (the safe stop depends on it); 0x605B, 0x605C, 0x605E and 0x1007 are
// optional (absent: a note; the drive's own behaviour applies).
//
// Costs: bring-up only: five SDO writes per drive, one more read for each read-only object,
// each bounded by sdo_timeout_s and retries. reaction_refusal is O(1). No heap, no text.
#include "aslpd/cia402/cia402_hal.hpp"
#include "safety_policies.hpp"
#include "try_error.hpp"

namespace aslpd::cia402 {

namespace {

bool absent(std::uint32_t code) { return code == abort_code::kNoObject || code == abort_code::kNoSubindex; }

}  // namespace

namespace detail {

const char* reaction_refusal(std::uint16_t index, std::int16_t value, bool coast_allowed) noexcept {
  if (value < 0) return "a manufacturer-specific option: the master cannot know what the drive does";
  switch (index) {
    case 0x605A:
      if (value == 0 && !coast_allowed) {
        return "0 = disable drive function, motor free to rotate on a quick stop: an arm in "
               "gravity falls (coast_allowed: true accepts it)";
      }
      return value <= 8 ? nullptr : "not a quick stop option CiA 402 defines (0..8)";
    case 0x605E:
      if (value == 0 && !coast_allowed) {
        return "0 = disable drive function, motor free to rotate on a fault: an arm in gravity "
               "falls (coast_allowed: true accepts it)";
      }
      return value <= 4 ? nullptr : "not a fault reaction option CiA 402 defines (0..4)";
    case 0x605B:
    case 0x605C:
      return value <= 1 ? nullptr : "not an option CiA 402 defines (0 or 1)";
    default:
      return nullptr;
  }
}

}  // namespace detail

Error Cia402Hal::write_reaction(int d, std::uint16_t index, std::int16_t value, bool& present) {
  present = true;
  const Cia402Fault keep = fault_;
  const Error e = sdo_write(d, index, 0, static_cast<std::uint16_t>(value), 2);
  if (e != Error::kSdoAbort) return e;
  const std::uint32_t code = sdo_.reply().value;
  if (absent(code)) {
    fault_ = keep;
    present = false;
    return Error::kNone;
  }
  if (code != abort_code::kReadOnly) return e;
  fault_ = keep;
  std::uint32_t raw = 0;
  ASLPD_TRY(sdo_read(d, index, 0, raw));
  const auto held = static_cast<std::int16_t>(raw & 0xFFFFu);
  if (detail::reaction_refusal(index, held, cfg_.drive[d].coast_allowed) != nullptr) {
    fail(Error::kReactionRefused, d);
    fault_.index = index;
    fault_.write = true;  // held by the drive, not configured
    fault_.value = held;
    fault_.limit = value;
    return Error::kReactionRefused;
  }
  add_note(d, index, 0, held == value ? NoteKind::kReadOnlyVerified : NoteKind::kReactionAccepted,
           held, value);
  return Error::kNone;
}

Error Cia402Hal::reaction_config_error(int d, double period_s) {
  const DriveConfig& dc = cfg_.drive[d];
  const struct {
    std::uint16_t index;
    std::int16_t value;
  } items[] = {{0x605A, dc.quick_stop_option},
               {0x605B, dc.shutdown_option},
               {0x605C, dc.disable_operation_option},
               {0x605E, dc.fault_reaction_option}};
  for (const auto& it : items) {
    if (detail::reaction_refusal(it.index, it.value, dc.coast_allowed) != nullptr) {
      fault_.index = it.index;
      fault_.write = false;  // configured
      fault_.value = it.value;
      return Error::kReactionRefused;
    }
  }
  const double period_us = period_s * 1e6;
  if (dc.sync_window_us != 0 && static_cast<double>(dc.sync_window_us) < period_us) {
    fault_.index = 0x1007;
    fault_.write = false;
    fault_.value = static_cast<double>(dc.sync_window_us);
    fault_.limit = period_us;
    return Error::kReactionRefused;
  }
  return Error::kNone;
}

Error Cia402Hal::configure_reactions(int d) {
  const DriveConfig& dc = cfg_.drive[d];
  bool present = false;
  ASLPD_TRY(write_reaction(d, 0x605A, dc.quick_stop_option, present));
  if (!present) return refuse_absent(d, 0x605A, 0);
  const struct {
    std::uint16_t index;
    std::int16_t value;
  } optional[] = {{0x605B, dc.shutdown_option},
                  {0x605C, dc.disable_operation_option},
                  {0x605E, dc.fault_reaction_option}};
  for (const auto& o : optional) {
    ASLPD_TRY(write_reaction(d, o.index, o.value, present));
    if (!present) add_note(d, o.index, 0, NoteKind::kAbsent);
  }
  // 0x1007: ours (0 = off, or a window >= the period, configure checked) or the drive's
  // read-only one, which our timing must meet.
  const Cia402Fault keep = fault_;
  const Error e = sdo_write(d, 0x1007, 0, dc.sync_window_us, 4);
  if (e == Error::kNone) return Error::kNone;
  if (e != Error::kSdoAbort) return e;
  const std::uint32_t code = sdo_.reply().value;
  fault_ = keep;
  if (absent(code)) {
    add_note(d, 0x1007, 0, NoteKind::kAbsent);
    return Error::kNone;
  }
  if (code != abort_code::kReadOnly) {
    fail(Error::kSdoAbort, d);
    fault_.index = 0x1007;
    fault_.write = true;
    fault_.abort_code = code;
    return Error::kSdoAbort;
  }
  std::uint32_t held = 0;
  ASLPD_TRY(sdo_read(d, 0x1007, 0, held));
  const double period_us = period_s_ * 1e6;
  if (held != 0 && static_cast<double>(held) < period_us) {
    fail(Error::kReactionRefused, d);
    fault_.index = 0x1007;
    fault_.write = true;
    fault_.value = static_cast<double>(held);
    fault_.limit = period_us;
    return Error::kReactionRefused;
  }
  add_note(d, 0x1007, 0, held == dc.sync_window_us ? NoteKind::kReadOnlyVerified : NoteKind::kReactionAccepted,
           static_cast<double>(held), static_cast<double>(dc.sync_window_us));
  return Error::kNone;
}


}  // namespace aslpd::cia402
