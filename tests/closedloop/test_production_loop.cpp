// The production loop's policies in the executive (issue 20), on the in-process serial arm
// (paper reference, 1 kHz, 5000 ticks) behind a disturbing HAL decorator and a fake clock:
//  - an overrun injected at one tick: counted in that iteration's report, the iteration is
//    complete but not committed with max_overruns 0 (the store's read bank still holds the
//    previous profile, compared with a copy), and the next undisturbed iteration commits;
//  - a stale sample with StalePolicy::kHold: the previous command re-sent, stale_ticks 1,
//    the store entry of that tick last iteration's; 4 stale ticks in a row with a maximum of
//    3: fault and safe stop; kStop: stop at once, as before;
//  - Hal::hold() after the last tick and Hal::next_cycle_ns() for the first deadline;
//  - no allocation on the tick path with all of it (when the counter is linked).
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "aslpd/executive.hpp"
#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/sim/serial_arm.hpp"
#ifdef ASLPD_COUNT_ALLOCATIONS
#include "alloc_counter.hpp"
#endif

namespace aslpd {
namespace {

constexpr double kRateHz = 1000.0;
constexpr std::int64_t kPeriodNs = 1'000'000;

// Time moves when the loop sleeps and when the decorator charges work.
class FakeClock final : public hal::Clock {
 public:
  std::int64_t now_ns() override { return t_ns; }
  void sleep_until_ns(std::int64_t deadline_ns) override {
    if (first_deadline_ns == 0) first_deadline_ns = deadline_ns;
    if (deadline_ns > t_ns) t_ns = deadline_ns;
  }
  std::int64_t t_ns = 1'000'000'000;
  std::int64_t first_deadline_ns = 0;  // of the whole run
};

// Wraps the in-process HAL. Allocation-free: it keeps fixed vectors only.
class DisturbingHal final : public hal::Hal {
 public:
  DisturbingHal(hal::Hal& inner, FakeClock& clock) : inner_(inner), clock_(clock) {}
  int joints() const override { return inner_.joints(); }
  Code configure(double period_s) override { return inner_.configure(period_s); }
  Code activate() override { return inner_.activate(); }
  Code prepare_iteration(const JointVector& q0, const JointVector& qd0) override {
    return inner_.prepare_iteration(q0, qd0);
  }
  Code read_state(Tick k, hal::JointState& out) override {
    const Code c = inner_.read_state(k, out);
    // A stale sample: the state of an older tick, as a backend that missed a TPDO says it.
    if (k >= stale_from && k < stale_from + stale_count) out.sample_tick = k - 1;
    return c;
  }
  Code write_torque(Tick k, const JointVector& torque_Nm) override {
    if (k == stale_from - 1) before_stale_Nm = torque_Nm;
    if (k == stale_from) at_stale_Nm = torque_Nm;
    // The work of this tick takes 1.5 periods: it ends after the next deadline (one
    // overrun); the next tick wakes 0.5 period late and ends in time.
    if (k == overrun_at) clock_.t_ns += kPeriodNs * 3 / 2;
    return inner_.write_torque(k, torque_Nm);
  }
  Code request_safe_stop(const FaultDetail& why) override {
    ++safe_stops;
    return inner_.request_safe_stop(why);
  }
  Code deactivate() override { return inner_.deactivate(); }
  Code hold() override {
    ++holds;
    return Code::kOk;
  }
  std::int64_t next_cycle_ns(std::int64_t now_ns) override {
    return grid_offset_ns == 0 ? 0 : now_ns + grid_offset_ns;
  }

  Tick overrun_at = -1;
  Tick stale_from = -1;
  Tick stale_count = 0;
  std::int64_t grid_offset_ns = 0;  // 0: no grid of its own
  int safe_stops = 0;
  int holds = 0;
  JointVector before_stale_Nm, at_stale_Nm;

 private:
  hal::Hal& inner_;
  FakeClock& clock_;
};

struct Loop {
  sim::SerialArmPlant plant{sim::SerialArmParams{}};
  hal::InProcessHal inner{plant};
  FakeClock clock;
  DisturbingHal hal{inner, clock};
  SinusoidReference ref;
  std::size_t ticks = 5000;
  std::vector<double> mem = std::vector<double>(FeedforwardStore::required_doubles(ticks, 2, 2));
  AslPdController ctl;
  TickExecutive exec;

  explicit Loop(const ExecutiveConfig& overrides) {
    SinusoidReference::make_paper_serial(ref);
    ControllerConfig c{};
    c.joints = 2;
    c.kp0.resize(2);
    c.kd0.resize(2);
    c.kp0 << 20.0, 10.0;
    c.kd0 << 20.0, 10.0;
    c.period_s = 1.0 / kRateHz;
    EXPECT_EQ(ctl.configure(c, mem, ticks), Code::kOk);
    ExecutiveConfig ec = overrides;
    ec.rate_hz = kRateHz;
    EXPECT_EQ(exec.configure(ctl, ref, hal, &clock, ec), Code::kOk);
    EXPECT_EQ(hal.activate(), Code::kOk);
  }
  std::vector<double> profile() const {
    const auto p = ctl.store().previous_profile();
    return {p.begin(), p.end()};
  }
};

ExecutiveConfig paced(std::int64_t max_overruns) {
  ExecutiveConfig ec{};
  ec.pacing = Pacing::kPaced;
  ec.max_overruns = max_overruns;
  return ec;
}

TEST(ProductionLoop, AnOverrunIsCountedAndTheIterationIsNotCommitted) {
  Loop l(paced(0));
  const IterationReport r0 = l.exec.run_iteration(0);
  ASSERT_EQ(r0.result, Code::kOk);
  EXPECT_EQ(r0.overruns, 0);
  EXPECT_TRUE(r0.committed);
  const std::vector<double> before = l.profile();
  ASSERT_EQ(before.size(), 2 * l.ticks);

  l.hal.overrun_at = 1234;
  const IterationReport r1 = l.exec.run_iteration(1);
  EXPECT_EQ(r1.result, Code::kOk);  // complete: no fault, no safe stop
  EXPECT_EQ(r1.ticks_run, 5000);
  EXPECT_EQ(r1.overruns, 1);
  EXPECT_EQ(r1.max_wake_late_ns, kPeriodNs / 2);  // tick 1235 woke half a period late
  EXPECT_FALSE(r1.committed);
  EXPECT_EQ(l.hal.safe_stops, 0);
  EXPECT_EQ(l.ctl.store().committed_iterations(), 1);
  EXPECT_EQ(l.profile(), before) << "the disturbed iteration's profile reached the store";

  l.hal.overrun_at = -1;
  const IterationReport r2 = l.exec.run_iteration(1);  // the same iteration again
  EXPECT_EQ(r2.result, Code::kOk);
  EXPECT_EQ(r2.overruns, 0);
  EXPECT_TRUE(r2.committed);
  EXPECT_EQ(l.ctl.store().committed_iterations(), 2);
  EXPECT_NE(l.profile(), before);
}

TEST(ProductionLoop, UnlimitedOverrunsCommitAsBefore) {
  Loop l(paced(-1));
  l.hal.overrun_at = 10;
  const IterationReport r = l.exec.run_iteration(0);
  EXPECT_EQ(r.overruns, 1);
  EXPECT_TRUE(r.committed);
  EXPECT_EQ(l.ctl.store().committed_iterations(), 1);
}

TEST(ProductionLoop, HoldAfterTheLastTickAndTheFirstDeadlineOnTheBackendsGrid) {
  Loop l(paced(-1));
  l.hal.grid_offset_ns = 250'000;  // the backend's next SYNC slot: 0.25 ms from now
  const std::int64_t start_ns = l.clock.t_ns;
  ASSERT_EQ(l.exec.run_iteration(0).result, Code::kOk);
  EXPECT_EQ(l.clock.first_deadline_ns, start_ns + 250'000);
  EXPECT_EQ(l.hal.holds, 1);
  Loop plain(paced(-1));  // no grid: one period out, as before
  const std::int64_t plain_start_ns = plain.clock.t_ns;
  ASSERT_EQ(plain.exec.run_iteration(0).result, Code::kOk);
  EXPECT_EQ(plain.clock.first_deadline_ns, plain_start_ns + kPeriodNs);
}

ExecutiveConfig holding() {
  ExecutiveConfig ec{};
  ec.stale_policy = StalePolicy::kHold;
  ec.stale_hold_max_ticks = 3;
  return ec;
}

TEST(ProductionLoop, AStaleSampleIsHeldAndNotLearnedFrom) {
  Loop l(holding());
  ASSERT_TRUE(l.exec.run_iteration(0).committed);
  const std::vector<double> before = l.profile();
  l.hal.stale_from = 2000;
  l.hal.stale_count = 1;
  const IterationReport r = l.exec.run_iteration(1);
  ASSERT_EQ(r.result, Code::kOk);
  EXPECT_TRUE(r.committed);
  EXPECT_EQ(r.stale_ticks, 1);
  EXPECT_EQ(l.hal.safe_stops, 0);
  ASSERT_EQ(l.hal.at_stale_Nm.size(), 2);
  EXPECT_EQ(l.hal.at_stale_Nm(0), l.hal.before_stale_Nm(0));  // the previous command again
  EXPECT_EQ(l.hal.at_stale_Nm(1), l.hal.before_stale_Nm(1));
  const std::vector<double> after = l.profile();
  EXPECT_EQ(after[2 * 2000 + 0], before[2 * 2000 + 0]);  // last iteration's, not learned
  EXPECT_EQ(after[2 * 2000 + 1], before[2 * 2000 + 1]);
  EXPECT_NE(after[2 * 1999 + 0], before[2 * 1999 + 0]);  // its neighbours learned
  EXPECT_NE(after[2 * 2001 + 0], before[2 * 2001 + 0]);
}

TEST(ProductionLoop, MoreStaleTicksInARowThanTheMaximumIsAFault) {
  Loop l(holding());
  ASSERT_TRUE(l.exec.run_iteration(0).committed);
  l.hal.stale_from = 2000;
  l.hal.stale_count = 4;
  const IterationReport r = l.exec.run_iteration(1);
  EXPECT_EQ(r.result, Code::kStaleFeedback);
  EXPECT_EQ(r.fault.tick, 2003);  // three held, the fourth refused
  EXPECT_EQ(r.stale_ticks, 3);
  EXPECT_EQ(r.ticks_run, 2003);
  EXPECT_FALSE(r.committed);
  EXPECT_EQ(l.hal.safe_stops, 1);
  EXPECT_EQ(l.ctl.store().committed_iterations(), 1);
}

TEST(ProductionLoop, StopPolicyStopsAtTheFirstStaleSample) {
  Loop l(ExecutiveConfig{});
  ASSERT_TRUE(l.exec.run_iteration(0).committed);
  l.hal.stale_from = 2000;
  l.hal.stale_count = 1;
  const IterationReport r = l.exec.run_iteration(1);
  EXPECT_EQ(r.result, Code::kStaleFeedback);
  EXPECT_EQ(r.fault.tick, 2000);
  EXPECT_EQ(r.ticks_run, 2000);
  EXPECT_EQ(r.stale_ticks, 0);
  EXPECT_EQ(l.hal.safe_stops, 1);
}

TEST(ProductionLoop, StaleAtTickZeroWithNothingToHoldIsAFault) {
  Loop l(holding());
  l.hal.stale_from = 0;
  l.hal.stale_count = 1;
  const IterationReport r = l.exec.run_iteration(0);
  EXPECT_EQ(r.result, Code::kStaleFeedback);
  EXPECT_EQ(r.fault.tick, 0);
  EXPECT_EQ(l.hal.safe_stops, 1);
}

TEST(ProductionLoop, BadPolicySettingsAreRefused) {
  Loop l(ExecutiveConfig{});
  TickExecutive e;
  ExecutiveConfig ec{};
  ec.rate_hz = kRateHz;
  ec.max_overruns = -2;
  EXPECT_EQ(e.configure(l.ctl, l.ref, l.hal, &l.clock, ec), Code::kConfigLimitInvalid);
  ec.max_overruns = 0;
  ec.stale_hold_max_ticks = -1;
  EXPECT_EQ(e.configure(l.ctl, l.ref, l.hal, &l.clock, ec), Code::kConfigLimitInvalid);
}

#ifdef ASLPD_COUNT_ALLOCATIONS
TEST(ProductionLoop, OverrunAndStaleHoldAllocateNothing) {
  ASSERT_TRUE(test_support::counter_sees_an_allocation());
  ExecutiveConfig ec = paced(0);
  ec.stale_policy = StalePolicy::kHold;
  Loop l(ec);
  test_support::g_allocations = 0;
  test_support::g_counting = true;
  const IterationReport r0 = l.exec.run_iteration(0);
  l.hal.overrun_at = 100;
  l.hal.stale_from = 3000;
  l.hal.stale_count = 2;
  const IterationReport r1 = l.exec.run_iteration(1);  // overrun: not committed
  l.hal.overrun_at = -1;
  const IterationReport r2 = l.exec.run_iteration(1);  // stale held, committed
  test_support::g_counting = false;
  EXPECT_TRUE(r0.committed);
  EXPECT_FALSE(r1.committed);
  EXPECT_TRUE(r2.committed);
  EXPECT_EQ(r2.stale_ticks, 2);
  EXPECT_EQ(test_support::g_allocations.load(), 0);
}
#endif

}  // namespace
}  // namespace aslpd
