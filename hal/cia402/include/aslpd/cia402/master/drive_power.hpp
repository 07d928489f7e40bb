// DrivePower: the CiA 402 power state machine of each drive, over SDO (bring-up, between
// iterations, orderly shutdown). enable_drive(): fault reset if needed (and the fault gate
// allows it), 0x6071 = 0, mode 10
// (CST), shutdown -> switch on -> preload -> enable operation, each step confirmed through
// 0x6041 within state_timeout_s (wait_state), 0x6061 == 10 at the end, then the brake
// released. Preload: the holding torque of the gravity model at the measured positions
// (0x6064 of every drive) written to 0x6071 before "enable operation", so the power stage
// comes on holding the arm. Brake (brake_control): 0x60FE:1 bit 0, applied before any
// power-stage-off, released only in "operation enabled" with the preload in force, each
// followed by its mechanical time with the heartbeat served. It also keeps each drive's last
// statusword (from SDO here, or from TPDO2 through observe()).
//
// Costs: enable_drive: ~12 SDO transfers + n position reads (preload) + 0x6041 polls until
// each state is reached (each bounded by state_timeout_s), + brake_release_s. shut_down: 3-4
// SDO transfers + polls + brake_apply_s. observe(): O(1) (tick path, from dispatch).
// hold_pm(): one gravity-model call (the model's cost) + O(n). Memory: 2 x kMaxDrives
// int16, 2 JointVectors (sized at configure): 320 bytes (x86-64). No heap after configure.
#pragma once

#include <cstdint>

#include "aslpd/cia402/master/link.hpp"
#include "aslpd/hal/gravity_model.hpp"

namespace aslpd::cia402 {

class SdoClient;
class NmtSupervisor;

class DrivePower {
 public:
  // last_pm: Cia402Hal's last target torque per drive (kMaxDrives), set by the preload.
  DrivePower(Link& link, SdoClient& sdo, NmtSupervisor& nmt, DriveInfo* info,
             std::int16_t* last_pm) noexcept
      : link_(link), sdo_(sdo), nmt_(nmt), info_(info), last_pm_(last_pm) {}

  void set_gravity_model(const hal::GravityModel* model) { gravity_ = model; }
  // Asked before enable_drive resets a fault (the coordinator's fault-report policy:
  // kNone lets the reset go ahead, anything else is enable_drive's error). Bring-up only.
  using FaultGate = Error (*)(void* ctx, int d, std::uint16_t statusword);
  void set_fault_gate(FaultGate gate, void* ctx) {
    fault_gate_ = gate;
    gate_ctx_ = ctx;
  }
  const hal::GravityModel* gravity_model() const { return gravity_; }
  // Sizes the gravity model's in/out vectors (configure: the last allocation).
  void configure(int drives);

  // Drive d to "operation enabled" in CST, preloaded, brake released.
  Error enable_drive(int d);
  // Polls 0x6041 until drive d is in `wanted` (kStateTimeout after state_timeout_s).
  Error wait_state(int d, PowerState wanted);
  // 0x6071 = the holding torque at the measured positions (0 without a model).
  Error preload_torque(int d);
  // 0x60FE:1 bit 0 (brake_control only), then wait_s with the heartbeat served.
  Error set_brake(int d, bool applied, double wait_s);
  // Orderly: brake applied, the stop reaction, disable voltage, "switch on disabled"
  // confirmed. False if any step failed (the next steps still run where they can).
  bool shut_down(int d);
  // Per mille that holds the arm at q_rad (one entry per drive) for drive d, round to
  // nearest; ok = false for a non-finite torque or one beyond max_torque_Nm.
  std::int16_t hold_pm(int d, const double* q_rad, bool& ok);
  // The controlword of drive d's configured safe-stop reaction.
  std::uint16_t reaction_controlword(int d) const;

  // A statusword from TPDO2: kept, and info.state updated; the decoded state.
  PowerState observe(int d, std::uint16_t statusword);
  void set_statusword(int d, std::uint16_t statusword) { statusword_[d] = statusword; }
  std::uint16_t statusword(int d) const { return statusword_[d]; }
  std::int16_t preload_pm(int d) const { return preload_pm_[d]; }

 private:
  Link& link_;
  SdoClient& sdo_;
  NmtSupervisor& nmt_;
  DriveInfo* info_;        // state, mode_display
  std::int16_t* last_pm_;  // Cia402Hal's
  const hal::GravityModel* gravity_ = nullptr;
  FaultGate fault_gate_ = nullptr;
  void* gate_ctx_ = nullptr;
  JointVector g_q_rad_;  // gravity model in/out, sized at configure
  JointVector g_torque_Nm_;
  std::uint16_t statusword_[kMaxDrives]{};
  std::int16_t preload_pm_[kMaxDrives]{};
};

}  // namespace aslpd::cia402
