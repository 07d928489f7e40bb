#include "aslpd/socketcan/socket_can_bus.hpp"

namespace aslpd::socketcan {

using hal::BusResult;

Status SocketCanBus::open(const char* iface, const Options& options, OpenText* text) {
  return socket_.open(iface, options, text);
}

BusResult SocketCanBus::send(const hal::CanFrame& frame, std::int64_t deadline_ns) {
  const Status s = socket_.send(frame, deadline_ns);
  if (s == Status::kOk) return BusResult::kOk;
  if (s == Status::kTimeout) return BusResult::kTimeout;
  if (socket_.bus_state() == BusState::kBusOff) return BusResult::kBusOff;
  if (s == Status::kTxQueueFull) return BusResult::kTxQueueFull;
  if (s == Status::kNetworkDown) return BusResult::kNetworkDown;
  return BusResult::kError;
}

BusResult SocketCanBus::receive(hal::CanFrame& frame, std::int64_t deadline_ns) {
  for (;;) {
    const Status s = socket_.receive(frame, deadline_ns);
    if (s == Status::kTimeout) return BusResult::kTimeout;
    if (s == Status::kNetworkDown) return BusResult::kNetworkDown;
    if (s != Status::kOk) return BusResult::kError;
    if (frame.is_error()) {
      if (socket_.bus_state() == BusState::kBusOff) return BusResult::kBusOff;
      if (socket_.bus_state() == BusState::kErrorPassive) return BusResult::kErrorPassive;
      continue;  // the rest of the bus state is in the socket's counters
    }
    return BusResult::kOk;
  }
}

std::int64_t SocketCanBus::now_ns() {
  return socket_.ops().monotonic_ns();
}

}  // namespace aslpd::socketcan
