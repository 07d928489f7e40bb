#include "aslpd/hal/socket_frame_io.hpp"

namespace aslpd::hal {

namespace sc = socketcan;
namespace sp = simproto;

sc::Status SocketFrameIo::open(const char* iface, Side side, sc::OpenText* text) {
  static constexpr sc::Filter kController[] = {sc::Filter::exact(sp::kIdState),
                                               sc::Filter::exact(sp::kIdAck)};
  // The plant takes the whole protocol range (0x100..0x10F), so unknown
  // commands reach it and are counted rather than silently filtered.
  static constexpr sc::Filter kPlant[] = {sc::Filter{sp::kIdFirst, 0x7F0u, false, false, false}};
  sc::Options o{};
  o.fd = true;
  if (side == Side::kController) {
    o.filters = kController;
  } else {
    o.filters = kPlant;
  }
  o.receive_buffer_bytes = 1 << 20;
  return socket_.open(iface, o, text);
}

IoResult SocketFrameIo::send(const sp::Frame& frame, std::int64_t deadline_ns) {
  tx_.id = frame.id;
  tx_.len = frame.len;
  tx_.flags = socketcan::flag::kFd;
  tx_.data = frame.data;
  const sc::Status s = socket_.send(tx_, deadline_ns);
  if (s == sc::Status::kOk) return IoResult::kOk;
  return s == sc::Status::kTimeout ? IoResult::kTimeout : IoResult::kError;
}

IoResult SocketFrameIo::receive(sp::Frame& frame, std::int64_t deadline_ns) {
  for (;;) {
    const sc::Status s = socket_.receive(rx_, deadline_ns);
    if (s == sc::Status::kTimeout) return IoResult::kTimeout;
    if (s != sc::Status::kOk) return IoResult::kError;
    if (rx_.is_error()) continue;  // bus state is tracked by the socket's counters
    frame.id = rx_.id;
    frame.len = rx_.len;
    frame.data = rx_.data;
    return IoResult::kOk;
  }
}

std::int64_t SocketFrameIo::now_ns() { return socket_.ops().monotonic_ns(); }

}  // namespace aslpd::hal
