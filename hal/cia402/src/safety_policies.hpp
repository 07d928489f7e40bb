// Private to hal/cia402: the text of the safety policies' faults and notes (fault_report.cpp,
// drive_options.cpp, run_watch.cpp), called by format_fault / format_note after the fact.
// Costs: snprintf only, off the tick path.
#pragma once

#include <cstddef>
#include <cstdint>

#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402::detail {

// kFaultAtBringUp, kReactionRefused, kBrakeNotMappable, kTorqueIgnored: the text after
// format_fault's "drive ..." prefix.
void format_safety_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept;
// kEmcyAtBringUp, kFaultCleared, kReactionAccepted: the text after format_note's prefix.
void format_safety_note(const Cia402Note& n, char* buf, std::size_t size) noexcept;

// Whether `value` of a fault-reaction object (0x605A, 0x605B, 0x605C, 0x605E) is one the
// master accepts for an arm in gravity; why not (nullptr: accepted). Pure, O(1).
[[nodiscard]] const char* reaction_refusal(std::uint16_t index, std::int16_t value,
                                           bool coast_allowed) noexcept;

}  // namespace aslpd::cia402::detail
