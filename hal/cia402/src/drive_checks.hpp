// Private to hal/cia402: the pieces of drive_checks.cpp that cia402_hal.cpp calls.
// Costs: pure arithmetic (interpolation_period: at most 10 divisions; si_velocity: O(1)) and snprintf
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

// 0x60A9 SI unit velocity (CiA 402 / DR 303-2 notation: byte 3 prefix, a power of ten as
// INTEGER8; byte 2 unit, 0xB4 revolution, 0xB5 increments; byte 1 time, 0x03 second, 0x47
// minute; byte 0 reserved, 0) as 0x606C units per motor rev/s; increments_per_rev is the
// drive's 0x608F (for increment units). 0: a code the master does not decode (another unit,
// time or prefix beyond 10^+-9): never guessed.
[[nodiscard]] double si_velocity_units_per_rev_s(std::uint32_t code, double increments_per_rev) noexcept;

// The text of the faults drive_checks.cpp records (kScaleMismatch, kRequiredObjectAbsent,
// kReadOnlyMismatch, kConfigPeriod with the period), after format_fault's "drive ..." prefix.
void format_check_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept;

}  // namespace aslpd::cia402::detail
