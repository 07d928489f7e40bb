// What Cia402Hal learns about a drive before it writes anything to it (issue 14): without an
// EDS the master probes. Drives written by others leave objects out that CiA 402 makes
// optional, or make them read-only; and a drive whose scale differs from the configuration
// turns every torque command into a wrong torque (a rated torque 20x smaller than configured
// drove the arm at 1/20 of the command; 20x larger would be 20x the torque on a real arm).
//
//  - check_drive(d), run for every drive before any drive is configured: device type
//    (0x1000), CST support (0x6502), the scale (0x6076, 0x608F:1/2, 0x6091:1/2, and the
//    velocity unit 0x60A9 where present) against the configuration within 0.1 % (or, scale_from_drive, taken from the drive and the limits
//    derived from it recomputed), and which PDOs exist (sub 1 of 0x1400..0x1403 and
//    0x1800..0x1803; RPDO1, TPDO1 and TPDO2 are required). So nothing carrying a torque
//    (PDO mapping, 0x6072, the 0x6071 preload, an RPDO) is ever sent at an unconfirmed scale,
//    and a missing required object refuses before any power stage is touched.
//  - read_optional / write_checked: an absent object (abort 0x06020000 or 0x06090011) is a
//    note where it is optional; a read-only one (0x06010002 on write) is read back and must
//    hold what we would have written.
//  - notes: numbers in a fixed array (drive, object, kind, values), each said once; the CLI
//    formats them after bring-up with format_note().
//
// Costs: bring-up only. check_drive is 2 + 6 + 8 expedited SDO reads per drive (blocking,
// bounded by the drive's sdo_timeout_s and retries each); write_checked is one SDO write,
// plus one read when the object is read-only. No heap, no exceptions, no locks; no text is
// built here except by format_note / format_check_fault (snprintf, called by the CLI).
#include "drive_checks.hpp"
#include "safety_policies.hpp"
#include "try_error.hpp"

#include <cmath>
#include <cstdio>

namespace aslpd::cia402 {

namespace {

constexpr double kScaleTolerance = 1e-3;  // 0.1 %: beyond any rounding of a real data sheet

bool absent_code(std::uint32_t code) {
  return code == abort_code::kNoObject || code == abort_code::kNoSubindex;
}

bool differs(double drive, double config) {
  return !(std::fabs(drive - config) <= kScaleTolerance * std::fabs(config));
}

// What an object is, and why the master needs it (for the refusal of an absent one).
struct ObjectText {
  const char* name;
  const char* why;  // required: what depends on it; optional: what its absence means
};

ObjectText object_text(std::uint16_t index) {
  switch (index) {
    case 0x1006: return {"communication cycle period", "the drive is not told the SYNC period"};
    case 0x1400: return {"RPDO1", "it carries the controlword and the target torque every SYNC"};
    case 0x1800: return {"TPDO1", "it carries position and velocity every SYNC"};
    case 0x1801: return {"TPDO2", "it carries the statusword the run is supervised by"};
    case 0x6007: return {"abort connection option code", "the drive's own reaction to a lost master applies"};
    case 0x6040: return {"controlword", "the master commands the power state by it every SYNC"};
    case 0x6041: return {"statusword", "the run is supervised by it"};
    case 0x6064: return {"position actual value", "the controller's position feedback"};
    case 0x606C: return {"velocity actual value", "the controller's velocity feedback"};
    case 0x6071: return {"target torque", "it carries the torque command every SYNC"};
    case 0x60A9: return {"SI unit velocity", "the velocity unit is not verified"};
    case 0x1600: return {"RPDO1 mapping", "the drive's own mapping applies"};
    case 0x1A00: return {"TPDO1 mapping", "the drive's own mapping applies"};
    case 0x1A01: return {"TPDO2 mapping", "the drive's own mapping applies"};
    case 0x607F: return {"max profile velocity", "max speed not set"};
    case 0x6080: return {"max motor speed", "max speed not set"};
    case 0x6076: return {"rated torque", "every torque command is in per mille of it"};
    case 0x608F: return {"position encoder resolution", "the position scale cannot be confirmed without it"};
    case 0x6091: return {"gear ratio", "the CiA 402 default 1:1 applies"};
    case 0x60C2: return {"interpolation time period", "the drive is not told the SYNC period"};
    default: break;
  }
  if ((index & 0xFF00u) == 0x1400u || (index & 0xFF00u) == 0x1800u) {
    return {"PDO", "unused PDO, nothing to invalidate"};
  }
  return {"object", "not set"};
}

const char* scale_unit(std::uint16_t index) {
  switch (index) {
    case 0x6076: return "mN m";
    case 0x608F: return "increments per motor rev";
    case 0x60A9: return "velocity units per motor rev/s";
    default: return "motor revs per shaft rev";
  }
}

// Objects whose value is signed (so a read-back prints as the configuration wrote it).
double as_value(std::uint16_t index, std::uint8_t sub, double v) {
  const auto u = static_cast<std::uint32_t>(v);
  if (index == 0x60C2 && sub == 2) return static_cast<double>(static_cast<std::int8_t>(u & 0xFFu));
  if (index == 0x605A || index == 0x6007) {
    return static_cast<double>(static_cast<std::int16_t>(u & 0xFFFFu));
  }
  return v;
}

}  // namespace

namespace detail {

bool interpolation_period(std::uint32_t us, std::uint8_t& mantissa, std::int8_t& exponent) noexcept {
  if (us == 0) return false;
  std::uint32_t m = us;
  int e = -6;
  while (m > 255 && m % 10 == 0) {
    m /= 10;
    ++e;
  }
  if (m > 255) return false;
  mantissa = static_cast<std::uint8_t>(m);
  exponent = static_cast<std::int8_t>(e);
  return true;
}

void format_check_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept {
  const ObjectText t = object_text(f.index);
  switch (f.error) {
    case Error::kScaleMismatch:
      if (f.index == 0x60A9) {
        std::snprintf(buf, size,
                      "0x60A9 %s 0x%08X: drive %.9g, configuration %.9g %s (differs by more "
                      "than 0.1 %%; set velocity_units_per_rev_s, or scale_from_drive: true)",
                      t.name, f.abort_code, f.value, f.limit, scale_unit(f.index));
      } else if (f.abort_code != 0) {
        std::snprintf(buf, size,
                      "0x%04X %s: drive has none (the CiA 402 default 1 applies), configuration "
                      "%.9g %s (put gear_ratio 1 in the configuration, or scale_from_drive: true)",
                      f.index, t.name, f.limit, scale_unit(f.index));
      } else if (!(f.value > 0.0)) {
        std::snprintf(buf, size,
                      "0x%04X %s: drive %.9g %s, configuration %.9g %s (the drive gives no usable "
                      "scale)",
                      f.index, t.name, f.value, scale_unit(f.index), f.limit, scale_unit(f.index));
      } else {
        std::snprintf(buf, size,
                      "0x%04X %s: drive %.9g %s, configuration %.9g %s (differs by more than "
                      "0.1 %%; put the drive's value in the configuration, or scale_from_drive: "
                      "true)",
                      f.index, t.name, f.value, scale_unit(f.index), f.limit, scale_unit(f.index));
      }
      break;
    case Error::kRequiredObjectAbsent:
      std::snprintf(buf, size, "0x%04X:%02X (%s) absent (abort 0x%08X): required, %s", f.index,
                    f.sub, t.name, f.abort_code, t.why);
      break;
    case Error::kReadOnlyMismatch:
      if (f.index == 0x60C2) {
        std::snprintf(buf, size,
                      "0x60C2 (%s) is read-only and holds %.9g us, not the %.9g us of the SYNC "
                      "period",
                      t.name, f.value, f.limit);
        break;
      }
      std::snprintf(buf, size,
                    "0x%04X:%02X (%s) is read-only and holds %.9g, not the %.9g this "
                    "configuration needs",
                    f.index, f.sub, t.name, as_value(f.index, f.sub, f.value),
                    as_value(f.index, f.sub, f.limit));
      break;
    case Error::kVelocityUnit:
      std::snprintf(buf, size,
                    "0x60A9 (%s) = 0x%08X: a velocity unit the master does not decode, so 0x606C "
                    "cannot be scaled (velocity_from_position: true derives it from position)",
                    t.name, f.abort_code);
      break;
    case Error::kPdoMappingFixed: {
      const auto problem = static_cast<PlanProblem>(f.sub);
      const bool rpdo = f.index == 0x6040 || f.index == 0x6071;
      if (f.sub == 0xFF) {
        std::snprintf(buf, size,
                      "0x%04X (%s) is read-only and holds %.0f entries or more than 64 bits: not "
                      "a PDO mapping the master can follow",
                      f.index, t.name, f.value);
      } else if (problem == PlanProblem::kMissing) {
        std::snprintf(buf, size,
                      "0x%04X (%s) is in none of the drive's %s and its mapping is fixed: "
                      "%s read-only without it (%s)",
                      f.index, t.name, rpdo ? "RPDOs" : "TPDOs",
                      rpdo ? "0x1600 is" : "0x1A00 / 0x1A01 are",
                      f.index == 0x606C ? "velocity_from_position: true derives the velocity from "
                                          "position instead"
                                        : "the master cannot run without it");
      } else if (problem == PlanProblem::kWrongSize) {
        std::snprintf(buf, size,
                      "0x%04X (%s) is mapped with %.0f bits in the drive's fixed PDO mapping, not "
                      "the %d of its data type",
                      f.index, t.name, f.value,
                      (f.index == 0x6064 || f.index == 0x606C) ? 32 : 16);
      } else if (problem == PlanProblem::kForeignRpdoEntry) {
        std::snprintf(buf, size,
                      "the drive's fixed RPDO1 (0x1600, read-only) carries 0x%04X, which the "
                      "master does not write (it would be sent as 0 every SYNC; only 0x6040, "
                      "0x6071 and dummy entries are followed)",
                      f.index);
      } else {
        std::snprintf(buf, size,
                      "0x%04X (%s) is only in TPDO2 of the drive's fixed mapping; the master "
                      "reads position and velocity from TPDO1, which goes every SYNC",
                      f.index, t.name);
      }
      break;
    }
    case Error::kConfigBusLoad:
      std::snprintf(buf, size,
                    "with this drive's PDO layout the cyclic frames need %.1f %% of the bus "
                    "(%u bits per cycle), above max_bus_load %.1f %%",
                    100.0 * f.value, f.abort_code, 100.0 * f.limit);
      break;
    case Error::kConfigPeriod:
      std::snprintf(buf, size,
                    "SYNC period %.0f us cannot be written to 0x60C2 exactly (mantissa 1..255 "
                    "times a power of ten); it is refused, not rounded",
                    f.value);
      break;
    default:
      std::snprintf(buf, size, "%s", to_string(f.error));
      break;
  }
}

}  // namespace detail

double si_velocity_units_per_rev_s(std::uint32_t code, double increments_per_rev) noexcept {
  const auto prefix = static_cast<std::int8_t>((code >> 24) & 0xFFu);
  const std::uint32_t unit = (code >> 16) & 0xFFu, time = (code >> 8) & 0xFFu;
  if ((code & 0xFFu) != 0 || prefix < -9 || prefix > 9) return 0.0;
  double rev_per_unit = 0.0;  // of the numerator unit
  if (unit == 0xB4u) rev_per_unit = 1.0;
  else if (unit == 0xB5u && increments_per_rev > 0.0) rev_per_unit = 1.0 / increments_per_rev;
  double s_per_time = 0.0;
  if (time == 0x03u) s_per_time = 1.0;
  else if (time == 0x47u) s_per_time = 60.0;
  if (rev_per_unit == 0.0 || s_per_time == 0.0) return 0.0;
  // One 0x606C unit is 10^prefix * rev_per_unit revs per s_per_time seconds.
  return s_per_time / (std::pow(10.0, prefix) * rev_per_unit);
}

const char* format_note(const Cia402Note& n, char* buf, std::size_t size) noexcept {
  if (size == 0) return buf;
  const int k = std::snprintf(buf, size, "drive %d (node %u): ", n.drive + 1,
                              static_cast<unsigned>(n.node));
  if (k < 0 || static_cast<std::size_t>(k) >= size) return buf;
  char* p = buf + k;
  const std::size_t left = size - static_cast<std::size_t>(k);
  const ObjectText t = object_text(n.index);
  switch (n.kind) {
    case NoteKind::kAbsent:
      std::snprintf(p, left, "0x%04X absent (optional): %s", n.index, t.why);
      break;
    case NoteKind::kReadOnlyVerified:
      if (n.index == 0x60C2) {
        std::snprintf(p, left, "0x60C2 (%s) is read-only; it holds %.9g us, the SYNC period",
                      t.name, n.drive_value);
        break;
      }
      std::snprintf(p, left, "0x%04X:%02X (%s) is read-only; it holds %.9g, as required", n.index,
                    n.sub, t.name, as_value(n.index, n.sub, n.drive_value));
      break;
    case NoteKind::kMaxSpeedFromProfile:
      std::snprintf(p, left,
                    "0x6080 absent (optional): max speed set as 0x607F (max profile velocity) "
                    "= %.9g velocity units",
                    n.drive_value);
      break;
    case NoteKind::kScaleFromDrive:
      std::snprintf(p, left, "scale from the drive: 0x%04X %.9g %s (configuration said %.9g)",
                    n.index, n.drive_value, scale_unit(n.index), n.config_value);
      break;
    case NoteKind::kStatuswordEverySync:
      std::snprintf(p, left,
                    "0x%04X:02 (TPDO2 transmission type) refuses 255, event-driven (0x06090030): "
                    "the statusword goes every SYNC (type %.0f), %+.0f bits per cycle on the bus",
                    n.index, n.drive_value, n.config_value);
      break;
    case NoteKind::kFixedMapping:
      std::snprintf(p, left, "0x%04X (%s) is read-only: the drive's %.0f entries are followed",
                    n.index, t.name, n.drive_value);
      break;
    case NoteKind::kVelocityUnitUnused:
      std::snprintf(p, left,
                    "0x60A9 (SI unit velocity) = 0x%08X not decoded: unused, the velocity comes "
                    "from position (velocity_from_position)",
                    static_cast<unsigned>(n.drive_value));
      break;
    // Safety policies: their text is in fault_report.cpp.
    case NoteKind::kEmcyAtBringUp:
    case NoteKind::kFaultCleared:
    case NoteKind::kReactionAccepted:
      detail::format_safety_note(n, p, left);
      break;
  }
  return buf;
}

void Cia402Hal::add_note(int d, std::uint16_t index, std::uint8_t sub, NoteKind kind,
                         double drive_value, double config_value) {
  for (int i = 0; i < note_count_; ++i) {
    const Cia402Note& o = notes_[i];
    if (o.drive == d && o.index == index && o.sub == sub && o.kind == kind) return;  // said once
  }
  if (note_count_ >= kMaxNotes) {
    ++notes_dropped_;
    return;
  }
  notes_[note_count_++] = {d, cfg_.drive[d].node_id, index, sub, kind, drive_value, config_value};
}

Error Cia402Hal::refuse_absent(int d, std::uint16_t index, std::uint8_t sub) {
  fail(Error::kRequiredObjectAbsent, d);
  fault_.index = index;
  fault_.sub = sub;
  fault_.write = false;
  fault_.abort_code = sdo_.reply().value;  // the abort that said "absent"
  return Error::kRequiredObjectAbsent;
}

Error Cia402Hal::read_optional(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                               bool& present) {
  const Cia402Fault keep = fault_;
  const Error e = sdo_read(d, index, sub, value);
  present = e == Error::kNone;
  if (e == Error::kSdoAbort && absent_code(sdo_.reply().value)) {
    fault_ = keep;  // absence is an answer, not a failure: the caller decides
    return Error::kNone;
  }
  return e;
}

Error Cia402Hal::write_checked(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                               std::uint8_t size, bool optional, bool& present) {
  present = true;
  const Cia402Fault keep = fault_;
  const Error e = sdo_write(d, index, sub, value, size);
  if (e != Error::kSdoAbort) return e;
  const std::uint32_t code = sdo_.reply().value;
  if (code == abort_code::kReadOnly) {
    // Read-only where CiA 402 allows it (0x60C2 fixed by the drive's firmware): fine if it
    // already holds what we need, and never silently different.
    fault_ = keep;
    std::uint32_t held = 0;
    ASLPD_TRY(sdo_read(d, index, sub, held));
    const std::uint32_t mask = size >= 4 ? 0xFFFFFFFFu : (1u << (8u * size)) - 1u;
    if ((held & mask) != (value & mask)) {
      fail(Error::kReadOnlyMismatch, d);
      fault_.index = index;
      fault_.sub = sub;
      fault_.write = true;
      fault_.value = static_cast<double>(held & mask);
      fault_.limit = static_cast<double>(value & mask);
      return Error::kReadOnlyMismatch;
    }
    add_note(d, index, sub, NoteKind::kReadOnlyVerified, static_cast<double>(held & mask));
    return Error::kNone;
  }
  if (optional && absent_code(code)) {
    fault_ = keep;
    present = false;
    return Error::kNone;
  }
  return e;
}

Error Cia402Hal::set_interpolation_period(int d, std::uint32_t period_us) {
  std::uint8_t mant = 0;
  std::int8_t exp10 = 0;
  (void)detail::interpolation_period(period_us, mant, exp10);  // configure() refused the rest
  const Cia402Fault keep = fault_;
  std::uint8_t refused_sub = 1;
  Error e = sdo_write(d, 0x60C2, 1, mant, 1);
  if (e == Error::kNone) {
    refused_sub = 2;
    e = sdo_write(d, 0x60C2, 2, static_cast<std::uint8_t>(exp10), 1);
  }
  if (e != Error::kSdoAbort) return e;
  const std::uint32_t code = sdo_.reply().value;
  if (absent_code(code) && refused_sub == 1) {  // the object, not just its exponent
    fault_ = keep;
    add_note(d, 0x60C2, 0, NoteKind::kAbsent);
    return Error::kNone;
  }
  if (code != abort_code::kReadOnly) return e;
  // Read-only: 1 x 10^-3 s and 100 x 10^-5 s are the same period, so the period is compared,
  // not the bytes we would have written.
  fault_ = keep;
  std::uint32_t m = 0, x = 0;
  ASLPD_TRY(sdo_read(d, 0x60C2, 1, m));
  ASLPD_TRY(sdo_read(d, 0x60C2, 2, x));
  const double held_us =
      static_cast<double>(m & 0xFFu) * std::pow(10.0, static_cast<std::int8_t>(x & 0xFFu) + 6);
  if (!(std::fabs(held_us - period_us) <= 1e-9 * period_us)) {
    fail(Error::kReadOnlyMismatch, d);
    fault_.index = 0x60C2;
    fault_.sub = 0;
    fault_.write = true;
    fault_.value = held_us;
    fault_.limit = static_cast<double>(period_us);
    return Error::kReadOnlyMismatch;
  }
  add_note(d, 0x60C2, 0, NoteKind::kReadOnlyVerified, held_us);
  return Error::kNone;
}

Error Cia402Hal::derive_limits(int d, double period_s) {
  const DriveConfig& dc = cfg_.drive[d];
  const JointScale& s = dc.scale;
  const double pm = std::ceil(dc.max_torque_Nm / s.torque_lsb_Nm());
  if (pm > 32767.0) {
    fault_.value = pm;
    return Error::kConfigLimit;
  }
  max_torque_pm_[d] = static_cast<std::int16_t>(pm);
  max_step_rad_[d] = dc.max_position_step_rad > 0.0
                         ? dc.max_position_step_rad
                         : 1.5 * dc.max_velocity_rad_s * period_s + 2.0 * s.position_lsb_rad();
  return Error::kNone;
}

Error Cia402Hal::check_scale(int d) {
  DriveConfig& dc = cfg_.drive[d];
  DriveInfo& inf = info_[d];
  bool present = false;
  ASLPD_TRY(read_optional(d, 0x6076, 0, inf.rated_torque_mNm, present));
  if (!present) return refuse_absent(d, 0x6076, 0);
  ASLPD_TRY(read_optional(d, 0x608F, 1, inf.encoder_increments, present));
  if (!present) return refuse_absent(d, 0x608F, 1);
  ASLPD_TRY(read_optional(d, 0x608F, 2, inf.encoder_revs, present));
  if (!present) return refuse_absent(d, 0x608F, 2);
  ASLPD_TRY(read_optional(d, 0x6091, 1, inf.gear_motor_revs, present));
  if (present) ASLPD_TRY(read_optional(d, 0x6091, 2, inf.gear_shaft_revs, present));
  const bool gear_absent = !present;
  if (gear_absent) {
    inf.gear_motor_revs = 1;  // CiA 402: 0x6091 defaults to 1:1
    inf.gear_shaft_revs = 1;
  }
  // 0x60A9 SI unit velocity (optional): where present, the unit of 0x606C is checked like
  // the scale. Absent: velocity_units_per_rev_s is taken as configured, without a note (most
  // drives have no 0x60A9; a note on every one would say nothing).
  std::uint32_t vel_code = 0;
  bool vel_present = false;
  ASLPD_TRY(read_optional(d, 0x60A9, 0, vel_code, vel_present));
  struct Item {
    std::uint16_t index;
    double drive;
    double* config;
  };
  const auto ratio = [](std::uint32_t num, std::uint32_t den) {
    return den == 0 ? 0.0 : static_cast<double>(num) / static_cast<double>(den);
  };
  JointScale& s = dc.scale;
  const double increments = ratio(inf.encoder_increments, inf.encoder_revs);
  Item items[] = {
      {0x6076, static_cast<double>(inf.rated_torque_mNm), &s.rated_torque_mNm},
      {0x608F, increments, &s.increments_per_rev},
      {0x6091, ratio(inf.gear_motor_revs, inf.gear_shaft_revs), &s.gear_ratio},
      {0x60A9, 0.0, &s.velocity_units_per_rev_s},
  };
  int item_count = 3;
  if (vel_present) {
    items[3].drive = si_velocity_units_per_rev_s(vel_code, increments);
    if (items[3].drive > 0.0) {
      item_count = 4;
    } else if (dc.velocity_from_position) {
      add_note(d, 0x60A9, 0, NoteKind::kVelocityUnitUnused, static_cast<double>(vel_code));
    } else {
      fail(Error::kVelocityUnit, d);
      fault_.index = 0x60A9;
      fault_.abort_code = vel_code;
      return Error::kVelocityUnit;
    }
  }
  // Every item is checked before any is taken over: a refusal leaves the configuration as given.
  for (int i = 0; i < item_count; ++i) {
    const Item& it = items[i];
    const bool unusable = !(it.drive > 0.0);  // zero rated torque or a zero denominator
    if (unusable || (!dc.scale_from_drive && differs(it.drive, *it.config))) {
      fail(Error::kScaleMismatch, d);
      fault_.index = it.index;
      fault_.sub = 0;
      fault_.value = it.drive;
      fault_.limit = *it.config;
      fault_.abort_code = it.index == 0x6091 && gear_absent ? abort_code::kNoObject
                          : it.index == 0x60A9                ? vel_code
                                                              : 0;
      return Error::kScaleMismatch;
    }
  }
  if (gear_absent) add_note(d, 0x6091, 0, NoteKind::kAbsent);
  if (dc.scale_from_drive) {
    for (int i = 0; i < item_count; ++i) {
      const Item& it = items[i];
      add_note(d, it.index, 0, NoteKind::kScaleFromDrive, it.drive, *it.config);
      *it.config = it.drive;
    }
  }
  return Error::kNone;
}

Error Cia402Hal::probe_pdos(int d) {
  rpdo_present_[d] = 0;
  tpdo_present_[d] = 0;
  for (int k = 0; k < 4; ++k) {
    for (const std::uint16_t base : {std::uint16_t{0x1400}, std::uint16_t{0x1800}}) {
      const auto comm = static_cast<std::uint16_t>(base + k);
      std::uint32_t cob_id = 0;
      bool present = false;
      ASLPD_TRY(read_optional(d, comm, 1, cob_id, present));
      const bool required = base == 0x1400 ? k == 0 : k <= 1;  // RPDO1, TPDO1, TPDO2
      if (present) {
        (base == 0x1400 ? rpdo_present_[d] : tpdo_present_[d]) |= static_cast<std::uint8_t>(1u << k);
      } else if (required) {
        return refuse_absent(d, comm, 1);
      } else {
        add_note(d, comm, 0, NoteKind::kAbsent);
      }
    }
  }
  return Error::kNone;
}

Error Cia402Hal::check_drive(int d) {
  DriveInfo& inf = info_[d];
  ASLPD_TRY(sdo_read(d, 0x1000, 0, inf.device_type));
  if ((inf.device_type & 0xFFFFu) != 402u) {
    fail(Error::kNotCia402, d);
    fault_.value = inf.device_type;
    return Error::kNotCia402;
  }
  ASLPD_TRY(sdo_read(d, 0x6502, 0, inf.supported_modes));
  if ((inf.supported_modes & kSupportsCstBit) == 0) {
    fail(Error::kCstNotSupported, d);
    fault_.value = inf.supported_modes;
    return Error::kCstNotSupported;
  }
  ASLPD_TRY(check_scale(d));
  ASLPD_TRY(probe_pdos(d));
  // The torque limit, the LSB and the plausibility bound follow the confirmed scale (with
  // scale_from_drive: the drive's), before 0x6072, the preload or any RPDO is sent.
  if (const Error e = derive_limits(d, period_s_); e != Error::kNone) {
    const double pm = fault_.value;
    fail(e, d);
    fault_.value = pm;
    return e;
  }
  return Error::kNone;
}


}  // namespace aslpd::cia402
