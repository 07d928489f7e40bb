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
  double max_abs_torque_Nm[kMaxJoints]{};
  // Sum of squared sample-to-sample torque differences: the chatter figure.
  double sum_sq_dtorque_Nm2[kMaxJoints]{};
  double last_torque_Nm[kMaxJoints]{};

  void reset(int n);
  void accumulate(const JointVector& e_rad, const JointVector& edot_rad_s,
                  const JointVector& torque_Nm);
  double rms_e_rad(int joint) const;
  // RMS of T_k - T_{k-1} over the iteration (0 with fewer than two samples).
  double rms_dtorque_Nm(int joint) const;
  // max over joints of max |e_i|.
  double max_abs_e_all_rad() const;
};

}  // namespace aslpd
