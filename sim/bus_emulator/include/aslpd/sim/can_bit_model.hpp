// The bit-level length of a classic CAN 2.0A / 2.0B data or remote frame, as it is on the
// wire (ISO 11898-1): the real bitstream is built (SOF, arbitration, control, data,
// CRC-15), the stuff bits are inserted by the rule (after five equal consecutive bits a
// complementary bit, which itself starts the next run; from SOF to the end of the CRC
// sequence), and the fixed tail follows (CRC delimiter, ACK slot, ACK delimiter, 7 EOF bits,
// 3 bits of interframe space). A frame's "bit time" below always includes those 3 IFS bits:
// it is the time the bus is taken, from this SOF to the earliest next SOF.
//
// Independent of hal/cia402's bus-load estimate (pdo_plan.cpp) on purpose: that one is a
// budget, this one is the model a test checks it against.
//
// Costs: no allocation; wire_bits() is ~200 bit steps; everything else is a few compares.
#pragma once

#include <array>
#include <cstdint>

#include "aslpd/hal/can_frame.hpp"

namespace aslpd::sim::canbits {

// CRC delimiter (1) + ACK slot (1) + ACK delimiter (1) + EOF (7) + IFS (3).
inline constexpr int kTailBits = 13;
// SOF..end of CRC of the longest classic frame: extended, 8 bytes: 39 + 64 + 15.
inline constexpr int kMaxStuffableBits = 118;
// Room for the longest stuffed frame (160 bits, see davis_max_bits) with margin.
inline constexpr int kMaxWireBits = 192;

using Bits = std::array<std::uint8_t, kMaxWireBits>;  // one bit (0 dominant, 1 recessive) per byte

// CRC-15/CAN (polynomial 0x4599, init 0, no reflection, no final xor) over `n` bits, each
// byte 0 or 1, first bit first.
[[nodiscard]] std::uint16_t crc15(const std::uint8_t* bits, int n) noexcept;

// Payload bytes the frame carries on the wire: 0 for a remote frame, else len (at most 8).
[[nodiscard]] int data_bytes(const hal::CanFrame& f) noexcept;

// The unstuffed bits from SOF to the end of the CRC sequence into `out`; returns how many
// (34 + 8 s standard, 54 + 8 s extended).
[[nodiscard]] int stuffable_bits(const hal::CanFrame& f, Bits& out) noexcept;

// The whole frame as on the wire, stuff bits included, SOF to the end of IFS; returns how many.
[[nodiscard]] int wire_bits(const hal::CanFrame& f, Bits& out) noexcept;

struct FrameBits {
  int stuff_bits = 0;  // inserted stuff bits
  int total_bits = 0;  // SOF..IFS, stuff bits included
};
[[nodiscard]] FrameBits frame_bits(const hal::CanFrame& f) noexcept;

// Without stuffing, SOF..IFS: 47 + 8 s (standard), 67 + 8 s (extended).
[[nodiscard]] int unstuffed_bits(const hal::CanFrame& f) noexcept;
// The worst case with stuffing: unstuffed + floor((g + 8 s - 1) / 4), g = 34 standard, 54
// extended (Davis, Burns, Bril, Lukkien 2007, "Controller Area Network (CAN) schedulability
// analysis: refuted, revisited and revised", Real-Time Systems 35(3), eq. (3)).
[[nodiscard]] int davis_max_bits(const hal::CanFrame& f) noexcept;

// Duration of `bits` at `bitrate_bps`, rounded up to the next ns (so a bus never looks
// faster than it is).
[[nodiscard]] constexpr std::int64_t bits_to_ns(std::int64_t bits, std::int64_t bitrate_bps) noexcept {
  return (bits * 1'000'000'000 + bitrate_bps - 1) / bitrate_bps;
}

// Arbitration priority as the bus resolves it bit by bit: lower wins. The key is the
// arbitration field read as one number: 11 base-id bits, then RTR (standard) or SRR
// (extended, always recessive), then IDE, then the 18 extension bits and the extended RTR.
// So a standard frame beats an extended one with the same 11 base bits, and a data frame
// beats a remote one with the same identifier.
[[nodiscard]] std::uint32_t arbitration_key(const hal::CanFrame& f) noexcept;

}  // namespace aslpd::sim::canbits
