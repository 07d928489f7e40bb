// Link: the frame path every room of the CiA 402 master shares (Cia402Hal is the coordinator;
// NmtSupervisor, SdoClient, DrivePower and SafeStop are the rooms). It holds references only:
// the bus, the configuration, and the fault record and counters Cia402Hal reports; it owns
// one receive buffer. A frame a room receives while it waits (an SDO reply, a boot-up, a
// safe-stop confirmation) is handed back to the coordinator's dispatch() through one plain
// function pointer set at construction: no virtuals, no heap.
//
// The opaque declarations below let the rooms' headers name the master's types without
// cia402_hal.hpp (which includes them: the rooms are members of Cia402Hal by value).
//
// Costs: send(): one bus send (deadline 100 ms) + one clock read, a counter. pump(): one
// receive (blocking until wake_ns at most) + one clock read + dispatch. fail(): O(1).
// Memory: 4 references, a function pointer and one Frame: 128 bytes (x86-64).
#pragma once

#include <cstdint>

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/cia402/canopen.hpp"
#include "aslpd/hal/fault.hpp"
#include "aslpd/types.hpp"

namespace aslpd::cia402 {

inline constexpr int kMaxDrives = kMaxJoints;

enum class Error : std::uint16_t;  // defined in cia402_hal.hpp
struct Cia402Config;
struct Cia402Fault;
struct Cia402Counters;
struct DriveInfo;

// What a bus result means to the master; `other` for a plain I/O error.
[[nodiscard]] Error bus_error(hal::BusResult r, Error other) noexcept;

class Link {
 public:
  using DispatchFn = void (*)(void* ctx, const Frame& f, std::int64_t now_ns);
  Link(hal::CanBus& bus, const Cia402Config& cfg, Cia402Fault& fault, Cia402Counters& counters,
       DispatchFn dispatch, void* ctx) noexcept
      : bus_(bus), cfg_(cfg), fault_(fault), counters_(counters), dispatch_(dispatch), ctx_(ctx) {}
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;

  // One frame, deadline 100 ms; counted in frames_sent when it went.
  Error send(const Frame& f);
  // The frames in order, in one bus call (SocketCAN: one sendmmsg for up to 16 frames);
  // sent: how many went (a prefix), frames[sent] the one that failed. Costs: one bus call
  // + one clock read.
  Error send_batch(const Frame* frames, int count, int& sent);
  // Receives one frame until wake_ns and, if one came, dispatches it (stamped after the
  // receive). The result of the receive.
  hal::BusResult pump(std::int64_t wake_ns);
  // Records e (and the drive) unless a fault is already recorded; the executive's code.
  Code fail(Error e, int drive);

  std::int64_t now_ns() { return bus_.now_ns(); }
  static std::int64_t ns(double s) { return static_cast<std::int64_t>(s * 1e9); }
  hal::CanBus& bus() { return bus_; }
  const Cia402Config& cfg() const { return cfg_; }
  Cia402Fault& fault() { return fault_; }
  Cia402Counters& counters() { return counters_; }

 private:
  hal::CanBus& bus_;
  const Cia402Config& cfg_;
  Cia402Fault& fault_;
  Cia402Counters& counters_;
  DispatchFn dispatch_;
  void* ctx_;
  Frame rx_{};
};

}  // namespace aslpd::cia402
