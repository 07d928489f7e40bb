#include "aslpd/cia402/socket_options.hpp"

namespace aslpd::cia402 {

namespace sc = socketcan;

sc::Options socket_options(SocketSide side) noexcept {
  // EMCY 0x081-0x0FF (SYNC 0x080 is ours), TPDO1, TPDO2, SDO replies, heartbeats.
  static constexpr sc::Filter kMaster[] = {
      sc::Filter{0x080, 0x780, false, false, false}, sc::Filter{0x180, 0x780, false, false, false},
      sc::Filter{0x280, 0x780, false, false, false}, sc::Filter{0x580, 0x780, false, false, false},
      sc::Filter{0x700, 0x780, false, false, false}};
  sc::Options o{};
  o.fd = false;
  if (side == SocketSide::kMaster) o.filters = kMaster;
  o.receive_buffer_bytes = 1 << 20;
  return o;
}

}  // namespace aslpd::cia402
