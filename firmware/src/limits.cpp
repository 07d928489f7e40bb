#include "aslpd/limits.hpp"

#include <cmath>

namespace aslpd {

Code validate(const JointLimits& l) {
  const double magnitudes[] = {l.max_torque_Nm, l.max_slew_Nm_per_s, l.max_abs_error_rad,
                               l.max_abs_velocity_rad_s};
  for (double m : magnitudes) {
    if (std::isnan(m) || !(m > 0.0)) return Code::kConfigLimitInvalid;
  }
  if (std::isnan(l.min_position_rad) || std::isnan(l.max_position_rad) ||
      !(l.min_position_rad < l.max_position_rad)) {
    return Code::kConfigLimitInvalid;
  }
  return Code::kOk;
}

}  // namespace aslpd
