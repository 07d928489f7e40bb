// CycleClock: the master's cycle as the drives expect it (issue 20). SYNC k goes out at the
// start of cycle k (read_state(k), stamped with the bus clock just before the send), the
// master heartbeat right after it, the TPDOs of SYNC k are due within the window
// (tpdo_window_s, default half the period), and write_torque(k) sends only the RPDOs, which
// the drives latch at SYNC k+1. So the SYNC carries no compute jitter (it leaves at the wake
// of the absolute deadline), a lost TPDO costs one window (not tpdo_timeout_s), and the RPDO
// margin, (t_sync_k + period) - (after the last RPDO send), says how close to SYNC k+1 the
// commands went out.
//
// This room keeps the numbers of the cycle (period, window, stale limit, the last SYNC's
// stamp, the run of consecutive stale cycles) and does the arithmetic; Cia402Hal's
// cycle.cpp does the frames. Costs: every call O(1), a few integer operations; no heap, no
// exceptions, no locks, no text. Memory: 48 bytes.
#pragma once

#include <cstdint>

#include "aslpd/cia402/master/link.hpp"

namespace aslpd::cia402 {

class CycleClock {
 public:
  // kConfigTimeout unless 0 < window < period after defaulting (0 -> period / 2) and
  // stale_limit >= 1.
  Error configure(double period_s, double window_s, int stale_limit);
  std::int64_t period_ns() const { return period_ns_; }
  std::int64_t window_ns() const { return window_ns_; }

  void start_iteration() { consecutive_stale_ = 0; }
  void on_sync(std::int64_t t_sync_ns) { t_sync_ns_ = t_sync_ns; }
  std::int64_t t_sync_ns() const { return t_sync_ns_; }
  std::int64_t tpdo_deadline_ns() const { return t_sync_ns_ + window_ns_; }

  // Every TPDO of this cycle in: the run of stale cycles ends.
  void complete() { consecutive_stale_ = 0; }
  // The window passed with `missing` drives' TPDOs absent: counted; true when this makes
  // stale_limit consecutive stale cycles (the caller records kTpdoTimeout).
  bool stale(Cia402Counters& c, int missing);
  int consecutive_stale() const { return consecutive_stale_; }
  // The RPDOs of this cycle all sent at t_done_ns: the margin to the next SYNC, recorded.
  void rpdo_sent(Cia402Counters& c, std::int64_t t_done_ns) const;

  // The first slot origin_ns + n * period_ns (n >= 1) at or after now_ns.
  static std::int64_t next_slot_ns(std::int64_t origin_ns, std::int64_t period_ns,
                                   std::int64_t now_ns);

 private:
  std::int64_t period_ns_ = 0;
  std::int64_t window_ns_ = 0;
  std::int64_t t_sync_ns_ = 0;
  int stale_limit_ = 3;
  int consecutive_stale_ = 0;
};

}  // namespace aslpd::cia402
