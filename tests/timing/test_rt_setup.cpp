// RtSetup's report and strict logic through the RtOps seam (scripted errnos:
// the outcome must not depend on whether CI runs as root), plus the real
// POSIX helpers that need no privilege (pre-touch, per-thread fault counter).
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <thread>

#include "aslpd/hal/rt_setup.hpp"

namespace {

using namespace aslpd::hal;

// Records every call; each step fails with its scripted errno (0: succeeds).
class FakeOps final : public RtOps {
 public:
  int lock_err = 0, sched_err = 0, affinity_err = 0, dma_err = 0;
  int locks = 0, unlocks = 0, sched_sets = 0, affinity_sets = 0, dma_opens = 0, dma_closes = 0;
  int policy = SCHED_OTHER, priority = 0;
  std::uint64_t mask = 0x3;

  int lock_all_memory() override {
    ++locks;
    return lock_err;
  }
  int unlock_all_memory() override {
    ++unlocks;
    return 0;
  }
  std::uint64_t memlock_limit_bytes() override { return 64 * 1024; }
  int rtprio_limit() override { return 0; }
  int get_thread_sched(int& p, int& pr) override {
    p = policy;
    pr = priority;
    return 0;
  }
  int set_thread_sched(int p, int pr) override {
    ++sched_sets;
    if (sched_err != 0) return sched_err;
    policy = p;
    priority = pr;
    return 0;
  }
  int get_thread_affinity(std::uint64_t& m) override {
    m = mask;
    return 0;
  }
  int set_thread_affinity(std::uint64_t m) override {
    ++affinity_sets;
    if (affinity_err != 0) return affinity_err;
    mask = m;
    return 0;
  }
  int open_dma_latency(std::int32_t, int& handle) override {
    ++dma_opens;
    handle = 7;
    return dma_err;
  }
  void close_dma_latency(int) override { ++dma_closes; }
};

RtRequest everything(bool strict) {
  RtRequest rq{};
  rq.lock_memory = true;
  rq.prefault_stack_kib = 16;
  rq.fifo_priority = 80;
  rq.cpu = 1;
  rq.dma_latency_us = 0;
  rq.strict = strict;
  return rq;
}

TEST(RtSetup, NothingRequestedTouchesNothing) {
  FakeOps ops;
  RtSetup rt(ops);
  const RtReport r = rt.apply(RtRequest{});
  EXPECT_TRUE(r.complete());
  EXPECT_FALSE(r.refused);
  for (const RtStepReport& s : r.steps) EXPECT_EQ(s.outcome, RtOutcome::kNotRequested);
  EXPECT_EQ(ops.locks + ops.sched_sets + ops.affinity_sets + ops.dma_opens, 0);
}

TEST(RtSetup, AllPermittedAppliesEachStepAndReleaseRestores) {
  FakeOps ops;
  {
    RtSetup rt(ops);
    const RtReport r = rt.apply(everything(true));
    EXPECT_TRUE(r.complete());
    EXPECT_FALSE(r.refused);
    for (const RtStepReport& s : r.steps) EXPECT_EQ(s.outcome, RtOutcome::kApplied) << s.detail;
    EXPECT_EQ(ops.policy, SCHED_FIFO);
    EXPECT_EQ(ops.priority, 80);
    EXPECT_EQ(ops.mask, 0x2U);
    EXPECT_NE(std::string(r.step(RtStep::kDmaLatency).detail).find("0 us"), std::string::npos);
  }
  // The destructor gave everything back.
  EXPECT_EQ(ops.unlocks, 1);
  EXPECT_EQ(ops.dma_closes, 1);
  EXPECT_EQ(ops.policy, SCHED_OTHER);
  EXPECT_EQ(ops.mask, 0x3U);
}

TEST(RtSetup, NoCapSysNiceIsReportedOnceAndTheRestCarriesOn) {
  FakeOps ops;
  ops.sched_err = EPERM;
  RtSetup rt(ops);
  const RtReport r = rt.apply(everything(false));
  EXPECT_FALSE(r.refused);
  EXPECT_FALSE(r.complete());
  EXPECT_EQ(r.step(RtStep::kFifo).outcome, RtOutcome::kNotPermitted);
  EXPECT_EQ(r.step(RtStep::kFifo).error, EPERM);
  EXPECT_NE(std::string(r.step(RtStep::kFifo).detail).find("CAP_SYS_NICE"), std::string::npos);
  EXPECT_EQ(ops.sched_sets, 1);  // tried once, not retried
  EXPECT_TRUE(r.applied(RtStep::kLockMemory));
  EXPECT_TRUE(r.applied(RtStep::kAffinity));
  EXPECT_TRUE(r.applied(RtStep::kDmaLatency));
}

TEST(RtSetup, MemlockLimitIsNotPermittedWithTheLimitInTheReport) {
  FakeOps ops;
  ops.lock_err = ENOMEM;
  RtSetup rt(ops);
  const RtReport r = rt.apply(everything(false));
  EXPECT_EQ(r.step(RtStep::kLockMemory).outcome, RtOutcome::kNotPermitted);
  EXPECT_NE(std::string(r.step(RtStep::kLockMemory).detail).find("RLIMIT_MEMLOCK 64 KiB"), std::string::npos)
      << r.step(RtStep::kLockMemory).detail;
  rt.release();
  EXPECT_EQ(ops.unlocks, 0);  // nothing was locked, nothing to unlock
}

TEST(RtSetup, StrictRefusesSkipsTheRestAndUndoesWhatWasApplied) {
  FakeOps ops;
  ops.sched_err = EPERM;
  RtSetup rt(ops);
  const RtReport r = rt.apply(everything(true));
  EXPECT_TRUE(r.refused);
  EXPECT_EQ(r.step(RtStep::kLockMemory).outcome, RtOutcome::kApplied);
  EXPECT_EQ(r.step(RtStep::kFifo).outcome, RtOutcome::kNotPermitted);
  EXPECT_EQ(r.step(RtStep::kAffinity).outcome, RtOutcome::kSkipped);
  EXPECT_EQ(r.step(RtStep::kDmaLatency).outcome, RtOutcome::kSkipped);
  EXPECT_EQ(ops.affinity_sets, 0);  // never attempted
  EXPECT_EQ(ops.dma_opens, 0);
  EXPECT_EQ(ops.unlocks, 1);        // the lock taken before the refusal is undone
}

TEST(RtSetup, OtherErrorsAreFailuresNotPermissions) {
  FakeOps ops;
  ops.affinity_err = EINVAL;
  ops.dma_err = ENOENT;
  RtSetup rt(ops);
  RtRequest rq = everything(false);
  rq.fifo_priority = 150;  // out of range: refused before any call
  const RtReport r = rt.apply(rq);
  EXPECT_EQ(r.step(RtStep::kFifo).outcome, RtOutcome::kFailed);
  EXPECT_EQ(r.step(RtStep::kFifo).error, EINVAL);
  EXPECT_EQ(ops.sched_sets, 0);
  EXPECT_EQ(r.step(RtStep::kAffinity).outcome, RtOutcome::kFailed);
  EXPECT_EQ(r.step(RtStep::kDmaLatency).outcome, RtOutcome::kFailed);
  EXPECT_FALSE(r.refused);
}

std::byte* fresh_small_pages(std::size_t bytes) {
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) return nullptr;
  // 4 KiB pages, one fault each: a huge page would serve 2 MiB in one fault.
  (void)madvise(p, bytes, MADV_NOHUGEPAGE);
  return static_cast<std::byte*>(p);
}

TEST(RtSetupPosix, PretouchFaultsPagesInAndTheCounterIsPerThread) {
  // A fresh anonymous mapping has no pages until touched; pretouch must
  // fault each one in, and the per-thread counter must see it.
  constexpr std::size_t kBytes = 4 << 20;  // 1024 pages
  std::byte* a = fresh_small_pages(kBytes);
  std::byte* b = fresh_small_pages(kBytes);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  a[123] = std::byte{1};
  const ThreadFaults before = thread_page_faults();
  pretouch({a, kBytes});
  const ThreadFaults mid = thread_page_faults();
  EXPECT_GE(mid.minor - before.minor, 1000);
  pretouch({a, kBytes});  // resident now: (almost) no new faults
  const ThreadFaults again = thread_page_faults();
  EXPECT_LE(again.minor - mid.minor, 8);
  EXPECT_EQ(static_cast<int>(a[123]), 1);  // pretouch preserves contents
  // 1024 faults taken by another thread are not counted on this one
  // (RUSAGE_SELF would count them); thread start-up costs us a few.
  std::thread other([&] { pretouch({b, kBytes}); });
  other.join();
  const ThreadFaults after = thread_page_faults();
  EXPECT_LT(after.minor - again.minor, 100);
  munmap(a, kBytes);
  munmap(b, kBytes);
}

TEST(RtSetupPosix, PrefaultStackNeedsNoPrivilege) {
  RtSetup rt;
  RtRequest rq{};
  rq.prefault_stack_kib = 128;
  const RtReport r = rt.apply(rq);
  EXPECT_TRUE(r.applied(RtStep::kPrefaultStack));
  EXPECT_TRUE(r.complete());
}

}  // namespace
