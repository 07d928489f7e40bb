// The tick executive: runs one iteration tick by tick against a HAL.
//  - kFreeRunning: as fast as the backend answers (simulation, lockstep).
//  - kPaced: tick k is due at t0 + k * period on absolute deadlines
//    (Clock::sleep_until_ns); a tick whose work ends after the next deadline
//    is counted as an overrun. Late ticks are not skipped (the law is indexed
//    by tick) and never shift the grid, so the loop does not drift.
// Per tick: sample reference, read state, controller step, metrics, write
// torque, optional observer. Any fault: request_safe_stop(), abort (no swap).
// A stale sample: fault, or held (ExecutiveConfig::stale_policy). After the last tick
// and after a return move: Hal::hold() (the backend keeps its cycle between iterations);
// then commit, unless the iteration overran more than ExecutiveConfig::max_overruns.
// Paced: the first deadline is the backend's next SYNC slot (Hal::next_cycle_ns) when it
// has a grid, else one period from now.
// With a return move (set_return_move; for a real arm, whose backend does not reset the
// plant): before every iteration the arm is driven back to the task's start and must
// settle there (ReturnMove), through the same read_state/write_torque ticks at the loop
// rate (paced like the task); prepare_iteration() is called before the move and again
// after it (the HAL then counts the task's ticks from 0). Without one: as before, the
// backend's prepare_iteration() puts the plant at the start (simulated reset).
// Memory: the object (a few KiB); no allocation in run_iteration().
#pragma once

#include <cstdint>

#include "aslpd/controller.hpp"
#include "aslpd/hal/clock.hpp"
#include "aslpd/learning_supervisor.hpp"
#include "aslpd/metrics.hpp"
#include "aslpd/return_move.hpp"

namespace aslpd {

enum class Pacing : std::uint8_t { kFreeRunning, kPaced };

// What a sample whose sample_tick != k (no fresh feedback for tick k) does:
//  - kStop: fault kStaleFeedback, safe stop (the default; as before).
//  - kHold: the previous tick's command is re-sent, tick k is not learned from (the store
//    keeps last iteration's feedforward there, AslPdController::hold_tick) and counted in
//    IterationReport::stale_ticks; more than stale_hold_max_ticks in a row is the fault.
enum class StalePolicy : std::uint8_t { kStop, kHold };

struct ExecutiveConfig {
  double rate_hz = 0.0;
  Pacing pacing = Pacing::kFreeRunning;
  // Paced: an iteration with more overruns than this is completed but not committed (the
  // controller's abort path: the store keeps the previous profile), because learning from
  // a disturbed iteration corrupts the profile. -1: no limit (every complete iteration
  // commits, as before).
  std::int64_t max_overruns = -1;
  StalePolicy stale_policy = StalePolicy::kStop;
  std::int64_t stale_hold_max_ticks = 3;  // kHold: consecutive stale ticks tolerated
};

struct IterationReport {
  int iteration = -1;
  Code result = Code::kConfigNotConfigured;
  FaultDetail fault{};
  Tick ticks_run = 0;
  double beta = 1.0;
  IterationMetrics metrics{};
  std::int64_t overruns = 0;     // paced only
  std::int64_t max_wake_late_ns = 0;  // paced only
  // The profile of this iteration became the feedforward of the next. False after a fault,
  // and for a complete iteration with overruns > ExecutiveConfig::max_overruns (result kOk).
  bool committed = false;
  std::int64_t stale_ticks = 0;  // ticks held without fresh feedback (StalePolicy::kHold)
  LearningEvent learning{};           // what the supervisor did after commit
  // The return move before this iteration (ran = false without one).
  struct {
    bool ran = false;
    Tick ticks = 0;                     // move + settling, ticks
    double move_s = 0.0;                // planned duration of the move itself
    double start_error_rad = 0.0;       // max |q - q0| at the first tick of the task
    double start_velocity_rad_s = 0.0;  // max |q'| there
    std::int64_t saturated_ticks = 0;
  } return_move;
};

// Everything the loop knew at one tick; the observer must not allocate or
// block on the real-time path (the tools preallocate their trace buffers).
struct TickRecord {
  int iteration;
  Tick k;
  double t_s;
  const ReferenceSample* ref;
  const hal::JointState* state;
  const StepOutput* out;
};

class TickObserver {
 public:
  TickObserver() = default;
  TickObserver(const TickObserver&) = delete;
  TickObserver& operator=(const TickObserver&) = delete;
  virtual ~TickObserver() = default;
  virtual void on_tick(const TickRecord& record) = 0;
};

// Per-cycle timing of the paced loop (all from the executive's Clock):
// wake latency = actual wake - deadline; compute = wake -> torque written;
// cycle = wake -> end of the tick's work (observer included).
struct CycleTiming {
  Tick k;
  std::int64_t deadline_ns;
  std::int64_t wake_late_ns;
  std::int64_t compute_ns;
  std::int64_t cycle_ns;
  bool overrun;
};

// Receives every paced cycle's timing; runs on the loop thread, so it must be
// bounded and allocation-free (a histogram and a lock-free ring, say).
class CycleObserver {
 public:
  CycleObserver() = default;
  CycleObserver(const CycleObserver&) = delete;
  CycleObserver& operator=(const CycleObserver&) = delete;
  virtual ~CycleObserver() = default;
  virtual void on_cycle(const CycleTiming& timing) = 0;
};

class TickExecutive {
 public:
  // Ticks per iteration = round(tf * rate). Errors: kConfigRate (rate not
  // positive/finite, or pacing without a clock), kConfigReference (joint
  // count differs from controller or HAL), kConfigCapacity (the iteration
  // does not fit the store). The HAL is configured with the period here.
  Code configure(AslPdController& controller, const Reference& reference, hal::Hal& hal,
                 hal::Clock* clock, const ExecutiveConfig& cfg);

  // Optional between-iteration supervisor (Q-filter, clamp, rollback, stop);
  // called after every committed iteration. nullptr: the paper's plain law.
  void set_supervisor(LearningSupervisor* supervisor) { supervisor_ = supervisor; }
  // Optional per-cycle timing sink (paced mode only).
  void set_cycle_observer(CycleObserver* observer) { cycle_observer_ = observer; }
  // Optional return move before every iteration (nullptr: none). Call after configure().
  // kConfigReference: the reference does not start at rest (|q_d'(0)| or |q_d''(0)| above
  // 1e-9: the iteration could not start at the desired state from rest; use a run-up,
  // RunUpReference), or joint counts differ; kConfigNotConfigured: move not configured.
  Code set_return_move(ReturnMove* move);

  // Runs iteration j from prepare_iteration() to commit (or abort).
  IterationReport run_iteration(int iteration, TickObserver* observer = nullptr);

  Tick ticks_per_iteration() const { return ticks_; }
  double period_s() const { return period_s_; }

 private:
  IterationReport fail(IterationReport& rep, const FaultDetail& fault);
  // Drives the arm to q0 and waits until it settles; kOk or the fault (in `fault`).
  Code return_to_start(IterationReport& rep, FaultDetail& fault);
  std::int64_t pace(Tick k, std::int64_t t0_ns, IterationReport& rep);
  // The deadline of tick 0 of a paced run (a return move or the task).
  std::int64_t first_deadline_ns();

  AslPdController* controller_ = nullptr;
  const Reference* reference_ = nullptr;
  hal::Hal* hal_ = nullptr;
  hal::Clock* clock_ = nullptr;
  LearningSupervisor* supervisor_ = nullptr;
  CycleObserver* cycle_observer_ = nullptr;
  ReturnMove* return_move_ = nullptr;
  ExecutiveConfig cfg_{};
  double period_s_ = 0.0;
  std::int64_t period_ns_ = 0;
  Tick ticks_ = 0;
  // Working buffers, sized once at configure.
  ReferenceSample ref_{};
  hal::JointState state_{};
  StepOutput out_{};
  JointVector q0_rad_, rest_rad_s_, hold_Nm_, move_torque_Nm_;
  bool have_move_torque_ = false;
};

}  // namespace aslpd
