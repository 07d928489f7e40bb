// The one CAN bus seam: send and receive CanFrames with deadlines on CLOCK_MONOTONIC.
// The CiA 402 master (hal/cia402), the sim backend (hal/sim), the virtual plant
// (`aslpd plant`) and the tools all talk CAN through it; socketcan::SocketCanBus runs
// it over SocketCAN, and the tests connect the two ends in memory (a master to the
// virtual drives, the sim backend to a PlantServer).
//
// Contract for every implementation: no allocation and no exceptions in send/receive
// (and their batch forms); none blocks past its deadline (a deadline already past means:
// only what is ready).
//
// Batches (issue 20): a CiA 402 cycle is n RPDOs + SYNC out and n TPDOs in. The defaults
// below loop over send()/receive(), so every implementation keeps working unchanged;
// socketcan::SocketCanBus overrides them with one sendmmsg()/recvmmsg() per batch (one
// syscall and, on a loopback bus, one wake-up of the peer instead of n). Costs of the
// defaults: exactly those of count send() calls / of one receive() plus one receive()
// with an expired deadline per further frame.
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

  // Sends frames[0..count) in order, each with the semantics of send() (kTxQueueFull at
  // once, no retry; a full socket buffer is waited for until deadline_ns). Stops at the
  // first frame that did not go and returns its result; kOk when all went. `sent` (if
  // given) receives how many went, always a prefix: frames[sent] is the one that failed,
  // later ones were not tried. count <= 0: kOk, nothing sent.
  // (Overrides repeat the default argument: it binds to the static type.)
  virtual BusResult send_batch(const CanFrame* frames, int count, std::int64_t deadline_ns,
                               int* sent = nullptr) {
    int i = 0;
    BusResult r = BusResult::kOk;
    for (; i < count; ++i) {
      r = send(frames[i], deadline_ns);
      if (r != BusResult::kOk) break;
    }
    if (sent != nullptr) *sent = i;
    return r;
  }

  // true: send_batch of up to 16 frames is one call into the OS that a signal (SIGSTOP)
  // cannot split (SocketCAN's sendmmsg), so no frame of the batch can leave long after the
  // first one. The default loops over send(), where a stop taken on the way out of one send
  // delays the next by the whole pause: the CiA 402 master then sends frame by frame and
  // checks for a pause between them.
  [[nodiscard]] virtual bool batch_is_one_call() const { return false; }

  // Waits until deadline_ns for the first data frame, then takes whatever else is already
  // queued, up to `max`, without waiting again. Returns the number of data frames written
  // to frames[0..n). `result`: kOk when n > 0 and nothing went wrong; kTimeout when n == 0
  // at the deadline; otherwise what receive() would have returned (kBusOff, kErrorPassive,
  // kNetworkDown, kError), and frames[0..n) received before it are still valid.
  virtual int receive_batch(CanFrame* frames, int max, std::int64_t deadline_ns,
                            BusResult& result) {
    int n = 0;
    result = max > 0 ? BusResult::kTimeout : BusResult::kOk;
    while (n < max) {
      const BusResult r = receive(frames[n], n == 0 ? deadline_ns : now_ns());
      if (r == BusResult::kOk) {
        ++n;
        result = BusResult::kOk;
        continue;
      }
      if (r != BusResult::kTimeout) result = r;
      break;
    }
    return n;
  }

  // Frames lost on receive since the bus was opened, cumulative, only ever rising: the
  // kernel's socket-buffer drops (SocketCAN: SO_RXQ_OVFL) plus the controller's own RX
  // overflows where the backend learns of them. A rise during a run means a TPDO (or an
  // EMCY) may be gone without trace: the CiA 402 master treats it as a fault. Read it
  // between cycles; it costs a memory read. Backends that cannot lose frames: 0.
  [[nodiscard]] virtual std::uint64_t rx_dropped() const { return 0; }
};

}  // namespace aslpd::hal
