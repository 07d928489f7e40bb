#include "aslpd/hal/rt_setup.hpp"

#include <alloca.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace aslpd::hal {
namespace {

class PosixRtOps final : public RtOps {
 public:
  int lock_all_memory() override { return mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; }
  int unlock_all_memory() override { return munlockall() == 0 ? 0 : errno; }
  std::uint64_t memlock_limit_bytes() override {
    rlimit rl{};
    if (getrlimit(RLIMIT_MEMLOCK, &rl) != 0 || rl.rlim_cur == RLIM_INFINITY) return UINT64_MAX;
    return rl.rlim_cur;
  }
  int rtprio_limit() override {
    rlimit rl{};
    if (getrlimit(RLIMIT_RTPRIO, &rl) != 0) return 0;
    return rl.rlim_cur == RLIM_INFINITY ? 99 : static_cast<int>(rl.rlim_cur);
  }
  int get_thread_sched(int& policy, int& priority) override {
    sched_param sp{};
    const int rc = pthread_getschedparam(pthread_self(), &policy, &sp);
    priority = sp.sched_priority;
    return rc;
  }
  int set_thread_sched(int policy, int priority) override {
    sched_param sp{};
    sp.sched_priority = priority;
    return pthread_setschedparam(pthread_self(), policy, &sp);
  }
  int get_thread_affinity(std::uint64_t& mask) override {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (const int rc = pthread_getaffinity_np(pthread_self(), sizeof(set), &set); rc != 0) return rc;
    mask = 0;
    for (std::size_t c = 0; c < 64; ++c) {
      if (CPU_ISSET(c, &set)) mask |= std::uint64_t{1} << c;
    }
    return 0;
  }
  int set_thread_affinity(std::uint64_t mask) override {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (std::size_t c = 0; c < 64; ++c) {
      if ((mask >> c) & 1U) CPU_SET(c, &set);
    }
    return pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  }
  int open_dma_latency(std::int32_t value_us, int& handle) override {
    // The kernel holds the request while the file stays open (PM QoS).
    const int fd = open("/dev/cpu_dma_latency", O_RDWR | O_CLOEXEC);
    if (fd < 0) return errno;
    if (write(fd, &value_us, sizeof(value_us)) != static_cast<ssize_t>(sizeof(value_us))) {
      const int e = errno;
      close(fd);
      return e == 0 ? EIO : e;
    }
    handle = fd;
    return 0;
  }
  void close_dma_latency(int handle) override { close(handle); }
};

bool is_permission(int e) { return e == EPERM || e == EACCES; }

__attribute__((format(printf, 4, 5))) void set(RtStepReport& r, RtOutcome o, int error,
                                               const char* fmt, ...) {
  r.outcome = o;
  r.error = error;
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(r.detail, sizeof(r.detail), fmt, ap);
  va_end(ap);
}

}  // namespace

RtOps& posix_rt_ops() {
  static PosixRtOps ops;
  return ops;
}

const char* to_string(RtStep step) {
  switch (step) {
    case RtStep::kLockMemory: return "mlockall";
    case RtStep::kPrefaultStack: return "prefault stack";
    case RtStep::kFifo: return "SCHED_FIFO";
    case RtStep::kAffinity: return "CPU affinity";
    case RtStep::kDmaLatency: return "cpu_dma_latency";
    case RtStep::kCount: break;
  }
  return "?";
}

const char* to_string(RtOutcome outcome) {
  switch (outcome) {
    case RtOutcome::kNotRequested: return "not requested";
    case RtOutcome::kApplied: return "applied";
    case RtOutcome::kNotPermitted: return "not permitted";
    case RtOutcome::kFailed: return "failed";
    case RtOutcome::kSkipped: return "skipped (strict set-up refused)";
  }
  return "?";
}

bool RtReport::complete() const {
  for (const RtStepReport& s : steps) {
    if (s.outcome != RtOutcome::kNotRequested && s.outcome != RtOutcome::kApplied) return false;
  }
  return true;
}

RtReport RtSetup::apply(const RtRequest& rq) {
  release();
  report_ = RtReport{};
  RtReport& rep = report_;
  // Strict set-up is all or nothing: after the first step not applied the
  // rest are not attempted (kSkipped) and what was applied is undone.
  const auto go = [&](bool requested, RtStep step) {
    if (!requested) return false;
    if (rq.strict && !rep.complete()) {
      rep.step(step).outcome = RtOutcome::kSkipped;
      return false;
    }
    return true;
  };

  if (go(rq.lock_memory, RtStep::kLockMemory)) {
    RtStepReport& r = rep.step(RtStep::kLockMemory);
    const int e = ops_.lock_all_memory();
    if (e == 0) {
      locked_ = true;
      set(r, RtOutcome::kApplied, 0, "current and future pages locked");
    } else if (is_permission(e) || e == ENOMEM) {
      // ENOMEM here is the limit, not the machine: RLIMIT_MEMLOCK without CAP_IPC_LOCK.
      const std::uint64_t lim = ops_.memlock_limit_bytes();
      set(r, RtOutcome::kNotPermitted, e, "RLIMIT_MEMLOCK %llu KiB too low (ulimit -l, CAP_IPC_LOCK)",
          static_cast<unsigned long long>(lim / 1024));
    } else {
      set(r, RtOutcome::kFailed, e, "mlockall: errno %d", e);
    }
  }
  if (go(rq.prefault_stack_kib > 0, RtStep::kPrefaultStack)) {
    prefault_stack(rq.prefault_stack_kib);
    set(rep.step(RtStep::kPrefaultStack), RtOutcome::kApplied, 0, "%zu KiB touched",
        rq.prefault_stack_kib);
  }
  if (go(rq.fifo_priority != 0, RtStep::kFifo)) {
    RtStepReport& r = rep.step(RtStep::kFifo);
    int pol = 0;
    int prio = 0;
    const bool have_old = ops_.get_thread_sched(pol, prio) == 0;
    const int e = (rq.fifo_priority < 1 || rq.fifo_priority > 99)
                      ? EINVAL
                      : ops_.set_thread_sched(SCHED_FIFO, rq.fifo_priority);
    if (e == 0) {
      sched_changed_ = have_old;
      old_policy_ = pol;
      old_priority_ = prio;
      set(r, RtOutcome::kApplied, 0, "priority %d", rq.fifo_priority);
    } else if (is_permission(e)) {
      set(r, RtOutcome::kNotPermitted, e, "priority %d needs CAP_SYS_NICE (RLIMIT_RTPRIO %d)",
          rq.fifo_priority, ops_.rtprio_limit());
    } else {
      set(r, RtOutcome::kFailed, e, "priority %d: errno %d", rq.fifo_priority, e);
    }
  }
  if (go(rq.cpu >= 0, RtStep::kAffinity)) {
    RtStepReport& r = rep.step(RtStep::kAffinity);
    std::uint64_t old = 0;
    const bool have_old = ops_.get_thread_affinity(old) == 0;
    const int e = rq.cpu > 63 ? EINVAL : ops_.set_thread_affinity(std::uint64_t{1} << rq.cpu);
    if (e == 0) {
      affinity_changed_ = have_old;
      old_mask_ = old;
      set(r, RtOutcome::kApplied, 0, "pinned to CPU %d", rq.cpu);
    } else if (is_permission(e)) {
      set(r, RtOutcome::kNotPermitted, e, "CPU %d not allowed for this process", rq.cpu);
    } else {
      set(r, RtOutcome::kFailed, e, "CPU %d: errno %d (no such CPU?)", rq.cpu, e);
    }
  }
  if (go(rq.dma_latency_us >= 0, RtStep::kDmaLatency)) {
    RtStepReport& r = rep.step(RtStep::kDmaLatency);
    int handle = -1;
    const int e = ops_.open_dma_latency(rq.dma_latency_us, handle);
    if (e == 0) {
      dma_handle_ = handle;
      set(r, RtOutcome::kApplied, 0, "held at %d us", static_cast<int>(rq.dma_latency_us));
    } else if (is_permission(e)) {
      set(r, RtOutcome::kNotPermitted, e, "/dev/cpu_dma_latency not writable (errno %d)", e);
    } else {
      set(r, RtOutcome::kFailed, e, "/dev/cpu_dma_latency: errno %d", e);
    }
  }

  if (rq.strict && !rep.complete()) {
    rep.refused = true;
    release();
  }
  return rep;
}

void RtSetup::release() {
  if (dma_handle_ >= 0) {
    ops_.close_dma_latency(dma_handle_);
    dma_handle_ = -1;
  }
  if (affinity_changed_) {
    (void)ops_.set_thread_affinity(old_mask_);
    affinity_changed_ = false;
  }
  if (sched_changed_) {
    (void)ops_.set_thread_sched(old_policy_, old_priority_);
    sched_changed_ = false;
  }
  if (locked_) {
    (void)ops_.unlock_all_memory();
    locked_ = false;
  }
}

// noinline: the touched array must live in this frame, below the caller's.
__attribute__((noinline)) void prefault_stack(std::size_t kib) {
  const std::size_t bytes = kib * 1024;
  auto* p = static_cast<volatile unsigned char*>(alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
  if (bytes > 0) p[bytes - 1] = 0;
}

void pretouch(std::span<std::byte> buffer) {
  const long page = sysconf(_SC_PAGESIZE);
  const std::size_t step = page > 0 ? static_cast<std::size_t>(page) : 4096;
  for (std::size_t i = 0; i < buffer.size(); i += step) {
    // Read-then-write of the same value: faults the page in for writing
    // (a read alone may map the shared zero page) without changing data.
    volatile std::byte* b = &buffer[i];
    *b = *b;
  }
}

ThreadFaults thread_page_faults() {
  rusage ru{};
  if (getrusage(RUSAGE_THREAD, &ru) != 0) return {};
  return ThreadFaults{static_cast<std::int64_t>(ru.ru_minflt), static_cast<std::int64_t>(ru.ru_majflt)};
}

}  // namespace aslpd::hal
