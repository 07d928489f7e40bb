#include "aslpd/cia402/can_bus.hpp"

namespace aslpd::cia402 {

namespace sc = socketcan;

sc::Status SocketCanBus::open(const char* iface, Side side, sc::OpenText* text) {
  // EMCY 0x081-0x0FF (SYNC 0x080 is ours), TPDO1, TPDO2, SDO replies, heartbeats.
  static constexpr sc::Filter kMaster[] = {
      sc::Filter{0x080, 0x780, false, false, false}, sc::Filter{0x180, 0x780, false, false, false},
      sc::Filter{0x280, 0x780, false, false, false}, sc::Filter{0x580, 0x780, false, false, false},
      sc::Filter{0x700, 0x780, false, false, false}};
  sc::Options o{};
  o.fd = false;
  if (side == Side::kMaster) o.filters = kMaster;
  o.receive_buffer_bytes = 1 << 20;
  return socket_.open(iface, o, text);
}

BusResult SocketCanBus::send(const sc::Frame& frame, std::int64_t deadline_ns) {
  const sc::Status s = socket_.send(frame, deadline_ns);
  if (s == sc::Status::kOk) return BusResult::kOk;
  if (s == sc::Status::kTimeout) return BusResult::kTimeout;
  if (socket_.bus_state() == sc::BusState::kBusOff) return BusResult::kBusOff;
  if (s == sc::Status::kTxQueueFull) return BusResult::kTxQueueFull;
  if (s == sc::Status::kNetworkDown) return BusResult::kNetworkDown;
  return BusResult::kError;
}

BusResult SocketCanBus::receive(sc::Frame& frame, std::int64_t deadline_ns) {
  for (;;) {
    const sc::Status s = socket_.receive(frame, deadline_ns);
    if (s == sc::Status::kTimeout) return BusResult::kTimeout;
    if (s == sc::Status::kNetworkDown) return BusResult::kNetworkDown;
    if (s != sc::Status::kOk) return BusResult::kError;
    if (frame.is_error()) {
      if (socket_.bus_state() == sc::BusState::kBusOff) return BusResult::kBusOff;
      if (socket_.bus_state() == sc::BusState::kErrorPassive) return BusResult::kErrorPassive;
      continue;
    }
    return BusResult::kOk;
  }
}

std::int64_t SocketCanBus::now_ns() { return socket_.ops().monotonic_ns(); }

}  // namespace aslpd::cia402
