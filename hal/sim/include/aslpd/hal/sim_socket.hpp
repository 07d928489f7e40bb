// The sim protocol's SocketCAN settings, for a socketcan::SocketCanBus: FD frames, a
// 1 MiB receive buffer, and kernel filters by side: the controller (SimCanHal) receives
// state and ack, the plant (`aslpd plant`) the whole protocol range 0x100..0x10F, so
// unknown commands reach it and are counted rather than silently filtered.
//
// Cost: a few stores; the filter tables are static.
#pragma once

#include <cstdint>

#include "aslpd/socketcan/socket.hpp"

namespace aslpd::hal {

enum class SimSide : std::uint8_t { kController, kPlant };

[[nodiscard]] socketcan::Options sim_socket_options(SimSide side) noexcept;

}  // namespace aslpd::hal
