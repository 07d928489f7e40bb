// Per-iteration tracking metrics: max |e_i|, max |e_i'|, RMS e_i per joint.
// Cost: O(n) per tick, no allocation.
#pragma once

#include <cstdint>

#include "aslpd/types.hpp"

namespace aslpd {

struct IterationMetrics {
  int joints = 0;
  std::int64_t samples = 0;
  double max_abs_e_rad[kMaxJoints]{};
  double max_abs_edot_rad_s[kMaxJoints]{};
  double sum_sq_e_rad2[kMaxJoints]{};

  void reset(int n);
  void accumulate(const JointVector& e_rad, const JointVector& edot_rad_s);
  double rms_e_rad(int joint) const;
};

}  // namespace aslpd
