// SafeStop (master/safe_stop.hpp): the stop reaction by RPDO + SYNC, retried, confirmed by
// the statusword, with an SDO fallback.
#include "aslpd/cia402/master/safe_stop.hpp"

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/master/drive_power.hpp"
#include "aslpd/cia402/master/sdo_client.hpp"

namespace aslpd::cia402 {

namespace {
bool safe_state(PowerState s) {
  return s == PowerState::kQuickStopActive || s == PowerState::kSwitchOnDisabled ||
         s == PowerState::kFault || s == PowerState::kFaultReactionActive ||
         s == PowerState::kReadyToSwitchOn || s == PowerState::kNotReadyToSwitchOn;
}
}  // namespace

void SafeStop::clear() {
  stopped_ = false;
  stop_sync_ = -1;
  stop_tick_ = -1;
}

int SafeStop::count_confirmed() const {
  int c = 0;
  for (int d = 0; d < link_.cfg().drives; ++d) {
    c += safe_state(decode_statusword(power_.statusword(d))) ? 1 : 0;
  }
  return c;
}

Error SafeStop::send_until(const Frame& f, std::int64_t deadline_ns) {
  for (;;) {
    const Error e = link_.send(f);
    if (e == Error::kNone || e == Error::kBusOff) return e;  // bus-off: no retry loop
    const std::int64_t now = link_.now_ns();
    if (now >= deadline_ns) return e;
    // 200 us: about two frames' time at 1 Mbit/s, for the queue to drain.
    const std::int64_t wake = now + 200'000 < deadline_ns ? now + 200'000 : deadline_ns;
    (void)link_.pump(wake);
  }
}

Code SafeStop::request_safe_stop(std::int64_t& sync_total, std::int64_t sync_sent,
                                 const double* q_rad) {
  const Cia402Config& cfg = link_.cfg();
  stopped_ = true;
  ++link_.counters().safe_stops;
  const int n = cfg.drives;
  // Master-controlled brakes are applied first (one SDO round trip per such drive): the stop
  // below may take the power stage off, and an open brake then drops the arm.
  for (int d = 0; d < n; ++d) {
    if (!cfg.drive[d].brake_control) continue;
    const Cia402Fault keep = link_.fault();
    (void)power_.set_brake(d, true, 0.0);
    link_.fault() = keep;
  }
  // A refused frame (TX queue full) is retried within safe_stop_confirm_s: the stop must
  // get out if the bus can carry it at all.
  const std::int64_t until = link_.now_ns() + Link::ns(cfg.safe_stop_confirm_s);
  for (int d = 0; d < n; ++d) {
    const PowerState st = decode_statusword(power_.statusword(d));
    if (st == PowerState::kFault || st == PowerState::kFaultReactionActive) continue;
    // Not zero with the quick stop: a drive that keeps applying 0x6071 while it ramps (or
    // in "quick stop active", options 5..8) must keep holding the arm. The holding torque at
    // the last measured position, else the last command (docs/cia402.md, safe stop).
    bool hold_ok = false;
    std::int16_t pm = q_rad != nullptr ? power_.hold_pm(d, q_rad, hold_ok) : 0;
    if (!hold_ok || power_.gravity_model() == nullptr) pm = last_pm_[d];
    (void)send_until(encode_rpdo(plans_[d], power_.reaction_controlword(d), pm), until);
  }
  // The SYNC makes the synchronous RPDO act now, not one period later than needed.
  (void)send_until(sync(), until);
  ++link_.counters().syncs_sent;
  ++sync_total;
  stop_sync_ = sync_total;
  stop_tick_ = sync_sent;
  // Confirmation from the statusword events (TPDO2), bounded.
  while (count_confirmed() < n) {
    if (link_.pump(until) != hal::BusResult::kOk) break;
  }
  Code result = Code::kOk;
  if (count_confirmed() < n) {
    // Fallback: the controlword over SDO (acts at once, asynchronous).
    for (int d = 0; d < n; ++d) {
      if (safe_state(decode_statusword(power_.statusword(d)))) continue;
      const Cia402Fault keep = link_.fault();
      std::uint32_t sw = 0;
      if (sdo_.write(d, 0x6040, 0, power_.reaction_controlword(d), 2) == Error::kNone &&
          sdo_.read(d, 0x6041, 0, sw) == Error::kNone) {
        power_.set_statusword(d, static_cast<std::uint16_t>(sw));
      }
      link_.fault() = keep;
      if (!safe_state(decode_statusword(power_.statusword(d)))) {
        if (link_.fault().error == Error::kNone) link_.fail(Error::kSafeStopUnconfirmed, d);
        result = Code::kHalTimeout;
      }
    }
  }
  confirmed_ = count_confirmed();
  for (int d = 0; d < n; ++d) info_[d].state = decode_statusword(power_.statusword(d));
  return result;
}

}  // namespace aslpd::cia402
