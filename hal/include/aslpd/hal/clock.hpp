// Time seam: the executive's only source of time. The POSIX implementation
// (clock_nanosleep on CLOCK_MONOTONIC with TIMER_ABSTIME) is in hal/posix;
// tests use a fake clock.
#pragma once

#include <cstdint>

namespace aslpd::hal {

class Clock {
 public:
  Clock() = default;
  Clock(const Clock&) = delete;
  Clock& operator=(const Clock&) = delete;
  virtual ~Clock() = default;
  // Monotonic time, nanoseconds from an arbitrary origin.
  virtual std::int64_t now_ns() = 0;
  // Sleeps until the absolute monotonic time deadline_ns (returns at once if
  // it has passed). Absolute deadlines: a late wake never shifts later ticks.
  virtual void sleep_until_ns(std::int64_t deadline_ns) = 0;
};

}  // namespace aslpd::hal
