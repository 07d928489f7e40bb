// SafeStop (master/safe_stop.hpp): the stop reaction by RPDO + SYNC, retried, confirmed by
// the statusword, with an SDO fallback.
#include "aslpd/cia402/master/safe_stop.hpp"

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/cia402/master/drive_power.hpp"
#include "aslpd/cia402/master/sdo_client.hpp"

namespace aslpd::cia402 {

namespace {
constexpr std::uint8_t kSetBrake = 0x1u;  // 0x60FE:01 bit 0, "set brake" (CiA 402)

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

// Master-owned brakes (brake_control): only after the stop frames and their SYNC, the same
// frames with the brake bit of RPDO1's third entry (0x60FE:01) set, and a SYNC: no SDO round
// trip delays any drive's stop (before: one blocking SDO per brake drive ahead of the stop).
// A drive whose power stage goes off applies its brake by itself anyway (CiA 402 brake
// logic); the bit keeps it applied once the master owns it, also after the drive comes back.
void SafeStop::apply_brakes(std::int64_t& sync_total, std::int64_t deadline_ns) {
  bool any = false;
  for (int d = 0; d < link_.cfg().drives; ++d) {
    const PdoSlot& s = plans_[d].brake;
    if (!link_.cfg().drive[d].brake_control || s.pdo < 0) continue;
    Frame f = stop_frame_[d];
    if (f.len == 0) f = encode_rpdo(plans_[d], controlword::kDisableVoltage, 0);  // in Fault
    const std::size_t byte = s.bit / 8u;
    f.data[byte] = static_cast<std::uint8_t>(f.data[byte] | (kSetBrake << (s.bit % 8u)));
    (void)send_until(f, deadline_ns);
    any = true;
  }
  if (!any) return;
  (void)send_until(sync(), deadline_ns);
  ++link_.counters().syncs_sent;
  ++sync_total;
}

Code SafeStop::request_safe_stop(std::int64_t& sync_total, std::int64_t sync_sent,
                                 const double* q_rad) {
  const Cia402Config& cfg = link_.cfg();
  stopped_ = true;
  ++link_.counters().safe_stops;
  const int n = cfg.drives;
  // A refused frame (TX queue full) is retried within safe_stop_confirm_s: the stop must
  // get out if the bus can carry it at all.
  const std::int64_t until = link_.now_ns() + Link::ns(cfg.safe_stop_confirm_s);
  for (int d = 0; d < n; ++d) {
    stop_frame_[d] = Frame{};  // len 0: no stop frame sent (the drive is in Fault)
    const PowerState st = decode_statusword(power_.statusword(d));
    if (st == PowerState::kFault || st == PowerState::kFaultReactionActive) continue;
    // Not zero with the quick stop: a drive that keeps applying 0x6071 while it ramps (or
    // in "quick stop active", options 5..8) must keep holding the arm. The holding torque at
    // the last measured position, else the last command (docs/cia402.md, safe stop).
    bool hold_ok = false;
    std::int16_t pm = q_rad != nullptr ? power_.hold_pm(d, q_rad, hold_ok) : 0;
    if (!hold_ok || power_.gravity_model() == nullptr) pm = last_pm_[d];
    stop_frame_[d] = encode_rpdo(plans_[d], power_.reaction_controlword(d), pm);
    (void)send_until(stop_frame_[d], until);
  }
  // The SYNC makes the synchronous RPDO act now, not one period later than needed.
  (void)send_until(sync(), until);
  ++link_.counters().syncs_sent;
  ++sync_total;
  stop_sync_ = sync_total;
  stop_tick_ = sync_sent;
  apply_brakes(sync_total, until);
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
