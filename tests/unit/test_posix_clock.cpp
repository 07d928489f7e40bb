#include <gtest/gtest.h>

#include "aslpd/hal/posix_clock.hpp"

namespace aslpd::hal {
namespace {

TEST(PosixClock, MonotonicAndSleepsUntilAbsoluteDeadline) {
  PosixClock c;
  const std::int64_t a = c.now_ns();
  const std::int64_t deadline = a + 2'000'000;
  c.sleep_until_ns(deadline);
  const std::int64_t b = c.now_ns();
  EXPECT_GE(b, deadline);  // never early (correctness, not a timing figure)
  // A deadline in the past returns without sleeping until some later time.
  c.sleep_until_ns(a);
  EXPECT_GE(c.now_ns(), b);
}

}  // namespace
}  // namespace aslpd::hal
