// Cia402Hal::configure_drive: the configuration written to a drive that check_drive()
// (drive_checks.cpp) has confirmed: its PDOs (plan_pdos, pdo_setup.cpp), the unused PDOs
// invalidated, the timing (0x1006, 0x60C2), the limits (0x6072, 0x6080 or 0x607F), the
// stop options (0x6007; the fault reactions 0x605A/B/C/E and 0x1007 in drive_options.cpp), the brake output (0x60FE, brake_control), the watchdogs
// (0x1016, 0x1017). Optional objects absent are notes; read-only ones must hold our value.
//
// Costs: bring-up only, per drive ~25 expedited SDO writes (+ a read back for each
// read-only object, + the PDO set-up's), each bounded by sdo_timeout_s and retries. No
// heap, no exceptions, no text.
#include <cmath>
#include <numbers>

#include "aslpd/cia402/cia402_hal.hpp"
#include "try_error.hpp"

namespace aslpd::cia402 {

namespace {
constexpr std::uint32_t kBrakeBit = 0x1u;  // 0x60FE:1/2 bit 0, "set brake" (CiA 402)
}  // namespace

// Writes the configuration to a drive check_drive() has confirmed (identity, scale, PDOs).
Error Cia402Hal::configure_drive(int d) {
  const DriveConfig& dc = cfg_.drive[d];
  const std::uint8_t n = dc.node_id;
  ASLPD_TRY(plan_pdos(d));  // pdo_setup.cpp: ours, or the drive's fixed mapping followed
  // The PDOs we do not use must not load the bus: those that exist are invalidated (one
  // that said it exists but refuses the write as absent is skipped the same way).
  bool present = false;
  for (std::uint16_t k = 0; k < 4; ++k) {
    for (const std::uint16_t base : {std::uint16_t{0x1400}, std::uint16_t{0x1800}}) {
      const bool used = base == 0x1400 ? k == 0 : k <= 1;
      const std::uint8_t mask = base == 0x1400 ? rpdo_present_[d] : tpdo_present_[d];
      if (used || (mask & (1u << k)) == 0) continue;
      const auto comm = static_cast<std::uint16_t>(base + k);
      const std::uint32_t cob = (base == 0x1400 ? cob::kRpdo1 : cob::kTpdo1) + 0x100u * k + n;
      ASLPD_TRY(write_checked(d, comm, 1, cob::kPdoInvalid | cob, 4, true, present));
      if (!present) add_note(d, comm, 0, NoteKind::kAbsent);
    }
  }
  // Timing: cycle period (us) and interpolation period = mantissa * 10^exponent s (exact:
  // configure() refused a period 0x60C2 cannot encode). Read-only ones must hold it already.
  const auto us = static_cast<std::uint32_t>(std::llround(period_s_ * 1e6));
  ASLPD_TRY(write_checked(d, 0x1006, 0, us, 4, true, present));
  if (!present) add_note(d, 0x1006, 0, NoteKind::kAbsent);
  ASLPD_TRY(set_interpolation_period(d, us));
  // Limits from the configuration (0x6072 from the confirmed scale, see check_drive).
  ASLPD_TRY(sdo_.write(d, 0x6072, 0, static_cast<std::uint32_t>(max_torque_pm_[d]), 2));
  const double motor_rev_s = dc.max_velocity_rad_s * dc.scale.gear_ratio / (2.0 * std::numbers::pi);
  ASLPD_TRY(write_checked(d, 0x6080, 0, static_cast<std::uint32_t>(std::ceil(motor_rev_s * 60.0)), 4,
                          true, present));
  if (!present) {
    // 0x607F (max profile velocity) is in the units of 0x606C.
    const double units = std::ceil(motor_rev_s * dc.scale.velocity_units_per_rev_s);
    const auto v = static_cast<std::uint32_t>(units < 4294967295.0 ? units : 4294967295.0);
    ASLPD_TRY(write_checked(d, 0x607F, 0, v, 4, true, present));
    if (present) add_note(d, 0x6080, 0, NoteKind::kMaxSpeedFromProfile, static_cast<double>(v));
    else add_note(d, 0x6080, 0, NoteKind::kAbsent);
  }
  // Fault-reaction policy (drive_options.cpp): 0x605A, 0x605B, 0x605C, 0x605E, 0x1007.
  ASLPD_TRY(configure_reactions(d));
  ASLPD_TRY(write_checked(d, 0x6007, 0, static_cast<std::uint16_t>(dc.abort_connection_option), 2,
                          true, present));
  if (!present) add_note(d, 0x6007, 0, NoteKind::kAbsent);
  if (dc.brake_control) {
    // Brake output under our control, and applied: it stays so until operation enabled.
    // "Set brake" first, then the mask that hands the output to us: never open in between.
    ASLPD_TRY(sdo_.write(d, 0x60FE, 1, kBrakeBit, 4));
    ASLPD_TRY(sdo_.write(d, 0x60FE, 2, kBrakeBit, 4));
  }
  // Watchdogs: the drive consumes our heartbeat, and produces its own.
  const auto hb_ms = static_cast<std::uint32_t>(std::lround(cfg_.master_heartbeat_timeout_s * 1e3));
  ASLPD_TRY(sdo_.write(d, 0x1016, 1, (static_cast<std::uint32_t>(cfg_.master_node_id) << 16) | hb_ms, 4));
  ASLPD_TRY(sdo_.write(d, 0x1017, 0,
                      static_cast<std::uint32_t>(std::lround(cfg_.drive_heartbeat_period_s * 1e3)), 2));
  return Error::kNone;
}


}  // namespace aslpd::cia402
