// Counts every heap allocation (global operator new and malloc/calloc/realloc
// interposition) across whole iterations of the serial study after configure:
// ticks, the bank swap and the iteration boundary. Also counts the page faults
// of this thread over the same span.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "serial_study.hpp"
#include "alloc_counter.hpp"

using aslpd::test_support::g_allocations;
using aslpd::test_support::g_counting;

namespace {

long thread_page_faults() {
  rusage ru{};
  getrusage(RUSAGE_THREAD, &ru);
  return ru.ru_minflt + ru.ru_majflt;
}

TEST(NoAllocation, CounterSeesAllocations) {
  // The counter must be live, or the zero below proves nothing.
  g_allocations = 0;
  g_counting = true;
  int* volatile p = new int(3);  // volatile: the pair could be elided otherwise
  void* q = std::malloc(16);
  g_counting = false;
  delete p;
  std::free(q);
  EXPECT_EQ(g_allocations.load(), 2);
}

TEST(NoAllocation, WholeIterationsAfterConfigureAllocateNothing) {
  aslpd::tools::SerialStudy study;
  aslpd::tools::SerialStudyConfig cfg{};  // 9 iterations at 4 kHz: 180 000 ticks
  ASSERT_EQ(study.configure(cfg), "");
  // Warm-up iteration 0 first, so the page-fault count below sees a touched
  // working set; allocations are counted from the very first tick.
  long ticks = 0;
  g_allocations = 0;
  g_counting = true;
  const aslpd::IterationReport first = study.run_iteration(0);
  const long faults_before = thread_page_faults();
  for (int j = 1; j < cfg.iterations; ++j) {
    const aslpd::IterationReport r = study.run_iteration(j);
    if (!aslpd::ok(r.result)) break;
    ticks += r.ticks_run;
  }
  const long faults_after = thread_page_faults();
  g_counting = false;
  ticks += first.ticks_run;
  EXPECT_GE(ticks, 100000);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations over " << ticks << " ticks";
  EXPECT_EQ(faults_after - faults_before, 0) << "page faults over iterations 1..8";
  EXPECT_EQ(study.controller().store().committed_iterations(), cfg.iterations);
}

}  // namespace

namespace {

TEST(NoAllocation, RobustVariantWithNoiseAndDelayAllocatesNothing) {
  // Gain cap, Q-filter between iterations, sensor noise and a one-tick delay:
  // the supervisor's work between iterations must not allocate either.
  aslpd::tools::SerialStudy study;
  aslpd::tools::SerialStudyConfig cfg{};
  cfg.rate_hz = 1000.0;
  cfg.iterations = 25;  // 125 000 ticks, 24 filter passes
  cfg.actuation_delay_ticks = 1;
  cfg.robust = true;
  cfg.sensor.sigma_q_rad = 1e-4;
  cfg.sensor.sigma_qdot_rad_s = 0.01;
  cfg.learning.rollback_factor = 3.0;
  ASSERT_EQ(study.configure(cfg), "");
  long ticks = 0;
  g_allocations = 0;
  g_counting = true;
  for (int j = 0; j < cfg.iterations; ++j) {
    const aslpd::IterationReport r = study.run_iteration(j);
    if (!aslpd::ok(r.result)) break;
    ticks += r.ticks_run;
  }
  g_counting = false;
  EXPECT_EQ(ticks, 125000);
  EXPECT_EQ(g_allocations.load(), 0);
}

}  // namespace

namespace {

TEST(NoAllocation, RunUpAndReturnMoveAllocateNothing) {
  // The real-arm path: run-up/run-out task, the return move before every iteration
  // (gravity model, no plant reset), one-tick delay.
  aslpd::tools::SerialStudy study;
  aslpd::tools::SerialStudyConfig cfg{};
  cfg.rate_hz = 1000.0;
  cfg.iterations = 3;
  cfg.run_up_s = 1.0;
  cfg.run_out_s = 1.0;
  cfg.return_move = true;
  cfg.actuation_delay_ticks = 1;
  ASSERT_EQ(study.configure(cfg), "");
  long ticks = 0, move_ticks = 0;
  g_allocations = 0;
  g_counting = true;
  for (int j = 0; j < cfg.iterations; ++j) {
    const aslpd::IterationReport r = study.run_iteration(j);
    if (!aslpd::ok(r.result)) break;
    ticks += r.ticks_run;
    move_ticks += r.return_move.ticks;
  }
  g_counting = false;
  EXPECT_EQ(ticks, 21000);
  EXPECT_GT(move_ticks, 3 * 1000);
  EXPECT_EQ(g_allocations.load(), 0);
}

}  // namespace
