#include "aslpd/socketcan/socket_can_bus.hpp"

namespace aslpd::socketcan {

using hal::BusResult;

Status SocketCanBus::open(const char* iface, const Options& options, OpenText* text) {
  return socket_.open(iface, options, text);
}

namespace {
BusResult tx_result(Status s, const Socket& socket) {
  if (s == Status::kOk) return BusResult::kOk;
  if (s == Status::kTimeout) return BusResult::kTimeout;
  if (socket.bus_state() == BusState::kBusOff) return BusResult::kBusOff;
  if (s == Status::kTxQueueFull) return BusResult::kTxQueueFull;
  if (s == Status::kNetworkDown) return BusResult::kNetworkDown;
  return BusResult::kError;
}
}  // namespace

BusResult SocketCanBus::send(const hal::CanFrame& frame, std::int64_t deadline_ns) {
  return tx_result(socket_.send(frame, deadline_ns), socket_);
}

BusResult SocketCanBus::send_batch(const hal::CanFrame* frames, int count, std::int64_t deadline_ns,
                                   int* sent) {
  int done = 0;
  const Status s = socket_.send_batch(frames, count, deadline_ns, done);
  if (sent != nullptr) *sent = done;
  return tx_result(s, socket_);
}

int SocketCanBus::receive_batch(hal::CanFrame* frames, int max, std::int64_t deadline_ns,
                                BusResult& result) {
  int n = 0;
  result = max > 0 ? BusResult::kTimeout : BusResult::kOk;
  while (n < max) {
    int got = 0;
    // After the first data frame only what is queued: the deadline is now.
    const Status s = socket_.receive_batch(frames + n, max - n, n == 0 ? deadline_ns : now_ns(), got);
    // Squeeze the error frames out in place; a bus-off / passive one sets the result.
    bool state_report = false;
    const int end = n + got;
    for (int i = n; i < end; ++i) {
      if (frames[i].is_error()) {
        // The state this frame put the controller in, as receive() would have seen it
        // right after it (not the state at the end of the burst); frames that imply none
        // leave it as it was, which the socket's state is unless a later frame moved it.
        const ErrorInfo e = decode_error(frames[i]);
        const BusState st = e.implies_state ? e.state : socket_.bus_state();
        if (st == BusState::kBusOff) {
          result = BusResult::kBusOff;
          state_report = true;
        } else if (st == BusState::kErrorPassive && result != BusResult::kBusOff) {
          result = BusResult::kErrorPassive;
          state_report = true;
        }
        continue;
      }
      frames[n++] = frames[i];
    }
    if (state_report) return n;
    if (s == Status::kTimeout) break;
    if (s == Status::kNetworkDown) {
      result = BusResult::kNetworkDown;
      return n;
    }
    if (s != Status::kOk) {
      result = BusResult::kError;
      return n;
    }
    if (n > 0) break;  // got a burst; error frames only: wait on for data
  }
  if (n > 0) result = BusResult::kOk;
  return n;
}

std::uint64_t SocketCanBus::rx_dropped() const {
  return socket_.counters().rx_dropped + socket_.counters().rx_overflow;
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
