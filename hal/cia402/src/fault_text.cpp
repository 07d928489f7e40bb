// The master's fault text and units: to_string / to_code of Error, format_fault, and the
// JointScale conversions. Pure functions; format_fault uses snprintf (call it after the run,
// never on the tick path). No state, no heap.
#include <cmath>
#include <cstdio>
#include <numbers>

#include "aslpd/cia402/cia402_hal.hpp"
#include "drive_checks.hpp"
#include "safety_policies.hpp"

namespace aslpd::cia402 {

const char* to_string(Error e) noexcept {
  switch (e) {
    case Error::kNone: return "no error";
    case Error::kConfigDriveCount: return "drive count outside 1..12";
    case Error::kConfigNodeId: return "node id outside 1..127, duplicate, or the master's own";
    case Error::kConfigScale: return "scale factor not positive and finite, or sign not +-1";
    case Error::kConfigLimit: return "limit not positive, or beyond what the PDO can carry";
    case Error::kConfigPeriod:
      return "SYNC period not positive (or not a whole microsecond count, or not encodable in 0x60C2)";
    case Error::kConfigBusLoad: return "cyclic PDOs exceed the allowed share of the bus";
    case Error::kConfigTimeout: return "timeout or heartbeat period out of range";
    case Error::kBootTimeout: return "no boot-up message";
    case Error::kSdoTimeout: return "SDO timeout";
    case Error::kSdoAbort: return "SDO abort";
    case Error::kSdoBadReply: return "unexpected SDO reply";
    case Error::kNotCia402: return "device is not a CiA 402 drive (0x1000)";
    case Error::kCstNotSupported: return "cyclic synchronous torque not supported (0x6502 bit 9)";
    case Error::kModeNotReached: return "mode of operation display (0x6061) is not 10 (CST)";
    case Error::kStateTimeout: return "power state machine stuck";
    case Error::kDriveInFault: return "fault reset did not clear the fault";
    case Error::kScaleMismatch: return "the drive's scale differs from the configuration";
    case Error::kRequiredObjectAbsent: return "a required object is absent";
    case Error::kReadOnlyMismatch: return "a read-only object holds another value than needed";
    case Error::kPdoMappingFixed: return "the drive's fixed PDO mapping lacks what the master needs";
    case Error::kVelocityUnit: return "the drive's velocity unit (0x60A9) cannot be decoded";
    case Error::kTpdoTimeout: return "TPDO of this SYNC missing";
    case Error::kEmcy: return "emergency message";
    case Error::kDriveFault: return "drive reports fault";
    case Error::kLeftOperation: return "drive left operation enabled";
    case Error::kUnexpectedBootUp:
      return "boot-up during the run (the drive rebooted, or a second node answers on its id)";
    case Error::kHeartbeatLost: return "heartbeat lost";
    case Error::kTorqueLimit: return "torque beyond the configured limit (not sent)";
    case Error::kPositionLimit: return "position beyond the configured limit";
    case Error::kVelocityLimit: return "velocity beyond the configured limit";
    case Error::kSendFailed: return "send failed";
    case Error::kReceiveFailed: return "receive failed";
    case Error::kBusOff: return "CAN controller bus-off";
    case Error::kOutOfOrder: return "call for a tick the lockstep is not at";
    case Error::kTxQueueFull: return "CAN TX queue full (ENOBUFS): frame not sent";
    case Error::kNetworkDown: return "CAN interface down (ENETDOWN)";
    case Error::kErrorPassive: return "CAN controller error-passive (the bus is failing)";
    case Error::kImplausibleFeedback: return "implausible feedback: position step beyond one period's motion";
    case Error::kLoopStalled: return "control loop stalled longer than the drives' RPDO deadline (s)";
    case Error::kMalformedFrames: return "frames of a wrong length on the drive's own ids";
    case Error::kRxDropped:
      return "frames lost on reception during the run (socket queue overflow SO_RXQ_OVFL or CAN "
             "controller RX overflow): a TPDO, EMCY or heartbeat may be gone";
    case Error::kSafeStopUnconfirmed: return "safe state not confirmed";
    // Safety policies (fault_report.cpp, drive_options.cpp, run_watch.cpp)
    case Error::kFaultAtBringUp: return "drive in fault at bring-up (not reset without clear_faults)";
    case Error::kReactionRefused: return "a fault-reaction object holds a value refused for an arm in gravity";
    case Error::kBrakeNotMappable: return "the drive's RPDO1 cannot carry the brake bit (0x60FE:01)";
    case Error::kTorqueIgnored: return "drive ignores the target torque (statusword bit 12 = 0)";
    case Error::kHoldMoved: return "held between iterations, the arm moved more than one period's step (rad)";
  }
  return "unknown error";
}

Code to_code(Error e) noexcept {
  switch (e) {
    case Error::kNone: return Code::kOk;
    case Error::kConfigDriveCount: return Code::kConfigJointCount;
    case Error::kConfigPeriod: return Code::kConfigRate;
    case Error::kConfigNodeId:
    case Error::kConfigScale:
    case Error::kConfigLimit:
    case Error::kConfigBusLoad:
    case Error::kConfigTimeout: return Code::kConfigLimitInvalid;
    case Error::kBootTimeout:
    case Error::kSdoTimeout:
    case Error::kStateTimeout:
    case Error::kTpdoTimeout:
    case Error::kHeartbeatLost:
    case Error::kSafeStopUnconfirmed: return Code::kHalTimeout;
    case Error::kPositionLimit: return Code::kPositionBound;
    case Error::kVelocityLimit: return Code::kVelocityBound;
    case Error::kSendFailed:
    case Error::kTxQueueFull:
    case Error::kTorqueLimit: return Code::kHalWriteFailed;
    case Error::kLoopStalled: return Code::kHalTimeout;
    case Error::kReceiveFailed:
    case Error::kRxDropped:
    case Error::kOutOfOrder: return Code::kHalReadFailed;
    default: return Code::kHalDeviceFault;
  }
}

double JointScale::position_lsb_rad() const noexcept {
  return 2.0 * std::numbers::pi / (increments_per_rev * gear_ratio);
}
double JointScale::velocity_lsb_rad_s() const noexcept {
  return 2.0 * std::numbers::pi / (velocity_units_per_rev_s * gear_ratio);
}
double JointScale::torque_lsb_Nm() const noexcept { return rated_torque_mNm * 1e-6 * gear_ratio; }

const char* format_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept {
  if (size == 0) return buf;
  int n = 0;
  if (f.drive >= 0) {
    n = std::snprintf(buf, size, "drive %d (node %u, joint %d): ", f.drive + 1,
                      static_cast<unsigned>(f.node), f.drive + 1);
  } else if (f.error >= Error::kTpdoTimeout) {
    // A fault of the bus or of our own loop concerns every drive.
    n = std::snprintf(buf, size, "every drive: ");
  }
  if (n < 0 || static_cast<std::size_t>(n) >= size) return buf;
  char* p = buf + n;
  const std::size_t left = size - static_cast<std::size_t>(n);
  switch (f.error) {
    case Error::kSdoAbort:
      std::snprintf(p, left, "SDO abort 0x%08X (%s) %s 0x%04X:%02X", f.abort_code,
                    abort_text(f.abort_code), f.write ? "writing" : "reading", f.index, f.sub);
      break;
    case Error::kSdoTimeout:
    case Error::kSdoBadReply:
      std::snprintf(p, left, "%s %s 0x%04X:%02X", to_string(f.error),
                    f.write ? "writing" : "reading", f.index, f.sub);
      break;
    case Error::kEmcy:
      std::snprintf(p, left, "EMCY 0x%04X (%s), error register 0x%02X, at tick %lld", f.emcy_code,
                    emcy_text(f.emcy_code), f.error_register, static_cast<long long>(f.tick));
      break;
    case Error::kDriveFault:
    case Error::kLeftOperation:
      std::snprintf(p, left, "%s: statusword 0x%04X (%s) at tick %lld", to_string(f.error),
                    f.statusword, to_string(f.state), static_cast<long long>(f.tick));
      break;
    case Error::kStateTimeout:
      std::snprintf(p, left, "power state machine stuck in '%s' (statusword 0x%04X) waiting for '%s'",
                    to_string(f.state), f.statusword, to_string(f.wanted));
      break;
    case Error::kTorqueLimit:
    case Error::kPositionLimit:
    case Error::kVelocityLimit:
    case Error::kImplausibleFeedback:
    case Error::kLoopStalled:
    case Error::kHoldMoved:
      std::snprintf(p, left, "%s: %g (limit %g) at tick %lld", to_string(f.error), f.value, f.limit,
                    static_cast<long long>(f.tick));
      break;
    case Error::kMalformedFrames:
      std::snprintf(p, left, "%s (id 0x%03X, %u bytes) at tick %lld", to_string(f.error),
                    static_cast<unsigned>(f.value), static_cast<unsigned>(f.limit),
                    static_cast<long long>(f.tick));
      break;
    case Error::kScaleMismatch:
    case Error::kRequiredObjectAbsent:
    case Error::kReadOnlyMismatch:
    case Error::kPdoMappingFixed:
    case Error::kVelocityUnit:
      detail::format_check_fault(f, p, left);
      break;
    // Safety policies: their text is in fault_report.cpp.
    case Error::kFaultAtBringUp:
    case Error::kReactionRefused:
    case Error::kBrakeNotMappable:
    case Error::kTorqueIgnored:
      detail::format_safety_fault(f, p, left);
      break;
    case Error::kConfigBusLoad:
      if (f.drive >= 0) {
        detail::format_check_fault(f, p, left);  // bring-up: the drive's PDO plan
      } else {
        std::snprintf(p, left, "%s", to_string(f.error));
      }
      break;
    case Error::kConfigPeriod:
      if (f.value > 0.0) {
        detail::format_check_fault(f, p, left);
      } else {
        std::snprintf(p, left, "%s", to_string(f.error));
      }
      break;
    case Error::kModeNotReached:
    case Error::kCstNotSupported:
    case Error::kNotCia402:
      std::snprintf(p, left, "%s (read 0x%X)", to_string(f.error), static_cast<unsigned>(f.value));
      break;
    default:
      if (f.tick >= 0) {
        std::snprintf(p, left, "%s at tick %lld", to_string(f.error), static_cast<long long>(f.tick));
      } else {
        std::snprintf(p, left, "%s", to_string(f.error));
      }
      break;
  }
  return buf;
}

}  // namespace aslpd::cia402
