// The master's cycle (master/cycle.hpp, issue 20): read_state(k) sends SYNC k at the start
// of cycle k and waits for its TPDOs within the window; write_torque(k) sends the RPDOs that
// SYNC k+1 latches. CycleClock's arithmetic first, then Cia402Hal's tick path.
//
// Frames the SYNC-locked drives see are those of the old cycle (RPDOs of tick k, then
// SYNC k+1; one SYNC 0 per prepared iteration): the SYNC the last RPDOs of an iteration are
// owed (sync_owed_) goes out with the next call that uses the bus (prepare_iteration,
// request_safe_stop, service, deactivate: flush_owed_sync) or from the holder (hold()).
// Tick-path costs added: read_state and write_torque: one atomic load (is the bus the
// holder's?); read_state: one drain of what is queued (receives with a past
// deadline) only at tick 0 and after a stale cycle, one clock read before the SYNC; write_torque: one clock
// read and two compares (the margin). No heap, no exceptions, no locks, no text.
#include <cmath>

#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

Error CycleClock::configure(double period_s, double window_s, int stale_limit) {
  if (!(period_s > 0.0) || !std::isfinite(window_s) || window_s < 0.0 || stale_limit < 1) {
    return Error::kConfigTimeout;
  }
  const double w = window_s == 0.0 ? 0.5 * period_s : window_s;
  if (!(w > 0.0 && w < period_s)) return Error::kConfigTimeout;
  period_ns_ = static_cast<std::int64_t>(std::llround(period_s * 1e9));
  window_ns_ = static_cast<std::int64_t>(std::llround(w * 1e9));
  stale_limit_ = stale_limit;
  consecutive_stale_ = 0;
  t_sync_ns_ = 0;
  return Error::kNone;
}

bool CycleClock::stale(Cia402Counters& c, int missing) {
  ++c.stale_cycles;
  c.tpdo_late += static_cast<std::uint64_t>(missing);
  ++consecutive_stale_;
  return consecutive_stale_ >= stale_limit_;
}

void CycleClock::rpdo_sent(Cia402Counters& c, std::int64_t t_done_ns) const {
  const std::int64_t margin_ns = t_sync_ns_ + period_ns_ - t_done_ns;
  if (margin_ns < c.rpdo_margin_min_ns) c.rpdo_margin_min_ns = margin_ns;
  if (margin_ns < 0) ++c.rpdo_margin_negative;
  ++c.rpdo_margins;
}

std::int64_t CycleClock::next_slot_ns(std::int64_t origin_ns, std::int64_t period_ns,
                                      std::int64_t now_ns) {
  if (period_ns <= 0) return 0;
  if (now_ns <= origin_ns + period_ns) return origin_ns + period_ns;
  const std::int64_t n = (now_ns - origin_ns + period_ns - 1) / period_ns;
  return origin_ns + n * period_ns;
}

// --- Cia402Hal's tick path ----------------------------------------------------------------

void Cia402Hal::flush_owed_sync() {
  if (!sync_owed_) return;
  sync_owed_ = false;
  if (fault_.error != Error::kNone || safe_stop_.stopped()) return;
  const std::int64_t t_sync = bus_.now_ns();
  if (send(sync()) != Error::kNone) return;  // best effort: the caller goes on to its own work
  last_sync_ns_ = t_sync;
  cycle_.on_sync(t_sync);
  got_mask_ = 0;
  ++counters_.syncs_sent;
  ++sync_total_;
  sync_sent_ = rpdo_tick_ + 1;
  nmt_.service_heartbeat(bus_.now_ns());
}

Code Cia402Hal::start_cycle(Tick k) {
  const int n = cfg_.drives;
  const std::uint32_t all = (n >= 32) ? 0xFFFFFFFFu : ((1u << n) - 1u);
  // Woken after a pause longer than the drives' RPDO deadline: they have stopped by
  // themselves; no SYNC may latch an old command now.
  if (stalled(bus_.now_ns(), k)) return to_code(fault_.error);
  if (k == 0 || (sync_sent_ >= 0 && got_mask_ != all)) {
    // The last cycle went stale (or this is SYNC 0, after prepare_iteration's bounded wait
    // for the last SYNC's TPDOs): a TPDO of an earlier SYNC arriving now must not pass for
    // this SYNC's. Whatever is queued is drained (TPDO1 dropped and counted as late), and
    // a fault it brings sends no SYNC.
    late_drain_ = true;
    while (bus_.receive(rx_, bus_.now_ns()) == hal::BusResult::kOk) dispatch(rx_, bus_.now_ns());
    late_drain_ = false;
    if (fault_.error != Error::kNone) return to_code(fault_.error);
  }
  // Frames lost on reception since prepare_iteration (kernel queue or controller overflow):
  // a TPDO, EMCY or heartbeat may be gone without trace. One memory read.
  if (const std::uint64_t dropped = bus_.rx_dropped(); dropped != rx_dropped_base_) {
    const Code c = fail(Error::kRxDropped, -1);
    fault_.tick = k;
    fault_.value = static_cast<double>(dropped - rx_dropped_base_);
    return c;
  }
  got_mask_ = 0;
  sync_owed_ = false;
  // Stamped before the send: a stop (SIGSTOP) taken on the way out of the syscall must
  // still count as a pause.
  const std::int64_t t_sync = bus_.now_ns();
  if (const Error e = send(sync()); e != Error::kNone) {
    const Code c = fail(e, -1);
    fault_.tick = k;
    return c;
  }
  last_sync_ns_ = t_sync;
  cycle_.on_sync(t_sync);
  ++counters_.syncs_sent;
  ++sync_total_;
  sync_sent_ = k;
  if (k == 0) grid_after_hold_ = false;  // the iteration's own grid from here
  // The heartbeat after the SYNC, never between the RPDOs and the SYNC.
  nmt_.service_heartbeat(bus_.now_ns());
  return Code::kOk;
}

Code Cia402Hal::read_state(Tick k, hal::JointState& out) {
  // The holder has the bus (hold() without prepare_iteration): nothing may touch it.
  if (holder_.holding()) return Code::kConfigState;
  if (!prepared_) return Code::kConfigState;
  if (safe_stop_.stopped()) return Code::kHalSafeStopped;
  if (refused_) return to_code(fault_.error);
  const int n = cfg_.drives;
  if (k != have_tick_) {
    // Cycle k starts here: the tick after the SYNC we are at, once its RPDOs went out
    // (or the last cycle went stale, or it is the iteration's SYNC 0).
    const bool next = k == sync_sent_ + 1 && (k == 0 || sync_owed_ || stale_tick_ == k - 1);
    if (next) {
      if (const Code c = start_cycle(k); c != Code::kOk) return c;
    } else if (k != sync_sent_ || stale_tick_ == k) {
      // Not the SYNC we are at: hand back what we have, labelled with its true tick.
      out.sample_tick = have_tick_;
      return Code::kOk;
    }
    const std::uint32_t all = (n >= 32) ? 0xFFFFFFFFu : ((1u << n) - 1u);
    const std::int64_t until = cfg_.lockstep_tpdo_wait
                                   ? cycle_.t_sync_ns() + ns(cfg_.tpdo_timeout_s)
                                   : cycle_.tpdo_deadline_ns();
    while (got_mask_ != all) {
      const hal::BusResult r = bus_.receive(rx_, until);
      if (r == hal::BusResult::kTimeout) {
        if (stalled(bus_.now_ns(), k)) return to_code(fault_.error);  // we slept, not the drive
        if (cfg_.lockstep_tpdo_wait) return lockstep_timeout(k);
        return stale_cycle(k, out);
      }
      if (r != hal::BusResult::kOk) {
        const Code c = fail(bus_error(r, Error::kReceiveFailed), -1);
        fault_.tick = k;
        return c;
      }
      const std::int64_t now = bus_.now_ns();
      dispatch(rx_, now);
      if (fault_.error != Error::kNone) return to_code(fault_.error);
    }
    cycle_.complete();
    const std::int64_t now = bus_.now_ns();
    if (stalled(now, k)) return to_code(fault_.error);
    if (!nmt_.check_heartbeats(now)) {
      fault_.tick = k;
      return to_code(fault_.error);
    }
    // Statusword bit 12/11 policy (run_watch.cpp): a drive ignoring the torque is a fault.
    if (!watch_statusword(k)) return to_code(fault_.error);
    if (fault_.error != Error::kNone) return to_code(fault_.error);
    if (const Code c = convert_sample(k); c != Code::kOk) return c;
    have_tick_ = k;
  }
  out.q_rad.resize(n);
  out.qdot_rad_s.resize(n);
  for (int d = 0; d < n; ++d) {
    out.q_rad(d) = q_rad_[d];
    out.qdot_rad_s(d) = qdot_rad_s_[d];
  }
  out.sample_tick = have_tick_;
  return Code::kOk;
}

// The window of SYNC k passed without every TPDO: stale (the last complete tick), or after
// stale_limit_cycles in a row the fault, and nothing more is accepted.
Code Cia402Hal::stale_cycle(Tick k, hal::JointState& out) {
  const int n = cfg_.drives;
  int missing = 0;
  int first = -1;
  for (int d = 0; d < n; ++d) {
    if ((got_mask_ & (1u << d)) != 0) continue;
    ++missing;
    if (first < 0) first = d;
  }
  stale_tick_ = k;
  if (cycle_.stale(counters_, missing)) {
    refused_ = true;
    const Code c = fail(Error::kTpdoTimeout, first);
    fault_.tick = k;
    return c;
  }
  out.sample_tick = have_tick_;  // as the k != sync_sent_ path labels it
  return Code::kOk;
}

// lockstep_tpdo_wait: tpdo_timeout_s passed without every TPDO: the fault at once.
Code Cia402Hal::lockstep_timeout(Tick k) {
  int missing = 0;
  while (missing < cfg_.drives && (got_mask_ & (1u << missing)) != 0) ++missing;
  const Code c = fail(Error::kTpdoTimeout, missing);
  fault_.tick = k;
  return c;
}

// Convert once per new sample (a second read of the same tick returns the same values).
Code Cia402Hal::convert_sample(Tick k) {
  // Periods since the last complete sample: more than one after stale cycles (a held
  // command, task.stale_policy: hold). The plausible step and a velocity from positions
  // are taken over them, not over one period.
  const double periods = (have_tick_ >= 0 && k > have_tick_) ? static_cast<double>(k - have_tick_) : 1.0;
  for (int d = 0; d < cfg_.drives; ++d) {
    const DriveConfig& dc = cfg_.drive[d];
    const double sign = static_cast<double>(dc.scale.sign);
    const double q = sign * static_cast<double>(tpdo_[d].position) * dc.scale.position_lsb_rad() +
                     dc.scale.position_offset_rad;
    double v = sign * static_cast<double>(tpdo_[d].velocity) * dc.scale.velocity_lsb_rad_s();
    const double step_rad =
        static_cast<double>(static_cast<std::int64_t>(tpdo_[d].position) - prev_position_[d]) *
        dc.scale.position_lsb_rad();
    if (have_prev_[d] && !(std::fabs(step_rad) <= periods * max_step_rad_[d])) {
      const Code c = fail(Error::kImplausibleFeedback, d);
      fault_.tick = k;
      fault_.value = step_rad;
      fault_.limit = periods * max_step_rad_[d];
      return c;
    }
    if (dc.velocity_from_position && have_prev_[d]) v = sign * step_rad / (periods * period_s_);
    have_prev_[d] = true;
    prev_position_[d] = tpdo_[d].position;
    if (!(q >= dc.min_position_rad && q <= dc.max_position_rad)) {
      const Code c = fail(Error::kPositionLimit, d);
      fault_.tick = k;
      fault_.value = q;
      fault_.limit = q < dc.min_position_rad ? dc.min_position_rad : dc.max_position_rad;
      return c;
    }
    if (!(std::fabs(v) <= dc.max_velocity_rad_s)) {
      const Code c = fail(Error::kVelocityLimit, d);
      fault_.tick = k;
      fault_.value = v;
      fault_.limit = dc.max_velocity_rad_s;
      return c;
    }
    q_rad_[d] = q;
    qdot_rad_s_[d] = v;
  }
  return Code::kOk;
}

Code Cia402Hal::write_torque(Tick k, const JointVector& torque_Nm) {
  if (holder_.holding()) return Code::kConfigState;  // as in read_state
  if (!prepared_) return Code::kConfigState;
  if (safe_stop_.stopped()) return Code::kHalSafeStopped;
  if (refused_) return to_code(fault_.error);
  const int n = cfg_.drives;
  if (torque_Nm.size() != n) return Code::kConfigJointCount;
  // Tick k's sample, or cycle k went stale (read_state handed back an older sample): the
  // executive's stale hold (task.stale_policy: hold) sends the previous command for it.
  if (k != sync_sent_ || (k != have_tick_ && stale_tick_ != k)) {
    const Code c = fail(Error::kOutOfOrder, -1);
    fault_.tick = k;
    return c;
  }
  // Paused between the read and this write (SIGSTOP, host stall): do not resume blindly.
  const std::int64_t t_cmd = bus_.now_ns();
  if (stalled(t_cmd, k)) return to_code(fault_.error);
  Frame frames[kMaxDrives];
  std::int16_t pms[kMaxDrives]{};
  for (int d = 0; d < n; ++d) {
    const DriveConfig& dc = cfg_.drive[d];
    const double t = torque_Nm(d);
    if (!(std::fabs(t) <= dc.max_torque_Nm)) {
      const Code c = fail(Error::kTorqueLimit, d);
      fault_.tick = k;
      fault_.value = t;
      fault_.limit = dc.max_torque_Nm;
      return c;  // nothing of this tick is sent: the drives keep last tick's command
    }
    // Round to nearest: truncation would bias every command towards zero by half a step.
    const long long pm = std::llround(static_cast<double>(dc.scale.sign) * t / dc.scale.torque_lsb_Nm());
    pms[d] = static_cast<std::int16_t>(pm);
    frames[d] = encode_rpdo(plan_[d], controlword::kEnableOperation, pms[d]);
  }
  for (int d = 0; d < n; ++d) last_pm_[d] = pms[d];
  // All RPDOs in one bus call where that is one OS call (sendmmsg on SocketCAN). It closes the gap the
  // per-frame sends had: a SIGSTOP taken on the way out of one send() used to wake up
  // before the next drive's (seen in CI's fault matrix: a torque command to node 2 after
  // the drives had stopped); a stop inside this call is seen by the check after it.
  if (bus_.batch_is_one_call() && n <= 16) {
    int sent = 0;
    if (const Error e = link_.send_batch(frames, n, sent); e != Error::kNone) {
      const Code c = fail(e, sent < n ? sent : -1);
      fault_.tick = k;
      return c;
    }
  } else {
    for (int d = 0; d < n; ++d) {
      // Again before every send: a SIGSTOP takes effect on the way out of a syscall, so a
      // stop inside the previous drive's send() wakes up here, not before the check above.
      if (d > 0 && stalled(bus_.now_ns(), k)) return to_code(fault_.error);
      if (const Error e = send(frames[d]); e != Error::kNone) {
        const Code c = fail(e, d);
        fault_.tick = k;
        return c;
      }
    }
  }
  const std::int64_t t_done = bus_.now_ns();
  cycle_.rpdo_sent(counters_, t_done);
  if (stalled(t_done, k)) return to_code(fault_.error);  // no SYNC may act on them either
  rpdo_tick_ = k;
  sync_owed_ = true;  // SYNC k+1: read_state(k + 1), or flush_owed_sync, or the holder
  return Code::kOk;
}

}  // namespace aslpd::cia402
