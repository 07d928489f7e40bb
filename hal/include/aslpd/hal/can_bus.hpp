// The one CAN bus seam: send and receive CanFrames with deadlines on CLOCK_MONOTONIC.
// The CiA 402 master (hal/cia402), the sim backend (hal/sim), the virtual plant
// (`aslpd plant`) and the tools all talk CAN through it; socketcan::SocketCanBus runs
// it over SocketCAN, and the tests connect the two ends in memory (a master to the
// virtual drives, the sim backend to a PlantServer).
//
// Contract for every implementation: no allocation and no exceptions in send/receive;
// neither blocks past its deadline (a deadline already past means: only what is ready).
#pragma once

#include <cstdint>

#include "aslpd/hal/can_frame.hpp"

namespace aslpd::hal {

enum class BusResult : std::uint8_t {
  kOk = 0,
  kTimeout = 1,
  kError = 2,         // any other I/O error: the frame did not go / nothing was read
  kBusOff = 3,        // the controller reported bus-off: a fault, never a retry loop
  kTxQueueFull = 4,   // the interface's TX queue is full (ENOBUFS), the frame did not go
  kNetworkDown = 5,   // the interface went down (ENETDOWN: `ip link set ... down`)
  kErrorPassive = 6,  // an error frame put the controller in error-passive (>= 128 errors)
};

class CanBus {
 public:
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;
  virtual ~CanBus() = default;
  virtual BusResult send(const CanFrame& frame, std::int64_t deadline_ns) = 0;
  // Data frames only; error frames are absorbed (bus-off and error-passive reported as
  // kBusOff / kErrorPassive).
  virtual BusResult receive(CanFrame& frame, std::int64_t deadline_ns) = 0;
  virtual std::int64_t now_ns() = 0;
};

}  // namespace aslpd::hal
