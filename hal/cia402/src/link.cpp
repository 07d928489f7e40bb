// Link (master/link.hpp): send with counting, receive-and-dispatch, the fault record.
#include "aslpd/cia402/master/link.hpp"

#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

Error bus_error(hal::BusResult r, Error other) noexcept {
  switch (r) {
    case hal::BusResult::kOk:
      return Error::kNone;
    case hal::BusResult::kBusOff:
      return Error::kBusOff;
    case hal::BusResult::kTxQueueFull:
      return Error::kTxQueueFull;
    case hal::BusResult::kNetworkDown:
      return Error::kNetworkDown;
    case hal::BusResult::kErrorPassive:
      return Error::kErrorPassive;
    default:
      return other;
  }
}

Error Link::send(const Frame& f) {
  const hal::BusResult r = bus_.send(f, bus_.now_ns() + 100'000'000);
  if (r != hal::BusResult::kOk) return bus_error(r, Error::kSendFailed);
  ++counters_.frames_sent;
  return Error::kNone;
}

Error Link::send_batch(const Frame* frames, int count, int& sent) {
  sent = 0;
  const hal::BusResult r = bus_.send_batch(frames, count, bus_.now_ns() + 100'000'000, &sent);
  counters_.frames_sent += static_cast<std::uint64_t>(sent);
  if (r != hal::BusResult::kOk) return bus_error(r, Error::kSendFailed);
  return Error::kNone;
}

hal::BusResult Link::pump(std::int64_t wake_ns) {
  const hal::BusResult r = bus_.receive(rx_, wake_ns);
  if (r == hal::BusResult::kOk) dispatch_(ctx_, rx_, bus_.now_ns());
  return r;
}

Code Link::fail(Error e, int drive) {
  if (fault_.error == Error::kNone) {
    fault_.error = e;
    fault_.drive = drive;
    fault_.node = drive >= 0 ? cfg_.drive[drive].node_id : 0;
  }
  return to_code(e);
}

}  // namespace aslpd::cia402
