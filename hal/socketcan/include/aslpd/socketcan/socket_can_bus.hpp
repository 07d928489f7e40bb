// hal::CanBus over a raw SocketCAN socket: the one implementation of the CAN seam on
// Linux, for the CiA 402 master (classic frames, cia402::master_socket_options()) and for
// the sim backend and virtual plant (FD frames, hal::sim_socket_options()); the caller's
// Options say which frames, filters and buffers.
//
// Cost: one send()/recvmsg() per frame (+ ppoll while waiting); no allocation after open.
// send_batch / receive_batch: one sendmmsg()/recvmmsg() per socketcan::kMaxBatch frames
// (Socket::send_batch / receive_batch; stack, not heap). rx_dropped(): two memory reads.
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
  hal::BusResult send_batch(const hal::CanFrame* frames, int count, std::int64_t deadline_ns,
                            int* sent = nullptr) override;
  // Error frames are absorbed as by receive(); one reporting bus-off / error-passive sets
  // `result`, and the data frames of the same burst (before and after it) are delivered.
  int receive_batch(hal::CanFrame* frames, int max, std::int64_t deadline_ns,
                    hal::BusResult& result) override;
  // Kernel drops (SO_RXQ_OVFL, counters().rx_dropped) + controller RX-overflow error frames
  // (counters().rx_overflow; one per overflow event, which lost at least one frame). The
  // kernel count is stamped on the next frame queued after the drops: it shows at the first
  // receive after them. Error frames only count when Options::error_mask lets them through
  // (the default and cia402::socket_options do).
  std::uint64_t rx_dropped() const override;
  // One sendmmsg per socketcan::kMaxBatch frames: the kernel does not stop between them.
  bool batch_is_one_call() const override { return true; }
  Socket& socket() { return socket_; }
  const Socket& socket() const { return socket_; }

 private:
  Socket socket_;
};

}  // namespace aslpd::socketcan
