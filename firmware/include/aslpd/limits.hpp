// Per-joint limits, because the same core drives real motors.
//  - Torque saturation and slew limit shape the command (never a fault).
//  - Bounds on |e|, |q'| and position are guards: a violation aborts the
//    iteration, requests the backend's safe stop and keeps the feedforward
//    banks as they were.
// Infinity disables a limit. Cost: O(n) compares per tick.
#pragma once

#include <limits>

#include "aslpd/hal/fault.hpp"

namespace aslpd {

struct JointLimits {
  static constexpr double kNone = std::numeric_limits<double>::infinity();
  double max_torque_Nm = kNone;
  double max_slew_Nm_per_s = kNone;
  double max_abs_error_rad = kNone;
  double max_abs_velocity_rad_s = kNone;
  double min_position_rad = -kNone;
  double max_position_rad = kNone;
};

// kConfigLimitInvalid for NaN, a non-positive magnitude limit or min >= max.
Code validate(const JointLimits& limits);

}  // namespace aslpd
