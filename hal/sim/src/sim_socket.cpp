#include "aslpd/hal/sim_socket.hpp"

#include "aslpd/sim/sim_protocol.hpp"

namespace aslpd::hal {

namespace sc = socketcan;
namespace sp = simproto;

sc::Options sim_socket_options(SimSide side) noexcept {
  static constexpr sc::Filter kController[] = {sc::Filter::exact(sp::kIdState),
                                               sc::Filter::exact(sp::kIdAck)};
  // The plant takes the whole protocol range (0x100..0x10F), so unknown
  // commands reach it and are counted rather than silently filtered.
  static constexpr sc::Filter kPlant[] = {sc::Filter{sp::kIdFirst, 0x7F0u, false, false, false}};
  sc::Options o{};
  o.fd = true;
  if (side == SimSide::kController) {
    o.filters = kController;
  } else {
    o.filters = kPlant;
  }
  o.receive_buffer_bytes = 1 << 20;
  return o;
}

}  // namespace aslpd::hal
