// Holder (master/holder.hpp): the thread that keeps the SYNC grid between iterations, and
// Cia402Hal's side of it: hold(), the held cycle, taking the bus back, next_cycle_ns().
#include "aslpd/cia402/master/holder.hpp"

#include <chrono>
#include <cmath>

#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {

void Holder::start(CycleFn fn, void* ctx, std::int64_t origin_ns, std::int64_t period_ns) {
  fn_ = fn;
  ctx_ = ctx;
  period_ns_ = period_ns;
  origin_ns_.store(origin_ns, std::memory_order_release);
  faulted_.store(false, std::memory_order_release);
  busy_.store(true, std::memory_order_release);
  want_.store(kHold, std::memory_order_release);
  if (!thread_.joinable()) thread_ = std::thread(&Holder::run, this);
  gen_.fetch_add(1, std::memory_order_acq_rel);  // publishes everything above
  gen_.notify_one();
}

bool Holder::park(std::int64_t timeout_ns) {
  if (want_.load(std::memory_order_acquire) == kHold) want_.store(kIdle, std::memory_order_release);
  const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
  while (busy_.load(std::memory_order_acquire)) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
  return true;
}

void Holder::shut() {
  if (!thread_.joinable()) return;
  (void)park(2'000'000'000);
  want_.store(kQuit, std::memory_order_release);
  gen_.fetch_add(1, std::memory_order_acq_rel);
  gen_.notify_one();
  thread_.join();
}

void Holder::run() {
  std::uint32_t served = 0;
  for (;;) {
    std::uint32_t g = gen_.load(std::memory_order_acquire);
    while (g == served) {
      gen_.wait(g, std::memory_order_acquire);
      g = gen_.load(std::memory_order_acquire);
    }
    served = g;
    if (want_.load(std::memory_order_acquire) == kQuit) return;
    const std::int64_t origin = origin_ns_.load(std::memory_order_acquire);
    for (std::int64_t n = 1; want_.load(std::memory_order_acquire) == kHold &&
                             gen_.load(std::memory_order_acquire) == served;
         ++n) {
      const bool ok = fn_(ctx_, origin + n * period_ns_);
      cycles_.fetch_add(1, std::memory_order_acq_rel);
      if (!ok) {
        faulted_.store(true, std::memory_order_release);
        break;
      }
    }
    busy_.store(false, std::memory_order_release);  // the bus is the owner's again
  }
}

// --- Cia402Hal's side ---------------------------------------------------------------------

Code Cia402Hal::hold() {
  if (!configured_) return Code::kConfigNotConfigured;
  if (!active_ || !prepared_) return Code::kConfigState;
  if (safe_stop_.stopped()) return Code::kHalSafeStopped;
  if (refused_ || fault_.error != Error::kNone) return to_code(fault_.error);
  if (holder_.holding()) return Code::kOk;
  // A SYNC-locked virtual plant (lockstep): its arm moves one period per SYNC, so SYNCs on a
  // wall-clock grid between iterations would make the run depend on the host's speed. The
  // SYNC the last RPDOs are owed goes out now, right after them (the frame sequence of
  // before issue 20), and nothing more until prepare_iteration.
  if (cfg_.lockstep_tpdo_wait) {
    flush_owed_sync();
    return Code::kOk;
  }
  const int n = cfg_.drives;
  // The holding torque: the gravity model's at the last sampled position, else the last
  // command (what the drives hold anyway until a new RPDO).
  for (int d = 0; d < n; ++d) {
    bool ok = false;
    std::int16_t pm = (have_tick_ >= 0 && power_.gravity_model() != nullptr)
                          ? power_.hold_pm(d, q_rad_, ok)
                          : last_pm_[d];
    if (!ok && power_.gravity_model() != nullptr) pm = last_pm_[d];
    hold_frame_[d] = encode_rpdo(plan_[d], controlword::kEnableOperation, pm);
    hold_position_[d] = tpdo_[d].position;
    hold_have_position_[d] = have_prev_[d];
  }
  // The holder's first SYNC (origin + 1 period) is the one the last RPDOs are owed.
  sync_owed_ = false;
  grid_after_hold_ = true;
  hold_fault_reported_ = false;
  // The grid of the last SYNC; a slot already past (hold() called late) is skipped, never
  // caught up by a burst of SYNCs.
  const std::int64_t now = bus_.now_ns();
  const std::int64_t p = cycle_.period_ns();
  std::int64_t origin = cycle_.t_sync_ns() != 0 ? cycle_.t_sync_ns() : now;
  if (origin + p < now) origin = CycleClock::next_slot_ns(origin, p, now) - p;
  holder_.start(&Cia402Hal::held_cycle_to, this, origin, p);
  return Code::kOk;
}

bool Cia402Hal::held_cycle_to(void* self, std::int64_t t_slot_ns) {
  return static_cast<Cia402Hal*>(self)->held_cycle(t_slot_ns);
}

// One cycle of the holder thread (the bus is its own): to the slot serving what arrives
// (TPDOs of the last held SYNC after its window are dropped), SYNC, heartbeat, the TPDOs
// within the window, the arm checked against where it was held, the holding RPDOs.
bool Cia402Hal::held_cycle(std::int64_t t_slot_ns) {
  // A slot more than a period past (the holder thread was not scheduled): skipped, so the
  // drives never see SYNCs closer together than the period.
  if (bus_.now_ns() > t_slot_ns + cycle_.period_ns()) {
    ++counters_.held_slots_missed;
    return true;
  }
  const int n = cfg_.drives;
  const std::uint32_t all = (n >= 32) ? 0xFFFFFFFFu : ((1u << n) - 1u);
  late_drain_ = got_mask_ != all;
  while (fault_.error == Error::kNone && bus_.receive(rx_, t_slot_ns) == hal::BusResult::kOk) {
    dispatch(rx_, bus_.now_ns());
  }
  late_drain_ = false;
  if (fault_.error != Error::kNone) return hold_fault();
  got_mask_ = 0;
  const std::int64_t t_sync = bus_.now_ns();
  if (const Error e = send(sync()); e != Error::kNone) {
    fail(e, -1);
    return hold_fault();
  }
  last_sync_ns_ = t_sync;
  cycle_.on_sync(t_slot_ns);  // the grid, not the jitter: the next slot stays absolute
  ++counters_.syncs_sent;
  ++counters_.held_cycles;
  ++sync_total_;
  ++sync_sent_;
  nmt_.service_heartbeat(bus_.now_ns());
  const std::int64_t until =
      t_slot_ns + (cfg_.lockstep_tpdo_wait ? ns(cfg_.tpdo_timeout_s) : cycle_.window_ns());
  while (got_mask_ != all && fault_.error == Error::kNone) {
    const hal::BusResult r = bus_.receive(rx_, until);
    if (r == hal::BusResult::kTimeout) break;
    if (r != hal::BusResult::kOk) {
      fail(bus_error(r, Error::kReceiveFailed), -1);
      return hold_fault();
    }
    dispatch(rx_, bus_.now_ns());
  }
  if (fault_.error != Error::kNone) return hold_fault();
  if (got_mask_ != all) {
    int missing = 0;
    for (int d = 0; d < n; ++d) missing += (got_mask_ & (1u << d)) == 0 ? 1 : 0;
    if (cycle_.stale(counters_, missing) || cfg_.lockstep_tpdo_wait) {
      int first = 0;
      while (first < n && (got_mask_ & (1u << first)) != 0) ++first;
      fail(Error::kTpdoTimeout, first);
      return hold_fault();
    }
  } else {
    cycle_.complete();
  }
  if (!nmt_.check_heartbeats(bus_.now_ns())) return hold_fault();
  for (int d = 0; d < n; ++d) {
    if ((got_mask_ & (1u << d)) == 0) continue;
    if (!hold_have_position_[d]) {
      hold_position_[d] = tpdo_[d].position;
      hold_have_position_[d] = true;
      continue;
    }
    // Held still: more than one period's plausible step away from where it was held means
    // the holding torque does not hold (or the feedback is wrong): stop.
    const double moved_rad =
        static_cast<double>(static_cast<std::int64_t>(tpdo_[d].position) - hold_position_[d]) *
        cfg_.drive[d].scale.position_lsb_rad();
    if (!(std::fabs(moved_rad) <= max_step_rad_[d])) {
      fail(Error::kHoldMoved, d);
      fault_.value = moved_rad;
      fault_.limit = max_step_rad_[d];
      return hold_fault();
    }
  }
  for (int d = 0; d < n; ++d) {
    if (const Error e = send(hold_frame_[d]); e != Error::kNone) {
      fail(e, d);
      return hold_fault();
    }
  }
  return true;
}

bool Cia402Hal::hold_fault() {
  fault_.tick = sync_sent_;
  running_ = false;
  (void)safe_stop_.request_safe_stop(sync_total_, sync_sent_, have_tick_ >= 0 ? q_rad_ : nullptr);
  return false;
}

Code Cia402Hal::take_back() {
  if (!holder_.holding()) return Code::kOk;
  // A held cycle lasts at most a period + the window + a few 100 ms send deadlines.
  if (!holder_.park(cycle_.period_ns() + cycle_.window_ns() + 1'000'000'000)) {
    return Code::kHalTimeout;  // the bus is still the holder's: nothing may touch it
  }
  return Code::kOk;
}

std::int64_t Cia402Hal::next_cycle_ns(std::int64_t now_ns) {
  if (!grid_after_hold_ || cycle_.period_ns() <= 0) return 0;
  return CycleClock::next_slot_ns(holder_.holding() ? holder_.origin_ns() : cycle_.t_sync_ns(),
                                  cycle_.period_ns(), now_ns);
}

}  // namespace aslpd::cia402
