// Fixed-number result and fault codes, grouped by kind (hundreds digit).
// Shared by firmware/ and every HAL backend; OS-free.
#pragma once

#include <cstdint>

namespace aslpd {

enum class Code : std::uint16_t {
  kOk = 0,

  // 1xx: configuration (refused before anything moves)
  kConfigJointCount = 100,     // n outside 1..kMaxJoints or mismatched sizes
  kConfigGainNotPositive = 101,
  kConfigScheduleInvalid = 102,  // beta < 1 or decreasing
  kConfigCapacity = 103,         // storage too small / zero ticks
  kConfigLimitInvalid = 104,
  kConfigRate = 105,
  kConfigReference = 106,
  kConfigNotConfigured = 107,    // used before configure()
  kConfigState = 108,            // lifecycle call out of order

  // 2xx: tick-time guards (abort the iteration, request a safe stop)
  kNonFiniteState = 200,
  kNonFiniteTorque = 201,
  kErrorBound = 202,
  kVelocityBound = 203,
  kPositionBound = 204,
  kStaleFeedback = 205,
  kStoreOverflow = 206,  // tick beyond the feedforward capacity
  kReturnTimeout = 207,  // the return move did not settle at the start within its timeout

  // 3xx: hardware abstraction layer
  kHalReadFailed = 300,
  kHalWriteFailed = 301,
  kHalTimeout = 302,
  kHalSafeStopped = 303,  // backend is in its safe state; no torque accepted
  kHalDeviceFault = 304,
};

// Static, never-allocated description of a code.
constexpr const char* to_string(Code code) {
  switch (code) {
    case Code::kOk: return "ok";
    case Code::kConfigJointCount: return "joint count out of range or sizes mismatched";
    case Code::kConfigGainNotPositive: return "Kp0/Kd0 must be positive and finite";
    case Code::kConfigScheduleInvalid: return "gain schedule must be >= 1 and non-decreasing";
    case Code::kConfigCapacity: return "feedforward capacity too small for tf * rate";
    case Code::kConfigLimitInvalid: return "limit must be positive (or infinite)";
    case Code::kConfigRate: return "tick rate must be positive and finite";
    case Code::kConfigReference: return "reference joint count or duration invalid";
    case Code::kConfigNotConfigured: return "used before configure()";
    case Code::kConfigState: return "lifecycle call out of order";
    case Code::kNonFiniteState: return "non-finite joint state";
    case Code::kNonFiniteTorque: return "non-finite torque";
    case Code::kErrorBound: return "tracking error bound exceeded";
    case Code::kVelocityBound: return "joint velocity bound exceeded";
    case Code::kPositionBound: return "joint position bound exceeded";
    case Code::kStaleFeedback: return "stale feedback (state not refreshed for this tick)";
    case Code::kStoreOverflow: return "tick beyond feedforward capacity";
    case Code::kReturnTimeout:
      return "return move did not settle at the start position within its timeout";
    case Code::kHalReadFailed: return "HAL read failed";
    case Code::kHalWriteFailed: return "HAL write failed";
    case Code::kHalTimeout: return "HAL timeout";
    case Code::kHalSafeStopped: return "HAL is in its safe state";
    case Code::kHalDeviceFault: return "device fault";
  }
  return "unknown code";
}

inline bool ok(Code c) { return c == Code::kOk; }

// Detail attached to a fault: which tick and which joint (-1: not joint-specific).
struct FaultDetail {
  Code code = Code::kOk;
  std::int64_t tick = -1;
  int joint = -1;
  double value = 0.0;  // the offending value (error, velocity, ...), if any
};

}  // namespace aslpd
