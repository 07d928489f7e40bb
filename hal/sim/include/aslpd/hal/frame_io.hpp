// The sim backend's transport seam: send and receive protocol frames with
// deadlines on CLOCK_MONOTONIC. SocketFrameIo runs it over SocketCAN; tests
// connect the backend straight to a PlantServer.
#pragma once

#include <cstdint>

#include "aslpd/sim/sim_protocol.hpp"

namespace aslpd::hal {

enum class IoResult : std::uint8_t { kOk, kTimeout, kError };

class FrameIo {
 public:
  FrameIo() = default;
  FrameIo(const FrameIo&) = delete;
  FrameIo& operator=(const FrameIo&) = delete;
  virtual ~FrameIo() = default;
  virtual IoResult send(const simproto::Frame& frame, std::int64_t deadline_ns) = 0;
  virtual IoResult receive(simproto::Frame& frame, std::int64_t deadline_ns) = 0;
  virtual std::int64_t now_ns() = 0;
};

}  // namespace aslpd::hal
