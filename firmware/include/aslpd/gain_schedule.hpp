// Iteration-domain gain switching, eq. (3): K^j = beta(j) K^0.
// beta must be >= 1 and non-decreasing in j (the paper asks for strictly
// increasing; constant beta = 1 is kept as the plain PD-plus-learning case).
// Cost: beta() is O(1) except kGeometric (one pow); no allocation.
#pragma once

#include "aslpd/hal/fault.hpp"

namespace aslpd {

enum class ScheduleKind : std::uint8_t {
  kPaper,      // beta(0) = 1, beta(j) = 2 j for j >= 1
  kConstant,   // beta(j) = a
  kLinear,     // beta(j) = a + b j
  kGeometric,  // beta(j) = r^j
};

struct ScheduleConfig {
  ScheduleKind kind = ScheduleKind::kPaper;
  double a = 1.0;  // constant value, or linear offset
  double b = 0.0;  // linear slope per iteration
  double r = 1.0;  // geometric ratio
  // Optional cap beta_max; infinity means none.
  double cap = __builtin_huge_val();
};

class GainSchedule {
 public:
  // Validates the schedule. Errors: kConfigScheduleInvalid when beta(0) < 1,
  // the schedule decreases (b < 0, r < 1), a parameter is not finite, or the
  // cap is below beta(0).
  Code configure(const ScheduleConfig& cfg);
  double beta(int iteration) const;
  const ScheduleConfig& config() const { return cfg_; }

 private:
  ScheduleConfig cfg_{};
  bool configured_ = false;
};

}  // namespace aslpd
