// The CiA 402 master's transport seam: classic CAN frames with deadlines on
// CLOCK_MONOTONIC. SocketCanBus runs it over SocketCAN; the unit tests connect the
// master straight to the virtual drives in memory (tests/cia402).
#pragma once

#include <cstdint>

#include "aslpd/socketcan/frame.hpp"
#include "aslpd/socketcan/socket.hpp"

namespace aslpd::cia402 {

enum class BusResult : std::uint8_t {
  kOk = 0,
  kTimeout = 1,
  kError = 2,    // any other I/O error: the frame did not go / nothing was read
  kBusOff = 3,   // the controller reported bus-off: a fault, never a retry loop
  kTxQueueFull = 4,   // ENOBUFS: the interface's TX queue is full, the frame did not go
  kNetworkDown = 5,   // ENETDOWN: the interface went down (`ip link set ... down`)
  kErrorPassive = 6,  // an error frame put the controller in error-passive (>= 128 errors)
};

class CanBus {
 public:
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;
  virtual ~CanBus() = default;
  virtual BusResult send(const socketcan::Frame& frame, std::int64_t deadline_ns) = 0;
  // Data frames only; error frames are absorbed (bus-off reported as kBusOff).
  virtual BusResult receive(socketcan::Frame& frame, std::int64_t deadline_ns) = 0;
  virtual std::int64_t now_ns() = 0;
};

// CanBus over a raw SocketCAN socket, classic frames. The master's filters let in EMCY
// (0x081-0x0FF), TPDO1, TPDO2, SDO replies and heartbeats (0x700-0x77F). Cost: one
// send()/recvmsg() per frame (+ ppoll while waiting); no allocation after open.
// Error frames are absorbed, except the one that reports error-passive (kErrorPassive,
// each time one arrives while passive) and bus-off (kBusOff).
class SocketCanBus final : public CanBus {
 public:
  // `ops`: the syscall seam (tests inject ENOBUFS, error frames, bus-off through it).
  explicit SocketCanBus(socketcan::SocketOps& ops = socketcan::posix_socket_ops()) noexcept
      : socket_(ops) {}
  enum class Side : std::uint8_t { kMaster, kAll };
  socketcan::Status open(const char* iface, Side side, socketcan::OpenText* text);
  BusResult send(const socketcan::Frame& frame, std::int64_t deadline_ns) override;
  BusResult receive(socketcan::Frame& frame, std::int64_t deadline_ns) override;
  std::int64_t now_ns() override;
  socketcan::Socket& socket() { return socket_; }

 private:
  socketcan::Socket socket_{};
};

}  // namespace aslpd::cia402
