// The CiA 402 room's SocketCAN settings, for a socketcan::SocketCanBus: classic frames
// (CANopen here is classic CAN), a 1 MiB receive buffer, and on the master's side the
// kernel filters that let in what the master reads: EMCY (0x081-0x0FF; SYNC 0x080 is
// ours), TPDO1, TPDO2, SDO replies and heartbeats (0x700-0x77F). The master itself
// (Cia402Hal) only sees the hal::CanBus seam.
//
// Cost: a few stores; the filter table is static.
#pragma once

#include <cstdint>

#include "aslpd/socketcan/socket.hpp"

namespace aslpd::cia402 {

// kMaster: the master's filters. kAll: every data frame (the virtual drives' side, probes).
enum class SocketSide : std::uint8_t { kMaster, kAll };

[[nodiscard]] socketcan::Options socket_options(SocketSide side) noexcept;

}  // namespace aslpd::cia402
