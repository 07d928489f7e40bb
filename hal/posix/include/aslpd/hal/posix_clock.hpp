// POSIX implementation of the executive's clock seam: CLOCK_MONOTONIC and
// clock_nanosleep(TIMER_ABSTIME), so a late wake never shifts the next
// deadline. Cost: one vDSO clock_gettime per now_ns(); one syscall per sleep.
#pragma once

#include "aslpd/hal/clock.hpp"

namespace aslpd::hal {

class PosixClock final : public Clock {
 public:
  std::int64_t now_ns() override;
  void sleep_until_ns(std::int64_t deadline_ns) override;
};

}  // namespace aslpd::hal
