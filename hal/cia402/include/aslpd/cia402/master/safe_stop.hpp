// SafeStop: the fault path's stop. RPDO1 with each drive's configured reaction (quick stop or disable voltage, never "zero torque": a
// vertical arm falls; with the holding torque at the last measured position, else the last
// command) and a SYNC at once, so it acts at the next SYNC; then, for master-owned brakes
// (brake_control), the same frames with the brake bit (0x60FE:01 in RPDO1) and a SYNC; a frame the bus refuses (TX
// queue full is transient) is retried every 200 us (send_until). Then it waits for every
// drive's statusword (TPDO2) to confirm a safe state, and falls back to an SDO write of
// 0x6040 (and a read of 0x6041) for each drive that did not.
//
// Costs (fault path only, never per tick): n + 1 frames (+ b + 1 with b brake drives), each retried for at most safe_stop_confirm_s in total; the confirmation
// waits at most until the same deadline; the fallback 2 SDO transfers per unconfirmed drive
// (bounded by sdo_timeout_s and retries). Memory: ~1 KB (x86-64: the kMaxDrives stop
// frames, 80 bytes each, and references).
// No heap, no exceptions, no locks, no text.
#pragma once

#include <cstdint>

#include "aslpd/cia402/master/link.hpp"
#include "aslpd/cia402/pdo_plan.hpp"

namespace aslpd::cia402 {

class SdoClient;
class DrivePower;

class SafeStop {
 public:
  // plans, last_pm: Cia402Hal's (kMaxDrives each).
  SafeStop(Link& link, SdoClient& sdo, DrivePower& power, DriveInfo* info, const PdoPlan* plans,
           const std::int16_t* last_pm) noexcept
      : link_(link), sdo_(sdo), power_(power), info_(info), plans_(plans), last_pm_(last_pm) {}

  // Stops every drive. sync_total: the coordinator's SYNC count (the stop's SYNC is added);
  // sync_sent: the tick of the last SYNC; q_rad: the last measured positions (nullptr: none
  // yet). kHalTimeout if a drive did not confirm.
  Code request_safe_stop(std::int64_t& sync_total, std::int64_t sync_sent, const double* q_rad);
  // Retries f until the bus takes it or deadline_ns, receiving meanwhile. Bounded.
  Error send_until(const Frame& f, std::int64_t deadline_ns);

  void clear();                     // a new iteration: no stop yet
  void arm() { stopped_ = false; }  // activate(): the drives are enabled again
  bool stopped() const { return stopped_; }
  std::int64_t stop_sync() const { return stop_sync_; }
  std::int64_t stop_tick() const { return stop_tick_; }
  int confirmed() const { return confirmed_; }

 private:
  int count_confirmed() const;
  void apply_brakes(std::int64_t& sync_total, std::int64_t deadline_ns);

  Link& link_;
  SdoClient& sdo_;
  DrivePower& power_;
  DriveInfo* info_;
  const PdoPlan* plans_;
  const std::int16_t* last_pm_;
  bool stopped_ = false;
  std::int64_t stop_sync_ = -1;
  std::int64_t stop_tick_ = -1;
  int confirmed_ = 0;
  Frame stop_frame_[kMaxDrives]{};  // the stop's RPDO per drive (len 0: none sent)
};

}  // namespace aslpd::cia402
