#include "object_dictionary.hpp"

#include <cmath>

namespace aslpd::sim::vd {

void ObjectDictionary::comm_defaults() {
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
        add(static_cast<std::uint16_t>(0x1600 + k), s, 4, kRW, false,
            (k == 0 && s == 1) ? 0x60400010u : 0u);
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
        add(static_cast<std::uint16_t>(0x1A00 + k), s, 4, kRW, false,
            (k == 0 && s == 1) ? 0x60410010u : 0u);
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

void ObjectDictionary::fix_map(std::uint16_t index, std::uint32_t count,
                               const std::uint32_t (&e)[8]) {
  for (std::uint8_t s = 0; s <= 8; ++s) {
    if (Entry* x = find(index, s)) {
      x->access = kRO;
      x->value = s == 0 ? count : e[s - 1];
    }
  }
}

void ObjectDictionary::app_defaults() {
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
  // Torque slope (per mille of 0x6076 per second): the ramp of a fault / quick-stop
  // reaction in wall-clock mode (fault_reaction.cpp); 10000: rated torque to zero in 0.1 s.
  add(0x6087, 0, 4, kRW, false, 10000);
  if (!no_speed_limit) add(0x6080, 0, 4, kRW, false, 3000);
  // no-speed-limit: 0x607F max profile velocity in 0x606C units, 50 motor rev/s (the
  // 3000 rpm of 0x6080 above).
  if (no_speed_limit) {
    const double v = 50.0 * p.velocity_units_per_rev_s;
    add(0x607F, 0, 4, kRW, false,
        v >= 4294967295.0 ? 0xFFFFFFFFu : static_cast<std::uint32_t>(std::llround(v)));
  }
  add(0x608F, 0, 1, kRO, false, 2);
  add(0x608F, 1, 4, kRO, false, p.encoder_increments);
  add(0x608F, 2, 4, kRO, false, p.encoder_revs);
  add(0x6091, 0, 1, kRO, false, 2);
  add(0x6091, 1, 4, kRO, false, p.gear_motor_revs);
  add(0x6091, 2, 4, kRO, false, p.gear_shaft_revs);
  const std::uint8_t ip_access = is(Personality::kRoInterpolation) ? kRO : kRW;
  add(0x60C2, 0, 1, kRO, false, 2);
  add(0x60C2, 1, 1, ip_access, false, 1);  // 1 x 10^-3 s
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

std::uint32_t ObjectDictionary::cycle_period_us() {
  if (const Entry* e = find(0x1006, 0)) return e->value;
  double us = static_cast<double>(get(0x60C2, 1));
  int exp = static_cast<std::int8_t>(static_cast<std::uint8_t>(get(0x60C2, 2))) + 6;
  for (; exp > 0; --exp) us *= 10.0;
  for (; exp < 0; ++exp) us /= 10.0;
  return us > static_cast<double>(kMaxCyclePeriodUs) ? 0u
                                                     : static_cast<std::uint32_t>(std::llround(us));
}

bool ObjectDictionary::mappable_entry(std::uint32_t e, bool receive) {
  Entry* obj =
      find(static_cast<std::uint16_t>(e >> 16), static_cast<std::uint8_t>((e >> 8) & 0xFFu));
  if (obj == nullptr || !obj->mappable) return false;
  if (receive && obj->access != kRW) return false;
  return (e & 0xFFu) == 8u * obj->size;
}

}  // namespace aslpd::sim::vd
