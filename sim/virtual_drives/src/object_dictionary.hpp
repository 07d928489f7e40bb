// The object dictionary of one virtual drive: a fixed table of (index, sub) entries with
// access, size and PDO mappability, filled with the defaults of the node's personality
// (CiA 301 communication objects, CiA 402 application objects, two simulation-only ones),
// and the drive's scales derived from its parameters. Internal to sim/virtual_drives.
// Memory: kMaxEntries entries (~12 bytes each), no heap. Cost: find() is a linear search
// over ~150 entries (the dictionary is small; a SYNC costs O(mapped objects) finds).
#pragma once

#include <cstdint>
#include <numbers>

#include "aslpd/sim/virtual_drives.hpp"

namespace aslpd::sim::vd {

enum Access : std::uint8_t { kRO = 0, kRW = 1 };

// CiA 301 / CiA 402 numbers, written out here on purpose (no code shared with the master).
inline constexpr std::uint32_t kAbortBadCommand = 0x05040001u;
inline constexpr std::uint32_t kAbortUnsupported = 0x06010000u;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002u;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000u;
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041u;
inline constexpr std::uint32_t kAbortMapTooLong = 0x06040042u;
inline constexpr std::uint32_t kAbortLength = 0x06070010u;
inline constexpr std::uint32_t kAbortNoSub = 0x06090011u;
inline constexpr std::uint32_t kAbortRange = 0x06090030u;
inline constexpr std::uint32_t kMaxCyclePeriodUs =
    100000;  // 0x1006 upper bound (one RK4 step per SYNC)

// CiA 301 (7.3.5) restricted CAN-IDs: not for SYNC, TIME, EMCY, PDO or SDO.
constexpr bool restricted_can_id(std::uint32_t id) {
  return id <= 0x7Fu || (id >= 0x101u && id <= 0x180u) || (id >= 0x581u && id <= 0x5FFu) ||
         (id >= 0x601u && id <= 0x67Fu) || (id >= 0x6E0u && id <= 0x6FFu) || id >= 0x701u;
}

inline constexpr int kMaxEntries =
    160;  // 10 + 4 x 26 communication + 37 application objects (at most)
inline constexpr int kPdos = 4;

struct Entry {
  std::uint16_t index;
  std::uint8_t sub;
  std::uint8_t size;  // bytes
  std::uint8_t access;
  bool mappable;
  std::uint32_t value;
};

inline std::int64_t ms_ns(std::uint32_t ms) {
  return static_cast<std::int64_t>(ms) * 1'000'000;
}

// One SYNC / CAN frame of len bytes to id (data zero).
inline CanFrame frame(std::uint32_t id, std::uint8_t len) {
  CanFrame f{};
  f.id = id;
  f.len = len;
  return f;
}

class ObjectDictionary {
 public:
  VirtualDriveParams p{};  // the drive's own values (the personality may differ from the config)

  Entry* find(std::uint16_t index, std::uint8_t sub) {
    for (int e = 0; e < entries_; ++e) {
      if (od_[e].index == index && od_[e].sub == sub) return &od_[e];
    }
    return nullptr;
  }
  bool has_index(std::uint16_t index) const {
    for (int e = 0; e < entries_; ++e) {
      if (od_[e].index == index) return true;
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
    if (entries_ < kMaxEntries) od_[entries_++] = Entry{index, sub, size, access, mappable, value};
  }
  bool is(Personality q) const { return p.personality == q; }
  bool fixed_mapping() const {
    return is(Personality::kFixedMapping) || is(Personality::kFixedMappingShort);
  }
  // minimal-pdos: RPDO1, TPDO1 and TPDO2 only.
  bool has_rpdo(int k) const { return !is(Personality::kMinimalPdos) || k == 0; }
  bool has_tpdo(int k) const { return !is(Personality::kMinimalPdos) || k <= 1; }
  // Communication objects (0x1000-0x1FFF) to their defaults: reset communication.
  void comm_defaults();
  // Application objects (0x2000-0x9FFF) to their defaults: power-on / reset node.
  void app_defaults();
  double gear() const {
    return static_cast<double>(p.gear_motor_revs) / static_cast<double>(p.gear_shaft_revs);
  }
  double torque_lsb_Nm() const { return static_cast<double>(p.rated_torque_mNm) * 1e-6 * gear(); }
  double position_lsb_rad() const {
    return 2.0 * std::numbers::pi /
           (static_cast<double>(p.encoder_increments) / static_cast<double>(p.encoder_revs) *
            gear());
  }
  double velocity_lsb_rad_s() const {
    return 2.0 * std::numbers::pi / (p.velocity_units_per_rev_s * gear());
  }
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
  std::uint32_t cycle_period_us();
  // Mapping entry e (index << 16 | sub << 8 | bits) names an object that can go into an
  // RPDO (receive) / a TPDO, with its exact size.
  bool mappable_entry(std::uint32_t e, bool receive);

 private:
  // A read-only mapping object holding `count` entries (the rest zero).
  void fix_map(std::uint16_t index, std::uint32_t count, const std::uint32_t (&e)[8]);

  Entry od_[kMaxEntries]{};
  int entries_ = 0;
};

}  // namespace aslpd::sim::vd
