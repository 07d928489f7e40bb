#include "aslpd/sim/virtual_drives.hpp"

#include <cmath>
#include <cstring>
#include <numbers>

namespace aslpd::sim {

namespace {

enum Access : std::uint8_t { kRO = 0, kRW = 1 };

// CiA 301 / CiA 402 numbers, written out here on purpose (no code shared with the master).
constexpr std::uint32_t kAbortBadCommand = 0x05040001u;
constexpr std::uint32_t kAbortUnsupported = 0x06010000u;
constexpr std::uint32_t kAbortReadOnly = 0x06010002u;
constexpr std::uint32_t kAbortNoObject = 0x06020000u;
constexpr std::uint32_t kAbortNotMappable = 0x06040041u;
constexpr std::uint32_t kAbortMapTooLong = 0x06040042u;
constexpr std::uint32_t kAbortLength = 0x06070010u;
constexpr std::uint32_t kAbortNoSub = 0x06090011u;
constexpr std::uint32_t kAbortRange = 0x06090030u;
constexpr std::uint32_t kMaxCyclePeriodUs = 100000;  // 0x1006 upper bound (one RK4 step per SYNC)

// CiA 301 (7.3.5) restricted CAN-IDs: not for SYNC, TIME, EMCY, PDO or SDO.
constexpr bool restricted_can_id(std::uint32_t id) {
  return id <= 0x7Fu || (id >= 0x101u && id <= 0x180u) || (id >= 0x581u && id <= 0x5FFu) ||
         (id >= 0x601u && id <= 0x67Fu) || (id >= 0x6E0u && id <= 0x6FFu) || id >= 0x701u;
}

constexpr int kMaxEntries = 160;  // 10 + 4 x 26 communication + 36 application objects (at most)
constexpr int kPdos = 4;

struct Entry {
  std::uint16_t index;
  std::uint8_t sub;
  std::uint8_t size;   // bytes
  std::uint8_t access;
  bool mappable;
  std::uint32_t value;
};

std::int64_t ms_ns(std::uint32_t ms) { return static_cast<std::int64_t>(ms) * 1'000'000; }

}  // namespace

struct VirtualDrives::Node {
  VirtualDriveParams p{};
  Entry od[kMaxEntries]{};
  int entries = 0;
  std::uint8_t nmt = 0x00;
  DriveState state = DriveState::kNotReady;
  std::uint16_t last_cw = 0;
  bool rpdo_pending[kPdos]{};
  std::uint8_t rpdo_data[kPdos][8]{};
  std::uint8_t tpdo_last[kPdos][8]{};
  bool tpdo_sent[kPdos]{};
  std::uint32_t tpdo_sync_count[kPdos]{};
  std::int16_t active_torque_pm = 0;
  std::int16_t enable_torque_pm = 0;  // 0x6071 in force at the last entry to operation enabled
  std::uint32_t enables = 0;
  std::uint32_t brake_drops = 0;  // moments the arm had neither power stage nor brake
  bool dropping = false;
  // The drive's own brake latch: set when the power stage goes off (and at power-on), so a
  // master-owned brake is applied whatever 0x60FE:1 says until the master writes 0x60FE:1
  // by SDO or the power stage comes on again (a real drive never leaves a disabled axis
  // unbraked; stale cyclic RPDO data of a master that missed the fault do not release it).
  bool brake_forced = true;
  bool brake_was_applied = true;
  std::int64_t brake_applied_ns = 0;
  bool limit_active = false;        // statusword bit 11: the applied torque was clipped
  bool boot_fault_pending = false;  // faulted-at-boot: fault after the next boot-up
  bool boot_fault_cleared = false;  // faulted-at-boot: a fault reset cleared it for good
  std::int64_t next_heartbeat_ns = 0;
  std::int64_t last_master_hb_ns = 0;   // 0: consumer not started
  bool hb_expired = false;
  std::int64_t last_rpdo_ns = 0;        // 0: RPDO monitor not started
  bool rpdo_expired = false;
  bool silent_tpdo = false;
  bool silent_heartbeat = false;
  std::uint16_t last_emcy = 0;
  float q0 = 0.0f, qdot0 = 0.0f;
  // Held SDO replies, oldest first: kSlowSdo holds one (the master has one in flight), the
  // slow-sdo personality up to kHeldSdo (every reply late, even a master's retry's).
  static constexpr int kHeldSdo = 4;
  int sdo_held = 0;
  CanFrame sdo_reply[kHeldSdo]{};
  std::int64_t sdo_due_ns[kHeldSdo]{};
  bool booting = false;             // slow-boot: reset done, boot-up not yet sent
  std::int64_t boot_due_ns = 0;
  std::int32_t position_jump = 0;   // kAbsurdTpdo: added to the next TPDO's 0x6064

  Entry* find(std::uint16_t index, std::uint8_t sub) {
    for (int e = 0; e < entries; ++e) {
      if (od[e].index == index && od[e].sub == sub) return &od[e];
    }
    return nullptr;
  }
  bool has_index(std::uint16_t index) const {
    for (int e = 0; e < entries; ++e) {
      if (od[e].index == index) return true;
    }
    return false;
  }
  std::uint32_t get(std::uint16_t index, std::uint8_t sub) {
    const Entry* e = find(index, sub);
    return e != nullptr ? e->value : 0;
  }
  void set(std::uint16_t index, std::uint8_t sub, std::uint32_t v) {
    if (Entry* e = find(index, sub)) e->value = v;
  }
  void add(std::uint16_t index, std::uint8_t sub, std::uint8_t size, std::uint8_t access,
           bool mappable, std::uint32_t value) {
    if (Entry* e = find(index, sub)) {  // re-initialisation: keep the slot, reset the value
      e->value = value;
      return;
    }
    if (entries < kMaxEntries) od[entries++] = Entry{index, sub, size, access, mappable, value};
  }
  bool is(Personality q) const { return p.personality == q; }
  bool fixed_mapping() const { return is(Personality::kFixedMapping) || is(Personality::kFixedMappingShort); }
  // minimal-pdos: RPDO1, TPDO1 and TPDO2 only.
  bool has_rpdo(int k) const { return !is(Personality::kMinimalPdos) || k == 0; }
  bool has_tpdo(int k) const { return !is(Personality::kMinimalPdos) || k <= 1; }
  // Communication objects (0x1000-0x1FFF) to their defaults: reset communication.
  void comm_defaults() {
    const std::uint32_t n = p.node_id;
    add(0x1000, 0, 4, kRO, false, 0x00020192u);  // CiA 402, servo drive
    add(0x1001, 0, 1, kRO, true, 0);
    add(0x1005, 0, 4, kRW, false, 0x80);
    if (!is(Personality::kRoInterpolation)) add(0x1006, 0, 4, kRW, false, 0);
    add(0x1007, 0, 4, kRW, false, 0);  // synchronous window length (us), 0 = off
    add(0x1016, 0, 1, kRO, false, 1);
    add(0x1016, 1, 4, kRW, false, 0);
    add(0x1017, 0, 2, kRW, false, 0);
    add(0x1018, 0, 1, kRO, false, 1);
    add(0x1018, 1, 4, kRO, false, 0x00000A51u);  // vendor id (virtual)
    // cyclic-status-only: no event-driven TPDO, so the TPDOs ship synchronous (every SYNC).
    const std::uint32_t tpdo_type = is(Personality::kCyclicStatusOnly) ? 1u : 255u;
    for (std::uint16_t k = 0; k < kPdos; ++k) {
      // Defaults as many drives ship: RPDO1 = controlword, TPDO1 = statusword (event).
      if (has_rpdo(k)) {
        add(static_cast<std::uint16_t>(0x1400 + k), 0, 1, kRO, false, 5);
        add(static_cast<std::uint16_t>(0x1400 + k), 1, 4, kRW, false,
            (k == 0 ? 0u : 0x80000000u) | (0x200u + 0x100u * k + n));
        add(static_cast<std::uint16_t>(0x1400 + k), 2, 1, kRW, false, 255);
        add(static_cast<std::uint16_t>(0x1400 + k), 5, 2, kRW, false, 0);
        add(static_cast<std::uint16_t>(0x1600 + k), 0, 1, kRW, false, k == 0 ? 1u : 0u);
        for (std::uint8_t s = 1; s <= 8; ++s) {
          add(static_cast<std::uint16_t>(0x1600 + k), s, 4, kRW, false, (k == 0 && s == 1) ? 0x60400010u : 0u);
        }
      }
      if (has_tpdo(k)) {
        add(static_cast<std::uint16_t>(0x1800 + k), 0, 1, kRO, false, 5);
        add(static_cast<std::uint16_t>(0x1800 + k), 1, 4, kRW, false,
            (k == 0 ? 0u : 0x80000000u) | (0x180u + 0x100u * k + n));
        add(static_cast<std::uint16_t>(0x1800 + k), 2, 1, kRW, false, tpdo_type);
        add(static_cast<std::uint16_t>(0x1800 + k), 5, 2, kRW, false, 0);
        add(static_cast<std::uint16_t>(0x1A00 + k), 0, 1, kRW, false, k == 0 ? 1u : 0u);
        for (std::uint8_t s = 1; s <= 8; ++s) {
          add(static_cast<std::uint16_t>(0x1A00 + k), s, 4, kRW, false, (k == 0 && s == 1) ? 0x60410010u : 0u);
        }
      }
    }
    if (fixed_mapping()) {
      // Static mapping, another order than ours: RPDO1 torque then controlword, TPDO1
      // velocity then position (fixed-mapping-short: position only), TPDO2 statusword.
      const bool shrt = is(Personality::kFixedMappingShort);
      const std::uint32_t rpdo1[8] = {0x60710010u, 0x60400010u};
      const std::uint32_t tpdo1_long[8] = {0x606C0020u, 0x60640020u};
      const std::uint32_t tpdo1_short[8] = {0x60640020u};
      const std::uint32_t tpdo2[8] = {0x60410010u};
      fix_map(0x1600, 2, rpdo1);
      fix_map(0x1A00, shrt ? 1u : 2u, shrt ? tpdo1_short : tpdo1_long);
      fix_map(0x1A01, 1, tpdo2);
    }
  }
  // A read-only mapping object holding `count` entries (the rest zero).
  void fix_map(std::uint16_t index, std::uint32_t count, const std::uint32_t (&e)[8]) {
    for (std::uint8_t s = 0; s <= 8; ++s) {
      if (Entry* x = find(index, s)) {
        x->access = kRO;
        x->value = s == 0 ? count : e[s - 1];
      }
    }
  }
  void app_defaults() {
    const bool no_speed_limit = is(Personality::kNoSpeedLimit);
    if (!no_speed_limit) add(0x6007, 0, 2, kRW, false, 1);
    add(0x603F, 0, 2, kRO, true, 0);
    add(0x6040, 0, 2, kRW, true, 0);
    add(0x6041, 0, 2, kRO, true, 0);
    // Fault-reaction option codes. fixed-reactions: 0x605A and 0x605E read-only at 0
    // (coast: "disable drive function, motor free to rotate").
    const bool fixed_reactions = is(Personality::kFixedReactions);
    add(0x605A, 0, 2, fixed_reactions ? kRO : kRW, false, fixed_reactions ? 0u : 2u);
    add(0x605B, 0, 2, kRW, false, 0);
    add(0x605C, 0, 2, kRW, false, 1);
    add(0x605E, 0, 2, fixed_reactions ? kRO : kRW, false, fixed_reactions ? 0u : 2u);
    add(0x6060, 0, 1, kRW, true, 0);
    add(0x6061, 0, 1, kRO, true, 0);
    add(0x6064, 0, 4, kRO, true, 0);
    add(0x606C, 0, 4, kRO, !is(Personality::kFixedMappingShort), 0);
    add(0x6071, 0, 2, kRW, true, 0);
    add(0x6072, 0, 2, kRW, true, 1000);
    add(0x6076, 0, 4, kRO, false, p.rated_torque_mNm);
    add(0x6077, 0, 2, kRO, true, 0);
    if (!no_speed_limit) add(0x6080, 0, 4, kRW, false, 3000);
    // no-speed-limit: 0x607F max profile velocity in 0x606C units, 50 motor rev/s (the
    // 3000 rpm of 0x6080 above).
    if (no_speed_limit) {
      const double v = 50.0 * p.velocity_units_per_rev_s;
      add(0x607F, 0, 4, kRW, false, v >= 4294967295.0 ? 0xFFFFFFFFu : static_cast<std::uint32_t>(std::llround(v)));
    }
    add(0x608F, 0, 1, kRO, false, 2);
    add(0x608F, 1, 4, kRO, false, p.encoder_increments);
    add(0x608F, 2, 4, kRO, false, p.encoder_revs);
    add(0x6091, 0, 1, kRO, false, 2);
    add(0x6091, 1, 4, kRO, false, p.gear_motor_revs);
    add(0x6091, 2, 4, kRO, false, p.gear_shaft_revs);
    const std::uint8_t ip_access = is(Personality::kRoInterpolation) ? kRO : kRW;
    add(0x60C2, 0, 1, kRO, false, 2);
    add(0x60C2, 1, 1, ip_access, false, 1);     // 1 x 10^-3 s
    add(0x60C2, 2, 1, ip_access, false, 0xFD);
    // rpm-velocity: SI unit velocity, rpm. The code: Nanotec's object dictionary documents
    // 60A9h "Preset value 00B44700h" with bits 24-31 exponent, 16-23 unit, 8-15 time unit
    // (PD6-C CANopen online manual, object 60A9h), and Synapticon's SOMANET docs give
    // "1 RPM (value 0x00B44700)" for 0x60A9. Increments/s would be 0x00B50300 (0xB5 inc,
    // 0x03 s), from the same notation tables (not read in a normative copy of DR 303-2).
    if (is(Personality::kRpmVelocity)) add(0x60A9, 0, 4, kRO, false, kSiUnitVelocityRpm);
    add(0x6502, 0, 4, kRO, false, 0x00000380u);  // CSP, CSV, CST (bits 7, 8, 9)
    // Digital outputs: bit 0 "set brake"; the mask (sub 2) hands the bit to the master.
    add(0x60FE, 0, 1, kRO, false, 2);
    add(0x60FE, 1, 4, kRW, true, 0);
    add(0x60FE, 2, 4, kRW, false, 0);
    // Simulation only: the initial state of the next iteration (REAL32) and the reset.
    add(0x2F00, 0, 1, kRO, false, 3);
    add(0x2F00, 1, 4, kRW, false, 0);
    add(0x2F00, 2, 4, kRW, false, 0);
    add(0x2F00, 3, 1, kRW, false, 0);
    // Simulation only: the torque (per mille) in force when the node last entered operation
    // enabled, for the tests of the master's preload.
    add(0x2F01, 0, 2, kRO, false, 0);
  }
  double gear() const { return static_cast<double>(p.gear_motor_revs) / static_cast<double>(p.gear_shaft_revs); }
  double torque_lsb_Nm() const { return static_cast<double>(p.rated_torque_mNm) * 1e-6 * gear(); }
  double position_lsb_rad() const {
    return 2.0 * std::numbers::pi /
           (static_cast<double>(p.encoder_increments) / static_cast<double>(p.encoder_revs) * gear());
  }
  double velocity_lsb_rad_s() const { return 2.0 * std::numbers::pi / (p.velocity_units_per_rev_s * gear()); }
  // An absent PDO (minimal-pdos) is never valid.
  bool pdo_valid(std::uint16_t comm) {
    const Entry* e = find(comm, 1);
    return e != nullptr && (e->value & 0x80000000u) == 0;
  }
  // 0x6007 abort connection option code; without the object the fixed default: fault (1).
  std::int16_t abort_option() {
    const Entry* e = find(0x6007, 0);
    return e != nullptr ? static_cast<std::int16_t>(e->value) : std::int16_t{1};
  }
  // The SYNC period the drive expects: 0x1006 (us), or without it (ro-interpolation) the
  // interpolation time period 0x60C2 (mantissa x 10^exponent s).
  std::uint32_t cycle_period_us() {
    if (const Entry* e = find(0x1006, 0)) return e->value;
    double us = static_cast<double>(get(0x60C2, 1));
    int exp = static_cast<std::int8_t>(static_cast<std::uint8_t>(get(0x60C2, 2))) + 6;
    for (; exp > 0; --exp) us *= 10.0;
    for (; exp < 0; ++exp) us /= 10.0;
    return us > static_cast<double>(kMaxCyclePeriodUs) ? 0u : static_cast<std::uint32_t>(std::llround(us));
  }
  bool master_brake() { return (get(0x60FE, 2) & 1u) != 0; }
  // Applied: the master's output bit when it owns the brake, else the drive's own logic
  // (applied whenever the power stage is not in operation enabled).
  // Whatever the owner, the drive's own latch (power stage went off) applies it too.
  bool brake_applied() {
    return master_brake() ? brake_forced || (get(0x60FE, 1) & 1u) != 0 : state != DriveState::kOperationEnabled;
  }
  // The torque (per mille of 0x6076) the power stage applies from 0x6071, and whether it was
  // clipped (statusword bit 11): by 0x6072, or by current-limit's internal limit below it.
  // torque-ignored applies none (a drive in the wrong internal mode).
  std::int16_t applied_torque_pm(bool& clipped) {
    clipped = false;
    if (is(Personality::kTorqueIgnored)) return 0;
    auto pm = static_cast<std::int32_t>(static_cast<std::int16_t>(get(0x6071, 0)));
    auto max = static_cast<std::int32_t>(get(0x6072, 0));
    if (is(Personality::kCurrentLimit) && max > kCurrentLimitPermille) max = kCurrentLimitPermille;
    if (pm > max || pm < -max) {
      clipped = true;
      pm = pm > max ? max : -max;
    }
    return static_cast<std::int16_t>(pm);
  }
  std::uint16_t statusword() {
    switch (state) {
      case DriveState::kNotReady: return 0x0000;
      case DriveState::kSwitchOnDisabled: return 0x0240;
      case DriveState::kReady: return 0x0231;
      case DriveState::kSwitchedOn: return 0x0233;
      case DriveState::kOperationEnabled: {
        // Bit 12 in CST: "drive follows the command value" (target torque used); bit 11
        // internal limit active.
        const bool follows = get(0x6061, 0) == 10 && !is(Personality::kTorqueIgnored);
        return static_cast<std::uint16_t>(0x0237u | (follows ? 0x1000u : 0u) | (limit_active ? 0x0800u : 0u));
      }
      case DriveState::kQuickStopActive: return 0x0217;
      case DriveState::kFault: return 0x0208;
    }
    return 0;
  }
};

const char* to_string(DriveState s) {
  switch (s) {
    case DriveState::kNotReady: return "not ready to switch on";
    case DriveState::kSwitchOnDisabled: return "switch on disabled";
    case DriveState::kReady: return "ready to switch on";
    case DriveState::kSwitchedOn: return "switched on";
    case DriveState::kOperationEnabled: return "operation enabled";
    case DriveState::kQuickStopActive: return "quick stop active";
    case DriveState::kFault: return "fault";
  }
  return "?";
}

const char* to_string(Personality p) {
  switch (p) {
    case Personality::kStandard: return "standard";
    case Personality::kMinimalPdos: return "minimal-pdos";
    case Personality::kRoInterpolation: return "ro-interpolation";
    case Personality::kNoSpeedLimit: return "no-speed-limit";
    case Personality::kFixedMapping: return "fixed-mapping";
    case Personality::kFixedMappingShort: return "fixed-mapping-short";
    case Personality::kRpmVelocity: return "rpm-velocity";
    case Personality::kCyclicStatusOnly: return "cyclic-status-only";
    case Personality::kScaleMismatch: return "scale-mismatch";
    case Personality::kSlowBoot: return "slow-boot";
    case Personality::kSlowSdo: return "slow-sdo";
    case Personality::kTorqueIgnored: return "torque-ignored";
    case Personality::kCurrentLimit: return "current-limit";
    case Personality::kFaultedAtBoot: return "faulted-at-boot";
    case Personality::kFixedReactions: return "fixed-reactions";
  }
  return "?";
}

bool personality_from_string(const char* name, Personality& p) {
  if (name == nullptr) return false;
  for (Personality q : kPersonalities) {
    if (std::strcmp(name, to_string(q)) == 0) {
      p = q;
      return true;
    }
  }
  return false;
}

VirtualDrives::VirtualDrives(const VirtualDrivesConfig& cfg) : cfg_(cfg) {
  if (cfg_.count < 1) cfg_.count = 1;
  if (cfg_.count > kMaxVirtualDrives) cfg_.count = kMaxVirtualDrives;
  SerialArmParams p{};
  p.disturbance_scale = cfg.disturbance;
  plant_ = std::make_unique<SerialArmPlant>(p, cfg.substeps < 1 ? 1 : cfg.substeps);
  nodes_ = std::make_unique<Node[]>(static_cast<std::size_t>(cfg_.count));
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    n.p = cfg_.drive[i];
    // The drive's own values where the personality says they differ from the params.
    if (n.is(Personality::kScaleMismatch)) n.p.rated_torque_mNm /= 20u;
    if (n.is(Personality::kRpmVelocity)) n.p.velocity_units_per_rev_s = 60.0;
    nodes_[static_cast<std::size_t>(i)].comm_defaults();
    nodes_[static_cast<std::size_t>(i)].app_defaults();
  }
}

VirtualDrives::~VirtualDrives() = default;

std::int16_t VirtualDrives::enable_torque_pm(int i) const {
  return nodes_[static_cast<std::size_t>(i)].enable_torque_pm;
}
bool VirtualDrives::brake_applied(int i) const { return nodes_[static_cast<std::size_t>(i)].brake_applied(); }
std::uint32_t VirtualDrives::brake_drops(int i) const {
  return nodes_[static_cast<std::size_t>(i)].brake_drops;
}
std::int64_t VirtualDrives::brake_applied_ns(int i) const {
  return nodes_[static_cast<std::size_t>(i)].brake_applied_ns;
}
std::uint32_t VirtualDrives::enables(int i) const {
  return nodes_[static_cast<std::size_t>(i)].enables;
}

DriveState VirtualDrives::state(int i) const { return nodes_[static_cast<std::size_t>(i)].state; }
std::uint8_t VirtualDrives::nmt_state(int i) const { return nodes_[static_cast<std::size_t>(i)].nmt; }
std::uint16_t VirtualDrives::last_emcy(int i) const { return nodes_[static_cast<std::size_t>(i)].last_emcy; }

void VirtualDrives::plant_state(double* q, double* v) const {
  plant_->state(std::span<double>(q, 2), std::span<double>(v, 2));
}

void VirtualDrives::emit(const CanFrame& f) {
  if (out_ != nullptr && out_n_ < kMaxOut) out_[out_n_++] = f;
}

namespace {
CanFrame frame(std::uint32_t id, std::uint8_t len) {
  CanFrame f{};
  f.id = id;
  f.len = len;
  return f;
}
}  // namespace

void VirtualDrives::emcy(int i, std::uint16_t code) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.last_emcy = code;
  const std::uint8_t reg = (code & 0xF000u) == 0x8000u ? 0x11 : (code & 0xF000u) == 0x2000u ? 0x03 : 0x01;
  n.set(0x1001, 0, reg);
  n.set(0x603F, 0, code);
  if (n.nmt != 0x05 && n.nmt != 0x7F) return;  // EMCY only in pre-operational / operational
  CanFrame f = frame(0x080u + n.p.node_id, 8);
  f.data[0] = static_cast<std::uint8_t>(code & 0xFFu);
  f.data[1] = static_cast<std::uint8_t>(code >> 8);
  f.data[2] = reg;
  emit(f);
  ++counters_.emcys_sent;
}

void VirtualDrives::emit_events(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  if (n.nmt != 0x05 || n.silent_tpdo) return;
  for (int k = 0; k < kPdos; ++k) {
    const auto comm = static_cast<std::uint16_t>(0x1800 + k);
    const auto map = static_cast<std::uint16_t>(0x1A00 + k);
    if (!n.pdo_valid(comm)) continue;
    const std::uint32_t type = n.get(comm, 2);
    if (type != 254 && type != 255) continue;
    std::uint8_t buf[8]{};
    int bytes = 0;
    const std::uint32_t count = n.get(map, 0);
    for (std::uint8_t s = 1; s <= count && s <= 8; ++s) {
      const std::uint32_t e = n.get(map, s);
      const Entry* obj = n.find(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFu));
      const int len = static_cast<int>((e & 0xFFu) / 8u);
      const std::uint32_t v = obj != nullptr ? obj->value : 0;
      for (int b = 0; b < len && bytes < 8; ++b) buf[bytes++] = static_cast<std::uint8_t>((v >> (8 * b)) & 0xFFu);
    }
    if (n.tpdo_sent[k] && std::memcmp(buf, n.tpdo_last[k], 8) == 0) continue;
    std::memcpy(n.tpdo_last[k], buf, 8);
    n.tpdo_sent[k] = true;
    CanFrame f = frame(n.get(comm, 1) & 0x7FFu, static_cast<std::uint8_t>(bytes));
    std::memcpy(f.data.data(), buf, 8);
    emit(f);
    ++counters_.tpdos_sent;
  }
}

void VirtualDrives::set_state(int i, DriveState s) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool entering = s == DriveState::kOperationEnabled && n.state != s;
  const auto powered = [](DriveState x) {
    return x == DriveState::kOperationEnabled || x == DriveState::kQuickStopActive;
  };
  if (powered(n.state) && !powered(s)) n.brake_forced = true;  // power stage off: brake on
  if (entering) n.brake_forced = false;
  n.state = s;
  if (s != DriveState::kOperationEnabled) {
    n.active_torque_pm = 0;
    n.limit_active = false;
  }
  if (entering) {
    // The power stage comes on with the target torque in force now (limited by 0x6072):
    // what a vertical arm gets in the first instant. Recorded for the tests (and 0x2F01).
    n.active_torque_pm = n.applied_torque_pm(n.limit_active);
    n.enable_torque_pm = n.active_torque_pm;
    ++n.enables;
    n.set(0x2F01, 0, static_cast<std::uint16_t>(n.enable_torque_pm));
  }
  n.set(0x6041, 0, n.statusword());
  check_brake(i);
  update_hold();
  emit_events(i);
}

// An open master-controlled brake on a node whose power stage is not on: the arm would
// fall (the simulation still holds it, but counts the moment for the tests).
void VirtualDrives::check_brake(int i) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool drop = n.master_brake() && !n.brake_applied() && n.state != DriveState::kOperationEnabled;
  if (drop && !n.dropping) ++n.brake_drops;
  n.dropping = drop;
  const bool applied = n.brake_applied();
  if (applied && !n.brake_was_applied) n.brake_applied_ns = now_ns_;
  n.brake_was_applied = applied;
}

void VirtualDrives::update_hold() {
  bool run = true;
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    run = run && n.state == DriveState::kOperationEnabled &&
          nodes_[static_cast<std::size_t>(i)].get(0x6061, 0) == 10 && !n.brake_applied();
  }
  if (!run && !held_) {
    // Modelled brakes: the arm stops where it is.
    double q[2], v[2];
    plant_->state(std::span<double>(q, 2), std::span<double>(v, 2));
    v[0] = v[1] = 0.0;
    plant_->reset(std::span<const double>(q, 2), std::span<const double>(v, 2), plant_->time_s());
  }
  held_ = !run;
}

void VirtualDrives::enter_fault(int i, std::uint16_t code) {
  emcy(i, code);
  set_state(i, DriveState::kFault);
}

void VirtualDrives::abort_connection(int i, std::uint16_t code) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const std::int16_t option = n.abort_option();
  if (option == 1) {
    enter_fault(i, code);
    return;
  }
  emcy(i, code);
  if (n.state == DriveState::kNotReady || n.state == DriveState::kSwitchOnDisabled ||
      n.state == DriveState::kFault) {
    return;
  }
  if (option == 2) set_state(i, DriveState::kSwitchOnDisabled);
  if (option == 3) controlword(i, 0x0002);
}

void VirtualDrives::controlword(int i, std::uint16_t cw) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool reset_edge = (cw & 0x80u) != 0 && (n.last_cw & 0x80u) == 0;
  n.last_cw = cw;
  n.set(0x6040, 0, cw);
  const DriveState s = n.state;
  if (s == DriveState::kFault) {
    if (reset_edge) {
      n.set(0x603F, 0, 0);
      n.set(0x1001, 0, 0);
      if (n.is(Personality::kFaultedAtBoot)) {
        // The boot fault is gone for good; "error reset / no error" EMCY (code 0x0000).
        n.boot_fault_cleared = true;
        n.last_emcy = 0;
        if (n.nmt == 0x05 || n.nmt == 0x7F) {
          emit(frame(0x080u + n.p.node_id, 8));
          ++counters_.emcys_sent;
        }
      }
      set_state(i, DriveState::kSwitchOnDisabled);
    }
    return;
  }
  if ((cw & 0x80u) != 0) return;  // fault reset bit set outside fault: no transition
  const bool disable_voltage = (cw & 0x02u) == 0;
  const bool quick_stop = !disable_voltage && (cw & 0x04u) == 0;
  const bool shutdown = (cw & 0x07u) == 0x06u;
  const bool switch_on = (cw & 0x0Fu) == 0x07u;
  const bool enable = (cw & 0x0Fu) == 0x0Fu;
  switch (s) {
    case DriveState::kSwitchOnDisabled:
      if (shutdown) set_state(i, DriveState::kReady);
      break;
    case DriveState::kReady:
      if (disable_voltage || quick_stop) set_state(i, DriveState::kSwitchOnDisabled);
      else if (switch_on) set_state(i, DriveState::kSwitchedOn);
      else if (enable) set_state(i, DriveState::kOperationEnabled);
      break;
    case DriveState::kSwitchedOn:
      if (disable_voltage || quick_stop) set_state(i, DriveState::kSwitchOnDisabled);
      else if (shutdown) set_state(i, DriveState::kReady);
      else if (enable) set_state(i, DriveState::kOperationEnabled);
      break;
    case DriveState::kOperationEnabled:
      if (disable_voltage) set_state(i, DriveState::kSwitchOnDisabled);
      else if (quick_stop) {
        // The stop itself is instantaneous here (the held arm); the option decides where
        // the drive ends: 0..4 switch on disabled, 5..8 stay in quick stop active.
        const auto option = static_cast<std::int16_t>(n.get(0x605A, 0));
        set_state(i, option >= 5 && option <= 8 ? DriveState::kQuickStopActive
                                                : DriveState::kSwitchOnDisabled);
      } else if (shutdown) set_state(i, DriveState::kReady);
      else if (switch_on) set_state(i, DriveState::kSwitchedOn);
      break;
    case DriveState::kQuickStopActive:
      if (disable_voltage) set_state(i, DriveState::kSwitchOnDisabled);
      else if (enable) set_state(i, DriveState::kOperationEnabled);
      break;
    default:
      break;
  }
}

void VirtualDrives::reset_plant() {
  double q[2]{}, v[2]{};
  for (int i = 0; i < cfg_.count; ++i) {
    q[i] = static_cast<double>(nodes_[static_cast<std::size_t>(i)].q0);
    v[i] = static_cast<double>(nodes_[static_cast<std::size_t>(i)].qdot0);
  }
  plant_->reset(std::span<const double>(q, 2), std::span<const double>(v, 2), 0.0);
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    // The drive holds no torque from the last iteration (the in-process hold torque is
    // zero too); otherwise 0x6071 would keep the last RPDO's value and act at SYNC 0.
    n.active_torque_pm = 0;
    n.set(0x6071, 0, 0);
    for (int k = 0; k < kPdos; ++k) n.rpdo_pending[k] = false;
  }
  sample_only_ = true;
  held_ = true;
  update_hold();
  ++counters_.resets;
}

void VirtualDrives::boot_node(int i, bool whole_node, std::int64_t now_ns) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.comm_defaults();
  if (whole_node) {
    n.app_defaults();
    n.state = DriveState::kNotReady;
    n.limit_active = false;
    // Power-on: the drive's own brake logic holds the (unpowered) axis.
    n.brake_forced = true;
    n.brake_was_applied = true;
    n.brake_applied_ns = now_ns;
    // faulted-at-boot: the over-current fault is there at every power-on / reset node
    // until a fault reset has cleared it.
    n.boot_fault_pending = n.is(Personality::kFaultedAtBoot) && !n.boot_fault_cleared;
  }
  for (int k = 0; k < kPdos; ++k) {
    n.rpdo_pending[k] = false;
    n.tpdo_sent[k] = false;
    n.tpdo_sync_count[k] = 0;
  }
  n.last_master_hb_ns = 0;
  n.hb_expired = false;
  n.last_rpdo_ns = 0;
  n.rpdo_expired = false;
  if (n.is(Personality::kSlowBoot)) {
    // Silent (NMT state initialising) until poll() sends the boot-up kSlowBootNs later. A
    // power stage that was on reacts to the lost communication now (no EMCY: not allowed
    // while initialising).
    n.nmt = 0x00;
    if (n.state == DriveState::kOperationEnabled || n.state == DriveState::kQuickStopActive) {
      abort_connection(i, 0x8130);
    }
    n.booting = true;
    n.boot_due_ns = now_ns + kSlowBootNs;
    return;
  }
  finish_boot(i, now_ns);
}

void VirtualDrives::finish_boot(int i, std::int64_t now_ns) {
  Node& n = nodes_[static_cast<std::size_t>(i)];
  n.booting = false;
  n.next_heartbeat_ns = now_ns;
  n.nmt = 0x7F;
  const bool boot_fault = n.boot_fault_pending;
  n.boot_fault_pending = false;
  if (n.state == DriveState::kNotReady && !boot_fault) set_state(i, DriveState::kSwitchOnDisabled);
  else if (n.state == DriveState::kOperationEnabled || n.state == DriveState::kQuickStopActive) {
    // Communication reset while the power stage is on: treat as the loss of the master.
    abort_connection(i, 0x8130);
  }
  CanFrame f = frame(0x700u + n.p.node_id, 1);
  f.data[0] = 0x00;
  emit(f);
  ++counters_.heartbeats_sent;
  // faulted-at-boot: in Fault from the boot-up on, its EMCY as soon as pre-operational.
  if (boot_fault) enter_fault(i, kBootFaultCode);
}

int VirtualDrives::boot(std::int64_t now_ns, CanFrame* out) {
  now_ns_ = now_ns;
  out_ = out;
  out_n_ = 0;
  for (int i = 0; i < cfg_.count; ++i) boot_node(i, true, now_ns);
  out_ = nullptr;
  return out_n_;
}

void VirtualDrives::on_nmt(const CanFrame& in, std::int64_t now_ns) {
  if (in.len != 2) {
    ++counters_.malformed;
    return;
  }
  ++counters_.nmt_commands;
  const std::uint8_t cmd = in.data[0];
  const std::uint8_t target = in.data[1];
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (target != 0 && target != n.p.node_id) continue;
    if (n.booting) continue;  // slow-boot: not listening yet
    const bool was_operational = n.nmt == 0x05;
    switch (cmd) {
      case 0x01:
        n.nmt = 0x05;
        for (int k = 0; k < kPdos; ++k) n.tpdo_sent[k] = false;
        emit_events(i);
        break;
      case 0x02:
      case 0x80:
        n.nmt = cmd == 0x02 ? 0x04 : 0x7F;
        if (was_operational && n.state == DriveState::kOperationEnabled) abort_connection(i, 0x8130);
        break;
      case 0x81: boot_node(i, true, now_ns); break;
      case 0x82: boot_node(i, false, now_ns); break;
      default: ++counters_.malformed; break;
    }
  }
}

namespace {
bool mappable_entry(VirtualDrives::Node& n, std::uint32_t e, bool receive) {
  Entry* obj = n.find(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFu));
  if (obj == nullptr || !obj->mappable) return false;
  if (receive && obj->access != kRW) return false;
  return (e & 0xFFu) == 8u * obj->size;
}
}  // namespace

void VirtualDrives::on_sdo(int i, const CanFrame& in, std::int64_t now_ns) {
  (void)now_ns;
  Node& n = nodes_[static_cast<std::size_t>(i)];
  if (n.nmt != 0x05 && n.nmt != 0x7F) return;  // no SDO in stopped
  if (in.len != 8) {
    ++counters_.malformed;
    return;
  }
  ++counters_.sdo_requests;
  const std::uint8_t cmd = in.data[0];
  const auto index = static_cast<std::uint16_t>(in.data[1] | (in.data[2] << 8));
  const std::uint8_t sub = in.data[3];
  std::uint32_t value = 0;
  for (int b = 0; b < 4; ++b) value |= static_cast<std::uint32_t>(in.data[static_cast<std::size_t>(4 + b)]) << (8 * b);
  CanFrame r = frame(0x580u + n.p.node_id, 8);
  r.data[1] = in.data[1];
  r.data[2] = in.data[2];
  r.data[3] = sub;
  const auto abort = [&](std::uint32_t code) {
    r.data[0] = 0x80;
    for (int b = 0; b < 4; ++b) r.data[static_cast<std::size_t>(4 + b)] = static_cast<std::uint8_t>((code >> (8 * b)) & 0xFFu);
    emit(r);
    ++counters_.sdo_aborts;
  };
  const std::uint8_t ccs = cmd >> 5;
  if (cmd == 0x80) return;  // abort from the client: nothing to answer
  if (ccs == 2) {  // upload
    Entry* e = n.find(index, sub);
    if (e == nullptr) return abort(n.has_index(index) ? kAbortNoSub : kAbortNoObject);
    r.data[0] = static_cast<std::uint8_t>(0x43u | ((4u - e->size) << 2));
    for (int b = 0; b < 4; ++b) {
      r.data[static_cast<std::size_t>(4 + b)] =
          b < e->size ? static_cast<std::uint8_t>((e->value >> (8 * b)) & 0xFFu) : 0;
    }
    emit(r);
    return;
  }
  if (ccs != 1 || (cmd & 0x02u) == 0) return abort(kAbortBadCommand);  // only expedited download
  Entry* e = n.find(index, sub);
  if (e == nullptr) return abort(n.has_index(index) ? kAbortNoSub : kAbortNoObject);
  if (e->access != kRW) return abort(kAbortReadOnly);
  const std::uint8_t size = (cmd & 0x01u) != 0 ? static_cast<std::uint8_t>(4u - ((cmd >> 2) & 0x03u)) : e->size;
  if (size != e->size) return abort(kAbortLength);
  if (size < 4) value &= (1u << (8u * size)) - 1u;
  if (cfg_.fault.kind == InjectedFault::kSdoAbort && cfg_.fault.node == n.p.node_id &&
      cfg_.fault.sdo_index == index) {
    return abort(cfg_.fault.abort_code);
  }
  // Object-specific rules.
  const bool rpdo_map = index >= 0x1600 && index < 0x1600 + kPdos;
  const bool tpdo_map = index >= 0x1A00 && index < 0x1A00 + kPdos;
  if (rpdo_map || tpdo_map) {
    const auto comm = static_cast<std::uint16_t>(index - 0x200);
    if (n.pdo_valid(comm)) return abort(kAbortUnsupported);
    if (sub == 0) {
      if (value > 8) return abort(kAbortRange);
      std::uint32_t bits = 0;
      for (std::uint8_t s = 1; s <= value; ++s) {
        const std::uint32_t m = n.get(index, s);
        if (!mappable_entry(n, m, rpdo_map)) return abort(kAbortNotMappable);
        bits += m & 0xFFu;
      }
      if (bits > 64) return abort(kAbortMapTooLong);
    } else {
      if (n.get(index, 0) != 0) return abort(kAbortUnsupported);
      if (!mappable_entry(n, value, rpdo_map)) return abort(kAbortNotMappable);
    }
  }
  const bool comm_obj = (index >= 0x1400 && index < 0x1400 + kPdos) || (index >= 0x1800 && index < 0x1800 + kPdos);
  if (comm_obj && sub == 1) {
    const bool was_valid = (e->value & 0x80000000u) == 0;
    const bool valid = (value & 0x80000000u) == 0;
    if (was_valid && valid && (value & 0x7FFu) != (e->value & 0x7FFu)) return abort(kAbortRange);
    if ((value & 0x7FFu) == 0 || (value & 0x20000000u) != 0) return abort(kAbortRange);
    // CiA 301 restricted CAN-IDs (NMT, reserved, SDO, heartbeat, ...) are never a valid PDO's
    // (a TPDO moved onto 0x701 would pass for node 1's heartbeat; seen while fuzzing).
    if (valid && restricted_can_id(value & 0x7FFu)) return abort(kAbortRange);
  }
  if (comm_obj && sub == 2 && !(value <= 240 || value >= 254)) return abort(kAbortRange);
  if (comm_obj && sub == 2 && index >= 0x1800 && n.is(Personality::kCyclicStatusOnly) && value > 240) {
    return abort(kAbortRange);  // only synchronous TPDOs
  }
  if (index == 0x6060 && value != 8 && value != 9 && value != 10) return abort(kAbortRange);
  if (index == 0x605A && static_cast<std::int16_t>(value) > 8) return abort(kAbortRange);
  // CiA 402 option codes this drive implements (no manufacturer-specific negative ones):
  // 0x605B / 0x605C 0 disable drive function, 1 slow down ramp; 0x605E 0..4.
  if ((index == 0x605B || index == 0x605C) && static_cast<std::int16_t>(value) != 0 &&
      static_cast<std::int16_t>(value) != 1) {
    return abort(kAbortRange);
  }
  if (index == 0x605E && (static_cast<std::int16_t>(value) < 0 || static_cast<std::int16_t>(value) > 4)) {
    return abort(kAbortRange);
  }
  if (index == 0x1007 && value > kMaxCyclePeriodUs) return abort(kAbortRange);
  // The arm takes one RK4 step per SYNC period: refuse periods it cannot integrate (found by
  // fuzzing: 0x1006 = 50 s drove the arm to NaN). 100 ms is 100x the period we run at.
  if (index == 0x1006 && value > kMaxCyclePeriodUs) return abort(kAbortRange);
  if (index == 0x2F00 && (sub == 1 || sub == 2)) {
    // REAL32 initial state: refuse what the arm or the drive's INT32 0x6064 / 0x606C cannot
    // hold (found by fuzzing: a NaN written here reset the arm to NaN).
    float x = 0.0f;
    std::memcpy(&x, &value, sizeof x);
    const double lsb = sub == 1 ? n.position_lsb_rad() : n.velocity_lsb_rad_s();
    if (!std::isfinite(x) || std::fabs(static_cast<double>(x)) / lsb >= 2147483647.0) {
      return abort(kAbortRange);
    }
  }
  e->value = value;
  r.data[0] = 0x60;
  for (int b = 4; b < 8; ++b) r.data[static_cast<std::size_t>(b)] = 0;
  // Side effects after the reply is decided (the reply goes first on the bus).
  emit(r);
  if (index == 0x6040) controlword(i, static_cast<std::uint16_t>(value));
  if (index == 0x6060) {
    n.set(0x6061, 0, value);
    n.set(0x6041, 0, n.statusword());  // bit 12 follows the mode
    update_hold();
    emit_events(i);
  }
  if (index == 0x2F00 && sub == 1) std::memcpy(&n.q0, &value, 4);
  if (index == 0x2F00 && sub == 2) std::memcpy(&n.qdot0, &value, 4);
  if (index == 0x2F00 && sub == 3 && value == 1) reset_plant();
  if (index == 0x1017) n.next_heartbeat_ns = 0;
  if (index == 0x60FE) {
    if (sub == 1) n.brake_forced = false;  // an explicit command of the master
    check_brake(i);
    update_hold();
  }
}

void VirtualDrives::on_sync(std::int64_t now_ns) {
  last_sync_ns_ = now_ns;
  sync_seen_ = true;
  ++counters_.syncs;
  // 1. The period that ends now, with the torques latched at the previous SYNC.
  if (!sample_only_ && !held_) {
    double tau[2]{};
    for (int i = 0; i < cfg_.count; ++i) {
      const Node& n = nodes_[static_cast<std::size_t>(i)];
      tau[i] = static_cast<double>(n.active_torque_pm) * n.torque_lsb_Nm();
    }
    const std::uint32_t us = nodes_[0].cycle_period_us();
    const double period_s = static_cast<double>(us) / 1e6;
    if (us > 0) {
      plant_->step(std::span<const double>(tau, 2), period_s);
      ++counters_.steps;
    }
    const FaultPlan& f = cfg_.fault;
    if (f.kind != InjectedFault::kNone && counters_.steps == f.at_step) {
      for (int i = 0; i < cfg_.count; ++i) {
        Node& n = nodes_[static_cast<std::size_t>(i)];
        if (n.p.node_id != f.node) continue;
        if (f.kind == InjectedFault::kFault) enter_fault(i, f.emcy_code);
        if (f.kind == InjectedFault::kSilentTpdo) n.silent_tpdo = true;
        if (f.kind == InjectedFault::kSilentHeartbeat) n.silent_heartbeat = true;
        if (f.kind == InjectedFault::kAbsurdTpdo) n.position_jump = f.position_jump;
      }
    }
  }
  sample_only_ = false;
  // 2. Sample at the SYNC.
  double q[2]{}, v[2]{};
  plant_->state(std::span<double>(q, 2), std::span<double>(v, 2));
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    n.set(0x6064, 0, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(q[i] / n.position_lsb_rad()))));
    n.set(0x606C, 0, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(v[i] / n.velocity_lsb_rad_s()))));
    n.set(0x6077, 0, static_cast<std::uint16_t>(n.active_torque_pm));
  }
  // 3. Synchronous TPDOs.
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (n.nmt != 0x05 || n.silent_tpdo) continue;
    for (int k = 0; k < kPdos; ++k) {
      const auto comm = static_cast<std::uint16_t>(0x1800 + k);
      const auto map = static_cast<std::uint16_t>(0x1A00 + k);
      if (!n.pdo_valid(comm)) continue;
      const std::uint32_t type = n.get(comm, 2);
      if (type < 1 || type > 240) continue;
      if (++n.tpdo_sync_count[k] < type) continue;
      n.tpdo_sync_count[k] = 0;
      CanFrame fr = frame(n.get(comm, 1) & 0x7FFu, 0);
      int bytes = 0;
      const std::uint32_t count = n.get(map, 0);
      for (std::uint8_t s = 1; s <= count && s <= 8; ++s) {
        const std::uint32_t e = n.get(map, s);
        std::uint32_t val = n.get(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFu));
        if ((e >> 16) == 0x6064u && n.position_jump != 0) {
          val = static_cast<std::uint32_t>(static_cast<std::int32_t>(val) + n.position_jump);
        }
        const int len = static_cast<int>((e & 0xFFu) / 8u);
        for (int b = 0; b < len && bytes < 8; ++b) {
          fr.data[static_cast<std::size_t>(bytes++)] = static_cast<std::uint8_t>((val >> (8 * b)) & 0xFFu);
        }
      }
      fr.len = static_cast<std::uint8_t>(bytes);
      emit(fr);
      ++counters_.tpdos_sent;
    }
    n.position_jump = 0;  // one frame only
  }
  // 4. Latch the synchronous RPDOs received since the previous SYNC.
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    for (int k = 0; k < kPdos; ++k) {
      if (!n.rpdo_pending[k]) continue;
      n.rpdo_pending[k] = false;
      const auto map = static_cast<std::uint16_t>(0x1600 + k);
      int at = 0;
      bool new_cw = false;
      bool brake = false;
      std::uint16_t cw = 0;
      const std::uint32_t count = n.get(map, 0);
      for (std::uint8_t s = 1; s <= count && s <= 8; ++s) {
        const std::uint32_t e = n.get(map, s);
        const int len = static_cast<int>((e & 0xFFu) / 8u);
        std::uint32_t val = 0;
        for (int b = 0; b < len; ++b) val |= static_cast<std::uint32_t>(n.rpdo_data[k][at + b]) << (8 * b);
        at += len;
        const auto idx = static_cast<std::uint16_t>(e >> 16);
        n.set(idx, static_cast<std::uint8_t>((e >> 8) & 0xFFu), val);
        if (idx == 0x6040) {
          new_cw = true;
          cw = static_cast<std::uint16_t>(val);
        }
        brake = brake || idx == 0x60FE;
      }
      if (new_cw) controlword(i, cw);
      if (brake) {  // 0x60FE:1 from the RPDO acts at the SYNC, like the torque
        check_brake(i);
        update_hold();
      }
    }
    if (n.state == DriveState::kOperationEnabled) {
      const bool was_limited = n.limit_active;
      n.active_torque_pm = n.applied_torque_pm(n.limit_active);
      if (n.limit_active != was_limited) {  // statusword bit 11 changed
        n.set(0x6041, 0, n.statusword());
        emit_events(i);
      }
    } else {
      n.active_torque_pm = 0;
    }
  }
}

int VirtualDrives::handle(const CanFrame& in, std::int64_t now_ns, CanFrame* out) {
  now_ns_ = now_ns;
  out_ = out;
  out_n_ = 0;
  if (in.is_error() || in.is_fd() || in.is_extended()) {
    ++counters_.foreign;
  } else if (in.id == 0x000) {
    on_nmt(in, now_ns);
  } else if (in.id == 0x080) {
    if (in.len <= 1) on_sync(now_ns);
    else ++counters_.malformed;
  } else {
    bool taken = false;
    for (int i = 0; i < cfg_.count; ++i) {
      Node& n = nodes_[static_cast<std::size_t>(i)];
      if (in.id == 0x600u + n.p.node_id) {
        const int first = out_n_;
        on_sdo(i, in, now_ns);
        hold_sdo_reply(i, static_cast<std::uint16_t>(in.data[1] | (in.data[2] << 8)), first, now_ns);
        taken = true;
        break;
      }
      // Consumer heartbeat of the master (0x1016:1 = node << 16 | ms).
      const std::uint32_t hb = n.get(0x1016, 1);
      const std::uint32_t master = (hb >> 16) & 0x7Fu;
      if (master != 0 && in.id == 0x700u + master && in.len == 1) {
        n.last_master_hb_ns = now_ns;
        n.hb_expired = false;
        taken = true;  // every node consumes it: no break
        continue;
      }
      if (n.nmt != 0x05) continue;
      for (int k = 0; k < kPdos; ++k) {
        const auto comm = static_cast<std::uint16_t>(0x1400 + k);
        if (!n.pdo_valid(comm) || in.id != (n.get(comm, 1) & 0x7FFu)) continue;
        taken = true;
        std::uint32_t bits = 0;
        const std::uint32_t count = n.get(static_cast<std::uint16_t>(0x1600 + k), 0);
        for (std::uint8_t s = 1; s <= count; ++s) bits += n.get(static_cast<std::uint16_t>(0x1600 + k), s) & 0xFFu;
        if (in.len * 8u != bits) {
          ++counters_.rpdo_length_errors;
          emcy(i, 0x8210);
          break;
        }
        // 0x1007 synchronous window: a synchronous RPDO later than the window after the SYNC
        // is discarded (CiA 301), as a real drive does with a late PDO.
        const std::uint32_t window_us = n.get(0x1007, 0);
        if (window_us > 0 && sync_seen_ && now_ns - last_sync_ns_ > static_cast<std::int64_t>(window_us) * 1000) {
          ++counters_.rpdos_late;
          break;
        }
        ++counters_.rpdos;
        std::memcpy(n.rpdo_data[k], in.data.data(), 8);
        n.rpdo_pending[k] = true;
        n.last_rpdo_ns = now_ns;
        n.rpdo_expired = false;
        break;
      }
    }
    // Heartbeats / TPDOs / EMCYs of other nodes, and our own frames, are simply not for us.
    if (!taken) ++counters_.foreign;
  }
  out_ = nullptr;
  return out_n_;
}

void VirtualDrives::hold_sdo_reply(int i, std::uint16_t index, int first, std::int64_t now_ns) {
  const FaultPlan& f = cfg_.fault;
  Node& n = nodes_[static_cast<std::size_t>(i)];
  const bool personality = n.is(Personality::kSlowSdo);
  const bool injected = f.kind == InjectedFault::kSlowSdo && f.node == n.p.node_id &&
                        (f.sdo_index == 0 || f.sdo_index == index);
  if (!personality && !injected) return;
  const std::int64_t delay = personality ? kSlowSdoNs : f.sdo_delay_ns;
  const int room = personality ? Node::kHeldSdo : 1;
  // Move the reply out of this call's frames; side effects (statusword events) stay.
  int w = first;
  for (int r = first; r < out_n_; ++r) {
    if (out_[r].id == 0x580u + n.p.node_id && n.sdo_held < room) {
      n.sdo_reply[n.sdo_held] = out_[r];
      n.sdo_due_ns[n.sdo_held] = now_ns + delay;
      ++n.sdo_held;
      ++counters_.sdo_delayed;
      continue;
    }
    out_[w++] = out_[r];
  }
  out_n_ = w;
}

int VirtualDrives::poll(std::int64_t now_ns, CanFrame* out) {
  now_ns_ = now_ns;
  out_ = out;
  out_n_ = 0;
  for (int i = 0; i < cfg_.count; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (n.booting && now_ns >= n.boot_due_ns) finish_boot(i, now_ns);
    while (n.sdo_held > 0 && now_ns >= n.sdo_due_ns[0]) {
      emit(n.sdo_reply[0]);
      for (int h = 1; h < n.sdo_held; ++h) {
        n.sdo_reply[h - 1] = n.sdo_reply[h];
        n.sdo_due_ns[h - 1] = n.sdo_due_ns[h];
      }
      --n.sdo_held;
    }
    const std::uint32_t period_ms = n.get(0x1017, 0);
    if (period_ms > 0 && !n.silent_heartbeat && now_ns >= n.next_heartbeat_ns) {
      CanFrame f = frame(0x700u + n.p.node_id, 1);
      f.data[0] = n.nmt;
      emit(f);
      ++counters_.heartbeats_sent;
      n.next_heartbeat_ns = now_ns + ms_ns(period_ms);
    }
    const std::uint32_t hb = n.get(0x1016, 1);
    const std::uint32_t hb_ms = hb & 0xFFFFu;
    if (hb_ms > 0 && n.last_master_hb_ns > 0 && !n.hb_expired && now_ns - n.last_master_hb_ns > ms_ns(hb_ms)) {
      n.hb_expired = true;
      ++counters_.heartbeat_timeouts;
      abort_connection(i, 0x8130);
    }
    const std::uint32_t ev_ms = n.get(0x1400, 5);
    if (n.nmt == 0x05 && ev_ms > 0 && n.last_rpdo_ns > 0 && !n.rpdo_expired &&
        now_ns - n.last_rpdo_ns > ms_ns(ev_ms)) {
      n.rpdo_expired = true;
      ++counters_.rpdo_timeouts;
      if (n.state == DriveState::kOperationEnabled || n.state == DriveState::kQuickStopActive) {
        abort_connection(i, 0x8250);
      } else {
        emcy(i, 0x8250);
      }
    }
  }
  out_ = nullptr;
  return out_n_;
}

}  // namespace aslpd::sim
