// hal::CanBus over a raw SocketCAN socket: the one implementation of the CAN seam on
// Linux, for the CiA 402 master (classic frames, cia402::master_socket_options()) and for
// the sim backend and virtual plant (FD frames, hal::sim_socket_options()); the caller's
// Options say which frames, filters and buffers.
//
// Cost: one send()/recvmsg() per frame (+ ppoll while waiting); no allocation after open.
// Error frames are absorbed, except the one that reports error-passive (kErrorPassive,
// each time one arrives while passive) and bus-off (kBusOff).
#pragma once

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/socketcan/socket.hpp"

namespace aslpd::socketcan {

class SocketCanBus final : public hal::CanBus {
 public:
  // `ops`: the syscall seam (tests inject ENOBUFS, error frames, bus-off through it).
  explicit SocketCanBus(SocketOps& ops = posix_socket_ops()) noexcept : socket_(ops) {}
  // Opens `iface` (Socket::open). On failure returns the socket's status and fills `text`
  // with a message saying what to do.
  Status open(const char* iface, const Options& options, OpenText* text);
  hal::BusResult send(const hal::CanFrame& frame, std::int64_t deadline_ns) override;
  hal::BusResult receive(hal::CanFrame& frame, std::int64_t deadline_ns) override;
  std::int64_t now_ns() override;
  Socket& socket() { return socket_; }
  const Socket& socket() const { return socket_; }

 private:
  Socket socket_;
};

}  // namespace aslpd::socketcan
