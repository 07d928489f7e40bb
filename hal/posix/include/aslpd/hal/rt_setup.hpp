// Real-time set-up of the loop thread, each step optional and reported:
//   lock memory     mlockall(MCL_CURRENT | MCL_FUTURE): no page is ever paged
//                   out, and every page mapped later is faulted in at map time
//   prefault stack  touch N KiB of the calling thread's stack now, so the
//                   loop's deepest call never takes a first-touch fault
//   SCHED_FIFO      at a priority, on the calling thread
//   CPU affinity    the calling thread pinned to one CPU
//   dma latency     /dev/cpu_dma_latency held at a value (us) while the
//                   RtSetup lives: keeps the CPU out of deep C-states, the
//                   same knob cyclictest turns (to 0 by default)
// A step that is not permitted (no CAP_SYS_NICE, RLIMIT_MEMLOCK too low, the
// device not writable) is reported once as kNotPermitted and the rest carry
// on; with strict set the first such step refuses the whole set-up and what
// was applied so far is undone. Call apply() on the thread that will run the
// loop (policy and affinity are per thread; memory locking is per process).
// Memory: the object (~0.5 KiB, the report's fixed-size detail strings).
// Cost: system calls, in apply() and the destructor only; nothing per tick.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace aslpd::hal {

// The system calls RtSetup makes, as a seam: tests script refusals without
// needing (or lacking) root. Every method returns 0 or an errno value.
class RtOps {
 public:
  RtOps() = default;
  RtOps(const RtOps&) = delete;
  RtOps& operator=(const RtOps&) = delete;
  virtual ~RtOps() = default;
  virtual int lock_all_memory() = 0;
  virtual int unlock_all_memory() = 0;
  virtual std::uint64_t memlock_limit_bytes() = 0;  // UINT64_MAX: unlimited
  virtual int rtprio_limit() = 0;                   // RLIMIT_RTPRIO soft limit
  // Current policy/priority of the calling thread, to restore on undo.
  virtual int get_thread_sched(int& policy, int& priority) = 0;
  virtual int set_thread_sched(int policy, int priority) = 0;
  virtual int get_thread_affinity(std::uint64_t& mask) = 0;  // CPUs 0..63
  virtual int set_thread_affinity(std::uint64_t mask) = 0;
  // Opens /dev/cpu_dma_latency and writes the value; the handle keeps it.
  virtual int open_dma_latency(std::int32_t value_us, int& handle) = 0;
  virtual void close_dma_latency(int handle) = 0;
};

// The real Linux calls. One process-wide instance.
RtOps& posix_rt_ops();

enum class RtStep : std::uint8_t { kLockMemory, kPrefaultStack, kFifo, kAffinity, kDmaLatency, kCount };
enum class RtOutcome : std::uint8_t {
  kNotRequested,
  kApplied,
  kNotPermitted,  // EPERM/EACCES/ENOMEM-by-limit: a privilege or limit is missing
  kFailed,        // any other error (bad CPU number, no such device, ...)
  kSkipped,       // not attempted: strict set-up was refused by an earlier step
};

struct RtRequest {
  bool lock_memory = false;
  std::size_t prefault_stack_kib = 0;  // 0: skip
  int fifo_priority = 0;               // 1..99 SCHED_FIFO; 0: leave the policy
  int cpu = -1;                        // 0..63 pins the thread; -1: leave
  std::int32_t dma_latency_us = -1;    // >= 0 holds /dev/cpu_dma_latency; -1: leave
  bool strict = false;                 // refuse (and undo) on the first step not applied
};

struct RtStepReport {
  RtOutcome outcome = RtOutcome::kNotRequested;
  int error = 0;       // errno of the failing call, 0 otherwise
  char detail[80]{};   // human-readable, NUL-terminated
};

struct RtReport {
  RtStepReport steps[static_cast<int>(RtStep::kCount)]{};
  bool refused = false;  // strict and a requested step was not applied
  const RtStepReport& step(RtStep s) const { return steps[static_cast<int>(s)]; }
  RtStepReport& step(RtStep s) { return steps[static_cast<int>(s)]; }
  bool applied(RtStep s) const { return step(s).outcome == RtOutcome::kApplied; }
  // True when every requested step was applied.
  bool complete() const;
};

const char* to_string(RtStep step);
const char* to_string(RtOutcome outcome);

class RtSetup {
 public:
  explicit RtSetup(RtOps& ops = posix_rt_ops()) : ops_(ops) {}
  RtSetup(const RtSetup&) = delete;
  RtSetup& operator=(const RtSetup&) = delete;
  // Releases what apply() took (dma latency handle, memory lock, policy,
  // affinity), as release() does.
  ~RtSetup() { release(); }

  // Applies the requested steps in the order of RtStep. Call once (a second
  // call releases the first set-up before applying).
  RtReport apply(const RtRequest& request);
  // Undoes every applied step; idempotent. Call from the thread that applied.
  void release();
  const RtReport& report() const { return report_; }

 private:
  RtOps& ops_;
  RtReport report_{};
  int dma_handle_ = -1;
  bool locked_ = false;
  bool sched_changed_ = false;
  int old_policy_ = 0;
  int old_priority_ = 0;
  bool affinity_changed_ = false;
  std::uint64_t old_mask_ = 0;
};

// Touches kib KiB of the calling thread's stack (below the caller's frame).
// Stay well inside the thread's stack size (8 MiB for the main thread by
// default; std::thread inherits the RLIMIT_STACK default on glibc).
void prefault_stack(std::size_t kib);

// Writes one byte per page of the buffer (value preserved), so its pages are
// resident before the loop starts (without mlockall they can still be
// reclaimed later; with it they stay).
void pretouch(std::span<std::byte> buffer);
template <typename T>
void pretouch_span(std::span<T> buffer) {
  pretouch(std::as_writable_bytes(buffer));
}

// Page faults of the calling thread so far (getrusage RUSAGE_THREAD: only
// this thread, not a drain thread of the same process). Call it from the loop
// thread before and after a run. Cost: one system call.
struct ThreadFaults {
  std::int64_t minor = 0;
  std::int64_t major = 0;
};
ThreadFaults thread_page_faults();

}  // namespace aslpd::hal
