// Private to hal/cia402: the pieces of drive_checks.cpp that cia402_hal.cpp calls.
// Costs: pure arithmetic (interpolation_period: at most 10 divisions) and snprintf
// (format_check_fault: off the tick path, after the fact).
#pragma once

#include <cstddef>
#include <cstdint>

#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402::detail {

// 0x60C2 interpolation time period = mantissa (UNSIGNED8, sub 1) * 10^exponent s (INTEGER8,
// sub 2). False when `us` has no exact encoding (mantissa > 255 after removing factors of
// ten, e.g. 333 us, or 0): such a period is refused, never rounded.
[[nodiscard]] bool interpolation_period(std::uint32_t us, std::uint8_t& mantissa,
                                        std::int8_t& exponent) noexcept;

// The text of the faults drive_checks.cpp records (kScaleMismatch, kRequiredObjectAbsent,
// kReadOnlyMismatch, kConfigPeriod with the period), after format_fault's "drive ..." prefix.
void format_check_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept;

}  // namespace aslpd::cia402::detail
