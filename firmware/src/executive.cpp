#include "aslpd/executive.hpp"

#include <cmath>

namespace aslpd {

Code TickExecutive::configure(AslPdController& controller, const Reference& reference,
                              hal::Hal& hal, hal::Clock* clock, const ExecutiveConfig& cfg) {
  controller_ = nullptr;
  if (!(cfg.rate_hz > 0.0) || !std::isfinite(cfg.rate_hz)) return Code::kConfigRate;
  if (cfg.pacing == Pacing::kPaced && clock == nullptr) return Code::kConfigRate;
  if (cfg.max_overruns < -1 || cfg.stale_hold_max_ticks < 0) return Code::kConfigLimitInvalid;
  const int n = controller.joints();
  if (n == 0) return Code::kConfigNotConfigured;
  if (reference.joints() != n || hal.joints() != n) return Code::kConfigReference;
  const double ticks = std::round(reference.duration_s() * cfg.rate_hz);
  if (!(ticks >= 1.0) || ticks > static_cast<double>(controller.store().capacity_ticks())) {
    return Code::kConfigCapacity;
  }
  period_s_ = 1.0 / cfg.rate_hz;
  if (const Code c = hal.configure(period_s_); !ok(c)) return c;
  ticks_ = static_cast<Tick>(ticks);
  period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / cfg.rate_hz));
  cfg_ = cfg;
  controller_ = &controller;
  reference_ = &reference;
  hal_ = &hal;
  clock_ = clock;
  ref_.q_rad.setZero(n);
  ref_.qdot_rad_s.setZero(n);
  ref_.qddot_rad_s2.setZero(n);
  state_.q_rad.setZero(n);
  state_.qdot_rad_s.setZero(n);
  out_.torque_Nm.setZero(n);
  out_.e_rad.setZero(n);
  out_.edot_rad_s.setZero(n);
  out_.feedforward_Nm.setZero(n);
  q0_rad_.setZero(n);
  rest_rad_s_.setZero(n);
  hold_Nm_.setZero(n);
  move_torque_Nm_.setZero(n);
  return_move_ = nullptr;
  return Code::kOk;
}

Code TickExecutive::set_return_move(ReturnMove* move) {
  if (controller_ == nullptr) return Code::kConfigNotConfigured;
  if (move == nullptr) {
    return_move_ = nullptr;
    return Code::kOk;
  }
  if (move->joints() == 0) return Code::kConfigNotConfigured;
  if (move->joints() != controller_->joints()) return Code::kConfigReference;
  reference_->sample(0.0, ref_);
  for (int i = 0; i < controller_->joints(); ++i) {
    if (!(std::fabs(ref_.qdot_rad_s(i)) <= 1e-9) || !(std::fabs(ref_.qddot_rad_s2(i)) <= 1e-9)) {
      return Code::kConfigReference;
    }
  }
  return_move_ = move;
  return Code::kOk;
}

std::int64_t TickExecutive::first_deadline_ns() {
  const std::int64_t now_ns = clock_->now_ns();
  // On the backend's own SYNC grid when it has one (the drives' cycle must not drift
  // against ours); else one period out, so the set-up before it does not eat tick 0.
  const std::int64_t slot_ns = hal_->next_cycle_ns(now_ns);
  return slot_ns != 0 ? slot_ns : now_ns + period_ns_;
}

std::int64_t TickExecutive::pace(Tick k, std::int64_t t0_ns, IterationReport& rep) {
  const std::int64_t deadline_ns = t0_ns + k * period_ns_;
  clock_->sleep_until_ns(deadline_ns);
  const std::int64_t late_ns = clock_->now_ns() - deadline_ns;
  if (late_ns > rep.max_wake_late_ns) rep.max_wake_late_ns = late_ns;
  return deadline_ns;
}

// The move runs on the HAL's ticks 0, 1, ... after its own prepare_iteration (the backend
// must not reset a real arm); every tick is one read_state + write_torque, like the task's.
Code TickExecutive::return_to_start(IterationReport& rep, FaultDetail& fault) {
  rep.return_move.ran = true;
  if (const Code c = hal_->prepare_iteration(q0_rad_, rest_rad_s_); !ok(c)) {
    fault = FaultDetail{c, 0, -1, 0.0};
    return c;
  }
  // Fallback hold torque: the learned feedforward at the task's first tick (zero before the
  // first commit), which holds the arm at the start when the task starts at rest.
  controller_->store().read(0, hold_Nm_);
  const bool paced = cfg_.pacing == Pacing::kPaced;
  const std::int64_t t0_ns = paced ? first_deadline_ns() : 0;
  for (Tick k = 0;; ++k) {
    if (paced) {
      const std::int64_t deadline_ns = pace(k, t0_ns, rep);
      (void)deadline_ns;
    }
    if (const Code c = hal_->read_state(k, state_); !ok(c)) {
      fault = FaultDetail{c, k, -1, 0.0};
      return c;
    }
    if (state_.sample_tick != k) {
      fault = FaultDetail{Code::kStaleFeedback, k, -1, static_cast<double>(state_.sample_tick)};
      return fault.code;
    }
    if (k == 0) {
      if (const Code c = return_move_->begin(state_.q_rad, q0_rad_, &hold_Nm_); !ok(c)) {
        fault = return_move_->last_fault();
        return c;
      }
      rep.return_move.move_s = return_move_->move_duration_s();
    }
    bool settled = false;
    if (const Code c = return_move_->step(state_, move_torque_Nm_, settled); !ok(c)) {
      fault = return_move_->last_fault();
      if (fault.code == Code::kOk) fault = FaultDetail{c, k, -1, 0.0};
      return c;
    }
    if (const Code c = hal_->write_torque(k, move_torque_Nm_); !ok(c)) {
      fault = FaultDetail{c, k, -1, 0.0};
      return c;
    }
    rep.return_move.ticks = k + 1;
    if (settled) break;
  }
  rep.return_move.saturated_ticks = return_move_->saturated_ticks();
  have_move_torque_ = true;
  if (const Code c = hal_->hold(); !ok(c)) {
    fault = FaultDetail{c, rep.return_move.ticks, -1, 0.0};
    return c;
  }
  return Code::kOk;
}

IterationReport TickExecutive::fail(IterationReport& rep, const FaultDetail& fault) {
  rep.result = fault.code;
  rep.fault = fault;
  // Safe stop first: the plant must not keep the last torque while we tidy up.
  hal_->request_safe_stop(fault);
  controller_->abort_iteration();
  return rep;
}

IterationReport TickExecutive::run_iteration(int iteration, TickObserver* observer) {
  IterationReport rep{};
  rep.iteration = iteration;
  if (controller_ == nullptr) return rep;
  rep.metrics.reset(controller_->joints());

  reference_->sample(0.0, ref_);
  q0_rad_ = ref_.q_rad;
  have_move_torque_ = false;
  if (return_move_ != nullptr) {
    FaultDetail fault{};
    if (const Code c = return_to_start(rep, fault); !ok(c)) return fail(rep, fault);
    reference_->sample(0.0, ref_);
  }
  if (const Code c = hal_->prepare_iteration(ref_.q_rad, ref_.qdot_rad_s); !ok(c)) {
    return fail(rep, FaultDetail{c, 0, -1, 0.0});
  }
  // After a return move the actuators hold its last command: the slew limit of tick 0 is
  // taken against it.
  if (const Code c = controller_->begin_iteration(iteration, static_cast<std::size_t>(ticks_),
                                                  have_move_torque_ ? &move_torque_Nm_ : nullptr);
      !ok(c)) {
    return fail(rep, FaultDetail{c, 0, -1, 0.0});
  }
  rep.beta = controller_->beta();

  const bool paced = cfg_.pacing == Pacing::kPaced;
  const std::int64_t t0_ns = paced ? first_deadline_ns() : 0;
  const bool hold_stale = cfg_.stale_policy == StalePolicy::kHold;
  std::int64_t stale_run = 0;  // consecutive stale ticks

  for (Tick k = 0; k < ticks_; ++k) {
    std::int64_t deadline_ns = 0;
    std::int64_t wake_ns = 0;
    if (paced) {
      deadline_ns = t0_ns + k * period_ns_;
      clock_->sleep_until_ns(deadline_ns);
      wake_ns = clock_->now_ns();
      const std::int64_t late_ns = wake_ns - deadline_ns;
      if (late_ns > rep.max_wake_late_ns) rep.max_wake_late_ns = late_ns;
    }
    const double t_s = static_cast<double>(k) * period_s_;
    reference_->sample(t_s, ref_);
    if (const Code c = hal_->read_state(k, state_); !ok(c)) {
      return fail(rep, FaultDetail{c, k, -1, 0.0});
    }
    if (k == 0 && rep.return_move.ran) {
      for (int i = 0; i < state_.q_rad.size(); ++i) {
        rep.return_move.start_error_rad =
            std::fmax(rep.return_move.start_error_rad, std::fabs(state_.q_rad(i) - q0_rad_(i)));
        rep.return_move.start_velocity_rad_s =
            std::fmax(rep.return_move.start_velocity_rad_s, std::fabs(state_.qdot_rad_s(i)));
      }
    }
    const bool stale = state_.sample_tick != k;
    if (stale) {
      // kStop (or too many in a row): the controller's guard refuses it below, as before.
      ++stale_run;
      if (hold_stale && stale_run > cfg_.stale_hold_max_ticks) {
        return fail(rep, FaultDetail{Code::kStaleFeedback, k, -1,
                                     static_cast<double>(state_.sample_tick)});
      }
    } else {
      stale_run = 0;
    }
    if (stale && hold_stale) {
      // No feedback for tick k: the previous command again, and nothing learned from k.
      if (const Code c = controller_->hold_tick(k, out_); !ok(c)) {
        return fail(rep, controller_->last_fault());
      }
      ++rep.stale_ticks;
    } else if (const Code c = controller_->step(k, ref_, state_, out_); !ok(c)) {
      return fail(rep, controller_->last_fault());
    } else {
      rep.metrics.accumulate(out_.e_rad, out_.edot_rad_s, out_.torque_Nm);
    }
    if (const Code c = hal_->write_torque(k, out_.torque_Nm); !ok(c)) {
      return fail(rep, FaultDetail{c, k, -1, 0.0});
    }
    const std::int64_t written_ns = paced ? clock_->now_ns() : 0;
    rep.ticks_run = k + 1;
    if (observer != nullptr) observer->on_tick(TickRecord{iteration, k, t_s, &ref_, &state_, &out_});
    if (paced) {
      const std::int64_t end_ns = clock_->now_ns();
      const bool overrun = end_ns > deadline_ns + period_ns_;
      if (overrun) ++rep.overruns;
      if (cycle_observer_ != nullptr) {
        cycle_observer_->on_cycle(CycleTiming{k, deadline_ns, wake_ns - deadline_ns,
                                              written_ns - wake_ns, end_ns - wake_ns, overrun});
      }
    }
  }

  // The backend holds the arm from here on (between iterations), before the commit and the
  // supervisor's work take their time.
  if (const Code c = hal_->hold(); !ok(c)) return fail(rep, FaultDetail{c, ticks_, -1, 0.0});
  if (cfg_.max_overruns >= 0 && rep.overruns > cfg_.max_overruns) {
    // Complete, but disturbed: not learned from. The store keeps iteration j-1's profile.
    controller_->abort_iteration();
    rep.result = Code::kOk;
    rep.committed = false;
    return rep;
  }
  if (const Code c = controller_->end_iteration(); !ok(c)) {
    return fail(rep, FaultDetail{c, ticks_, -1, 0.0});
  }
  rep.result = Code::kOk;
  rep.committed = true;
  if (supervisor_ != nullptr) rep.learning = supervisor_->after_iteration(iteration, rep.metrics, *controller_);
  return rep;
}

}  // namespace aslpd
