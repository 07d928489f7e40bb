// FrameIo over a SocketCAN raw socket (CAN FD enabled; kernel filters let in
// only the plant's reply ids). Cost: one send()/recvmsg() per frame (+ ppoll
// while waiting); no allocation after open.
#pragma once

#include "aslpd/hal/frame_io.hpp"
#include "aslpd/socketcan/socket.hpp"

namespace aslpd::hal {

class SocketFrameIo final : public FrameIo {
 public:
  // Which side we are: the controller receives state/ack, the plant receives
  // the command ids (0x100, 0x102, 0x103, 0x105, 0x106).
  enum class Side : std::uint8_t { kController, kPlant };

  // Opens `iface` with FD frames. On failure returns the socket's status and
  // fills `text` with a message saying what to do.
  socketcan::Status open(const char* iface, Side side, socketcan::OpenText* text);
  IoResult send(const simproto::Frame& frame, std::int64_t deadline_ns) override;
  IoResult receive(simproto::Frame& frame, std::int64_t deadline_ns) override;
  std::int64_t now_ns() override;
  const socketcan::Socket& socket() const { return socket_; }

 private:
  socketcan::Socket socket_{};
  socketcan::Frame tx_{};
  socketcan::Frame rx_{};
};

}  // namespace aslpd::hal
