#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "aslpd/executive.hpp"

namespace aslpd {
namespace {

// Fake monotonic clock: time moves only when the loop sleeps or a "work" cost
// is charged by the scripted HAL.
class FakeClock final : public hal::Clock {
 public:
  std::int64_t now_ns() override { return t_ns; }
  void sleep_until_ns(std::int64_t deadline_ns) override {
    deadlines.push_back(deadline_ns);
    if (deadline_ns > t_ns) t_ns = deadline_ns;
  }
  std::int64_t t_ns = 1'000'000;
  std::vector<std::int64_t> deadlines;
};

// HAL test double: perfect tracking of a constant reference (zero error),
// scripted faults, and a per-tick work cost charged to the fake clock.
class ScriptedHal final : public hal::Hal {
 public:
  int joints() const override { return 2; }
  Code configure(double period_s) override {
    period = period_s;
    return Code::kOk;
  }
  Code activate() override { return Code::kOk; }
  Code prepare_iteration(const JointVector&, const JointVector&) override {
    safe_stopped = false;
    return Code::kOk;
  }
  Code read_state(Tick k, hal::JointState& out) override {
    out.q_rad.setConstant(2, 0.5);
    out.qdot_rad_s.setZero(2);
    out.sample_tick = (k == stale_at) ? k - 1 : k;
    if (k == nan_at) out.q_rad(1) = std::numeric_limits<double>::quiet_NaN();
    return Code::kOk;
  }
  Code write_torque(Tick k, const JointVector& torque_Nm) override {
    if (safe_stopped) return Code::kHalSafeStopped;
    torques.push_back(torque_Nm(0));
    if (clock != nullptr) clock->t_ns += (k == slow_tick) ? slow_cost_ns : cost_ns;
    return Code::kOk;
  }
  Code request_safe_stop(const FaultDetail& why) override {
    safe_stopped = true;
    ++safe_stops;
    cause = why;
    return Code::kOk;
  }
  Code deactivate() override { return Code::kOk; }

  double period = 0.0;
  Tick nan_at = -1;
  Tick stale_at = -1;
  Tick slow_tick = -1;
  std::int64_t cost_ns = 0;
  std::int64_t slow_cost_ns = 0;
  FakeClock* clock = nullptr;
  bool safe_stopped = false;
  int safe_stops = 0;
  FaultDetail cause{};
  std::vector<double> torques;
};

// Constant reference q_d = 0.5, q_d' = 0 on [0, 10 ticks at 1 kHz].
class ConstantReference final : public Reference {
 public:
  int joints() const override { return 2; }
  double duration_s() const override { return 0.01; }
  void sample(double, ReferenceSample& out) const override {
    out.q_rad.setConstant(2, 0.5 + offset);
    out.qdot_rad_s.setZero(2);
    out.qddot_rad_s2.setZero(2);
  }
  double offset = 0.0;
};

struct Rig {
  std::vector<double> mem = std::vector<double>(FeedforwardStore::required_doubles(10, 2, 2));
  AslPdController ctl;
  ConstantReference ref;
  ScriptedHal hal;
  FakeClock clock;
  TickExecutive exec;

  explicit Rig(Pacing pacing) {
    ControllerConfig c{};
    c.joints = 2;
    c.kp0.setConstant(2, 100.0);
    c.kd0.setConstant(2, 1.0);
    c.period_s = 1e-3;
    EXPECT_EQ(ctl.configure(c, mem, 10), Code::kOk);
    hal.clock = &clock;
    ExecutiveConfig ec{};
    ec.rate_hz = 1000.0;
    ec.pacing = pacing;
    EXPECT_EQ(exec.configure(ctl, ref, hal, &clock, ec), Code::kOk);
  }
};

TEST(Executive, PacedDeadlinesStayOnTheGridAndOverrunsAreCounted) {
  Rig r(Pacing::kPaced);
  r.hal.cost_ns = 200'000;           // 0.2 ms of work per tick
  r.hal.slow_tick = 3;
  r.hal.slow_cost_ns = 2'500'000;    // tick 3 takes 2.5 periods
  const std::int64_t start = r.clock.t_ns;
  const IterationReport rep = r.exec.run_iteration(0);
  ASSERT_EQ(rep.result, Code::kOk);
  EXPECT_EQ(rep.ticks_run, 10);
  ASSERT_EQ(r.clock.deadlines.size(), 10u);
  for (std::size_t k = 0; k < 10; ++k) {
    EXPECT_EQ(r.clock.deadlines[k], start + 1'000'000 + static_cast<std::int64_t>(k) * 1'000'000)
        << "deadline of tick " << k << " drifted";
  }
  // Relative to t0: tick 3 wakes at 3 ms and ends at 5.5 ms, past its next
  // deadline (4 ms): overrun. Tick 4 wakes 1.5 ms late at 5.5, ends 5.7 > 5:
  // overrun. Tick 5 wakes at 5.7, ends 5.9 < 6: on time again.
  EXPECT_EQ(rep.overruns, 2);
  EXPECT_EQ(rep.max_wake_late_ns, 1'500'000);  // tick 4 woke 1.5 ms late
}

class RecordingCycles final : public CycleObserver {
 public:
  void on_cycle(const CycleTiming& t) override { cycles.push_back(t); }
  std::vector<CycleTiming> cycles;
};

TEST(Executive, CycleObserverGetsWakeComputeAndOverrunPerTick) {
  Rig r(Pacing::kPaced);
  r.hal.cost_ns = 200'000;
  r.hal.slow_tick = 3;
  r.hal.slow_cost_ns = 2'500'000;
  RecordingCycles rec;
  r.exec.set_cycle_observer(&rec);
  ASSERT_EQ(r.exec.run_iteration(0).result, Code::kOk);
  ASSERT_EQ(rec.cycles.size(), 10u);
  EXPECT_EQ(rec.cycles[0].wake_late_ns, 0);
  EXPECT_EQ(rec.cycles[0].compute_ns, 200'000);  // the HAL write charges the work
  EXPECT_EQ(rec.cycles[3].compute_ns, 2'500'000);
  EXPECT_TRUE(rec.cycles[3].overrun);
  EXPECT_EQ(rec.cycles[4].wake_late_ns, 1'500'000);
  EXPECT_TRUE(rec.cycles[4].overrun);
  EXPECT_FALSE(rec.cycles[5].overrun);
  EXPECT_EQ(rec.cycles[9].k, 9);
}

TEST(Executive, FreeRunningNeverSleeps) {
  Rig r(Pacing::kFreeRunning);
  const IterationReport rep = r.exec.run_iteration(0);
  ASSERT_EQ(rep.result, Code::kOk);
  EXPECT_TRUE(r.clock.deadlines.empty());
  EXPECT_EQ(rep.overruns, 0);
}

TEST(Executive, PacedWithoutClockIsRefused) {
  Rig r(Pacing::kFreeRunning);
  TickExecutive e;
  ExecutiveConfig ec{};
  ec.rate_hz = 1000.0;
  ec.pacing = Pacing::kPaced;
  EXPECT_EQ(e.configure(r.ctl, r.ref, r.hal, nullptr, ec), Code::kConfigRate);
  ec.pacing = Pacing::kFreeRunning;
  ec.rate_hz = 2000.0;  // 20 ticks do not fit a 10-tick store
  EXPECT_EQ(e.configure(r.ctl, r.ref, r.hal, nullptr, ec), Code::kConfigCapacity);
}

TEST(Executive, FaultRequestsSafeStopAndKeepsFeedforward) {
  Rig r(Pacing::kFreeRunning);
  r.ref.offset = 0.1;  // constant error 0.1 rad: torque 100 * 0.1 = 10 N m at beta 1
  ASSERT_EQ(r.exec.run_iteration(0).result, Code::kOk);
  ASSERT_EQ(r.ctl.store().committed_iterations(), 1);

  r.hal.nan_at = 6;
  const IterationReport bad = r.exec.run_iteration(1);
  EXPECT_EQ(bad.result, Code::kNonFiniteState);
  EXPECT_EQ(bad.fault.tick, 6);
  EXPECT_EQ(bad.fault.joint, 1);
  EXPECT_EQ(bad.ticks_run, 6);
  EXPECT_EQ(r.hal.safe_stops, 1);
  EXPECT_EQ(r.hal.cause.code, Code::kNonFiniteState);
  EXPECT_EQ(r.ctl.store().committed_iterations(), 1);  // no swap on abort

  // Iteration 2 (beta 4) learns from iteration 0's profile (10 N m): 40 + 10.
  // Had the aborted iteration 1 (beta 2: 20 + 10 = 30 N m) been swapped in, 70.
  r.hal.nan_at = -1;
  r.hal.torques.clear();
  const IterationReport next = r.exec.run_iteration(2);
  ASSERT_EQ(next.result, Code::kOk);
  EXPECT_NEAR(r.hal.torques.front(), 4.0 * 10.0 + 10.0, 1e-9);
}

TEST(Executive, StaleFeedbackAborts) {
  Rig r(Pacing::kFreeRunning);
  r.hal.stale_at = 4;
  const IterationReport rep = r.exec.run_iteration(0);
  EXPECT_EQ(rep.result, Code::kStaleFeedback);
  EXPECT_EQ(rep.fault.tick, 4);
  EXPECT_EQ(r.hal.safe_stops, 1);
  EXPECT_EQ(r.hal.torques.size(), 4u);  // nothing written from the stale tick on
}

}  // namespace
}  // namespace aslpd
