// The loop's recording path allocates nothing and takes no page faults:
// TelemetryRecorder fed by the TickExecutive in paced mode, on a fake clock
// (so 10^6 ticks take a fraction of a second), with a drain thread popping
// the ring concurrently. Heap use is counted by interposing malloc/calloc/
// realloc and operator new (as tests/unit/test_no_allocation.cpp does), page
// faults by getrusage(RUSAGE_THREAD) on the loop thread, after a warm-up.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <thread>
#include <vector>

#include "aslpd/executive.hpp"
#include "aslpd/hal/rt_setup.hpp"
#include "aslpd/telemetry.hpp"
#include "alloc_counter.hpp"

using aslpd::test_support::g_allocations;
using aslpd::test_support::g_counting;

namespace {

using namespace aslpd;

// Deadlines are met late by a pseudo-random 0..63 us (so the histogram's
// bins all over its range are written), and each now_ns() costs 150 ns of
// "work". Nothing here allocates.
class FakeClock final : public hal::Clock {
 public:
  std::int64_t now_ns() override { return t_ns_ += 150; }
  void sleep_until_ns(std::int64_t deadline_ns) override {
    state_ ^= state_ << 13;
    state_ ^= state_ >> 7;
    state_ ^= state_ << 17;
    const auto late_ns = static_cast<std::int64_t>(state_ % 64'000);
    if (deadline_ns + late_ns > t_ns_) t_ns_ = deadline_ns + late_ns;
  }

 private:
  std::int64_t t_ns_ = 1'000'000'000;
  std::uint64_t state_ = 0x9E3779B97F4A7C15ULL;
};

// A HAL that tracks the (zero) reference perfectly.
class EchoHal final : public hal::Hal {
 public:
  int joints() const override { return 2; }
  Code configure(double) override { return Code::kOk; }
  Code activate() override { return Code::kOk; }
  Code prepare_iteration(const JointVector&, const JointVector&) override { return Code::kOk; }
  Code read_state(Tick k, hal::JointState& out) override {
    out.q_rad.setZero(2);
    out.qdot_rad_s.setZero(2);
    out.sample_tick = k;
    return Code::kOk;
  }
  Code write_torque(Tick, const JointVector&) override { return Code::kOk; }
  Code request_safe_stop(const FaultDetail&) override { return Code::kOk; }
  Code deactivate() override { return Code::kOk; }
};

hal::ThreadFaults faults() { return hal::thread_page_faults(); }

TEST(RecordingNoAllocation, CountersAreLive) {
  // Both counters must be able to see what they guard, or zeros prove nothing.
  g_allocations = 0;
  g_counting = true;
  int* volatile p = new int(3);  // volatile: the pair could be elided otherwise
  void* q = std::malloc(16);
  g_counting = false;
  delete p;
  std::free(q);
  EXPECT_EQ(g_allocations.load(), 2);

  constexpr std::size_t kBytes = 1 << 20;
  void* m = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(m, MAP_FAILED);
  const hal::ThreadFaults before = faults();
  for (std::size_t i = 0; i < kBytes; i += 4096) static_cast<volatile char*>(m)[i] = 1;
  EXPECT_GT(faults().minor - before.minor, 0);
  munmap(m, kBytes);
}

TEST(RecordingNoAllocation, MillionPacedTicksAfterWarmUpAllocateNothingAndFaultNothing) {
  constexpr double kRateHz = 1000.0;
  constexpr std::size_t kTicksPerIteration = 10'000;  // tf = 10 s
  constexpr int kIterations = 100;                    // 10^6 ticks measured

  SinusoidReference ref;
  const SinusoidReference::Joint j[2] = {{0.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0}};
  ref.configure(j, 2, static_cast<double>(kTicksPerIteration) / kRateHz);
  ControllerConfig c{};
  c.joints = 2;
  c.kp0.setConstant(2, 20.0);
  c.kd0.setConstant(2, 10.0);
  c.period_s = 1.0 / kRateHz;
  std::vector<double> store(FeedforwardStore::required_doubles(kTicksPerIteration, 2, 2), 0.0);
  AslPdController ctl;
  ASSERT_EQ(ctl.configure(c, store, kTicksPerIteration), Code::kOk);
  EchoHal hal;
  FakeClock clock;
  TickExecutive exec;
  ExecutiveConfig ec{};
  ec.rate_hz = kRateHz;
  ec.pacing = Pacing::kPaced;
  ASSERT_EQ(exec.configure(ctl, ref, hal, &clock, ec), Code::kOk);

  std::vector<std::uint64_t> wake(100), compute(100), cycle(100);  // 1 us bins
  std::vector<CycleTiming> ring(1024);
  telemetry::TelemetryRecorder rec;
  ASSERT_EQ(rec.configure({wake, compute, cycle, ring}, 1000, 1000), Code::kOk);
  exec.set_cycle_observer(&rec);

  // The drain thread exists before counting starts (creating it allocates).
  std::atomic<bool> done{false};
  std::atomic<long> drained{0};
  std::thread drain([&] {
    CycleTiming t{};
    long n = 0;
    for (;;) {
      const bool finished = done.load(std::memory_order_acquire);
      while (rec.ring().try_pop(t)) ++n;
      if (finished) break;
      std::this_thread::yield();
    }
    drained.store(n);
  });

  // The loop's own set-up: mlockall, as aslpd_timing's loop thread does.
  // Why: without it this shared VM shows 1-2 minor faults in about one run
  // in five over 10^6 ticks, on pages the warm-up had already touched (the
  // kernel ageing unlocked pages); that is what locking is for. Under the
  // lock a fault still shows what the loop must not do: map memory or grow
  // its stack past what the warm-up reached.
  hal::RtSetup rt;
  hal::RtRequest rq{};
  rq.lock_memory = true;
  const bool locked = rt.apply(rq).applied(hal::RtStep::kLockMemory);

  // Warm-up iteration: first touches of every page the loop uses.
  ASSERT_EQ(exec.run_iteration(0).result, Code::kOk);
  const std::uint64_t warm_cycles = rec.cycles();
  g_allocations = 0;
  g_counting = true;
  const hal::ThreadFaults before = faults();
  long ticks = 0;
  for (int it = 1; it <= kIterations; ++it) {
    const IterationReport r = exec.run_iteration(it);
    if (!ok(r.result)) break;
    ticks += r.ticks_run;
  }
  const hal::ThreadFaults after = faults();
  g_counting = false;
  done.store(true, std::memory_order_release);
  drain.join();

  EXPECT_EQ(ticks, 1'000'000);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations over " << ticks << " recorded ticks";
  // The path really ran: every cycle recorded, each either drained or dropped.
  EXPECT_EQ(rec.cycles(), warm_cycles + static_cast<std::uint64_t>(ticks));
  EXPECT_EQ(rec.wake_latency().count(), rec.cycles());
  EXPECT_EQ(static_cast<std::uint64_t>(drained.load()) + rec.ring().dropped(), rec.cycles());
  EXPECT_GT(rec.wake_latency().quantile_ns(0.99), rec.wake_latency().quantile_ns(0.01));
  if (!locked) {
    GTEST_SKIP() << "page-fault check needs mlockall (RLIMIT_MEMLOCK too low here); "
                    "allocations were checked";
  }
  EXPECT_EQ(after.minor - before.minor, 0) << "minor page faults on the loop thread";
  EXPECT_EQ(after.major - before.major, 0) << "major page faults on the loop thread";
}

}  // namespace
