// The PDO plan's pure part (see pdo_plan.hpp): building a layout from mapping entries,
// locating the objects we use, and the tick path's encode / decode by bit offset.
#include "aslpd/cia402/pdo_plan.hpp"

namespace aslpd::cia402 {

namespace {

constexpr std::uint16_t kControlword = 0x6040, kTargetTorque = 0x6071;
constexpr std::uint16_t kPosition = 0x6064, kVelocity = 0x606C, kStatusword = 0x6041;
constexpr std::uint16_t kDigitalOutputs = 0x60FE;  // sub 1: the brake bit (brake_control)

// CiA 301 dummy entries (0x0001..0x0007: the basic data types) only reserve bits.
bool dummy(const PdoEntry& e) { return e.index >= 0x0001 && e.index <= 0x0007; }

// Where `index` sits in `l` (first occurrence), as slot of PDO `pdo`.
PdoSlot find(const PdoLayout& l, int pdo, std::uint16_t index) {
  int bit = 0;
  for (int i = 0; i < l.count; ++i) {
    const PdoEntry& e = l.entry[i];
    if (e.index == index && e.sub == 0) {
      return {static_cast<std::int8_t>(pdo), static_cast<std::uint8_t>(bit), e.bits};
    }
    bit += e.bits;
  }
  return {};
}

std::uint64_t word(const Frame& f) {
  std::uint64_t w = 0;
  for (int i = 0; i < 8; ++i) w |= static_cast<std::uint64_t>(f.data[static_cast<std::size_t>(i)]) << (8 * i);
  return w;
}

std::uint32_t field(std::uint64_t w, const PdoSlot& s) {
  const std::uint64_t mask = s.bits >= 64 ? ~0ull : (1ull << s.bits) - 1ull;
  return static_cast<std::uint32_t>((w >> s.bit) & mask);
}

bool classic_std(const Frame& f) { return !f.is_fd() && !f.is_extended() && !f.is_error(); }

}  // namespace

bool layout_from_entries(const std::uint32_t* entries, int count, std::uint32_t cob_id, std::uint8_t type,
                         bool fixed, PdoLayout& out) noexcept {
  if (count < 0 || count > kMaxPdoEntries) return false;
  PdoLayout l{};
  l.cob_id = cob_id & 0x7FFu;
  l.type = type;
  l.fixed = fixed;
  int bits = 0;
  for (int i = 0; i < count; ++i) {
    const std::uint32_t m = entries[i];
    l.entry[i] = {static_cast<std::uint16_t>(m >> 16), static_cast<std::uint8_t>((m >> 8) & 0xFFu),
                  static_cast<std::uint8_t>(m & 0xFFu)};
    bits += static_cast<int>(m & 0xFFu);
  }
  if (bits > 64) return false;
  l.count = static_cast<std::uint8_t>(count);
  l.bytes = static_cast<std::uint8_t>((bits + 7) / 8);
  out = l;
  return true;
}

PdoPlan default_plan(std::uint8_t node, bool statusword_every_sync) noexcept {
  PdoPlan p{};
  const std::uint32_t rpdo[] = {map_entry(kControlword, 0, 16), map_entry(kTargetTorque, 0, 16)};
  const std::uint32_t tpdo1[] = {map_entry(kPosition, 0, 32), map_entry(kVelocity, 0, 32)};
  const std::uint32_t tpdo2[] = {map_entry(kStatusword, 0, 16)};
  (void)layout_from_entries(rpdo, 2, cob::kRpdo1 + node, 1, false, p.rpdo);
  (void)layout_from_entries(tpdo1, 2, cob::kTpdo1 + node, 1, false, p.tpdo[0]);
  (void)layout_from_entries(tpdo2, 1, cob::kTpdo2 + node, statusword_every_sync ? 1 : 255, false, p.tpdo[1]);
  (void)plan_locate(p, true);
  return p;
}

PlanCheck plan_locate(PdoPlan& p, bool velocity_needed, bool brake_owned) noexcept {
  const auto wrong = [](const PdoSlot& s, std::uint16_t index, int bits, PlanCheck& c) {
    if (s.pdo < 0) {
      c = {PlanProblem::kMissing, index, 0};
      return true;
    }
    if (s.bits != bits) {
      c = {PlanProblem::kWrongSize, index, s.bits};
      return true;
    }
    return false;
  };
  PlanCheck c{};
  // RPDO: the master must know every bit it sends; an object it does not write (a digital
  // output, a mode byte) would be sent as zero every SYNC, so only dummies may fill it.
  for (int i = 0; i < p.rpdo.count; ++i) {
    const PdoEntry& e = p.rpdo.entry[i];
    const bool outputs = brake_owned && e.index == kDigitalOutputs && e.sub == 1 && e.bits == 32;
    if (!dummy(e) && !outputs && !((e.index == kControlword || e.index == kTargetTorque) && e.sub == 0)) {
      return {PlanProblem::kForeignRpdoEntry, e.index, e.bits};
    }
  }
  p.controlword = find(p.rpdo, 0, kControlword);
  p.target_torque = find(p.rpdo, 0, kTargetTorque);
  p.brake = {};
  for (int i = 0, bit = 0; i < p.rpdo.count; bit += p.rpdo.entry[i].bits, ++i) {
    const PdoEntry& e = p.rpdo.entry[i];
    if (e.index == kDigitalOutputs && e.sub == 1) p.brake = {0, static_cast<std::uint8_t>(bit), e.bits};
  }
  if (wrong(p.controlword, kControlword, 16, c) || wrong(p.target_torque, kTargetTorque, 16, c)) return c;
  // Position and velocity: from TPDO1, the one that arrives every SYNC (read_state waits for it).
  const auto in_tpdo = [&](std::uint16_t index) {
    PdoSlot s = find(p.tpdo[0], 0, index);
    if (s.pdo < 0) s = find(p.tpdo[1], 1, index);
    return s;
  };
  p.position = in_tpdo(kPosition);
  p.velocity = velocity_needed ? in_tpdo(kVelocity) : find(p.tpdo[0], 0, kVelocity);
  if (wrong(p.position, kPosition, 32, c)) return c;
  if (p.position.pdo != 0) return {PlanProblem::kNotInTpdo1, kPosition, p.position.bits};
  if (velocity_needed) {
    if (wrong(p.velocity, kVelocity, 32, c)) return c;
    if (p.velocity.pdo != 0) return {PlanProblem::kNotInTpdo1, kVelocity, p.velocity.bits};
  } else if (p.velocity.pdo >= 0 && p.velocity.bits != 32) {
    p.velocity = {};  // not needed, and not what we would decode: ignored
  }
  p.statusword = in_tpdo(kStatusword);
  if (wrong(p.statusword, kStatusword, 16, c)) return c;
  const PdoLayout& sw = p.tpdo[p.statusword.pdo];
  p.statusword_every_sync = sw.type >= 1 && sw.type <= 240;
  return c;
}

int plan_bits_per_cycle(const PdoPlan& p) noexcept {
  int bits = frame_bits(p.rpdo.bytes) + frame_bits(p.tpdo[0].bytes);
  // TPDO2 loads every cycle only when synchronous; event-driven it goes on a change of the
  // statusword, which the run does not have while it is in "operation enabled".
  if (p.tpdo[1].count > 0 && p.tpdo[1].type >= 1 && p.tpdo[1].type <= 240) bits += frame_bits(p.tpdo[1].bytes);
  return bits;
}

BusLoad plan_bus_load(const PdoPlan* plans, int drives, double period_s, double bitrate_bps,
                      double heartbeat_period_s) noexcept {
  int bits = frame_bits(0);
  for (int d = 0; d < drives; ++d) bits += plan_bits_per_cycle(plans[d]);
  return finish_bus_load(bits, drives, period_s, bitrate_bps, heartbeat_period_s);
}

Frame encode_rpdo(const PdoPlan& p, std::uint16_t cw, std::int16_t pm) noexcept {
  Frame f{};
  f.id = p.rpdo.cob_id;
  f.len = p.rpdo.bytes;
  f.flags = 0;
  const std::uint64_t w = (static_cast<std::uint64_t>(cw) << p.controlword.bit) |
                          (static_cast<std::uint64_t>(static_cast<std::uint16_t>(pm)) << p.target_torque.bit);
  for (int i = 0; i < 8; ++i) f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>((w >> (8 * i)) & 0xFFu);
  return f;
}

int tpdo_of(const PdoPlan& p, const Frame& f) noexcept {
  if (!classic_std(f)) return -1;
  if (p.tpdo[0].count > 0 && f.id == p.tpdo[0].cob_id) return 0;
  if (p.tpdo[1].count > 0 && f.id == p.tpdo[1].cob_id) return 1;
  return -1;
}

Parse decode_tpdo(const PdoPlan& p, int k, const Frame& f, TpdoValues& out) noexcept {
  if (k < 0 || k > 1 || f.id != p.tpdo[k].cob_id || !classic_std(f)) return Parse::kWrongId;
  if (f.len != p.tpdo[k].bytes) return Parse::kWrongLength;
  const std::uint64_t w = word(f);
  out.has_feedback = p.position.pdo == k;
  out.has_velocity = p.velocity.pdo == k;
  out.has_statusword = p.statusword.pdo == k;
  if (out.has_feedback) out.position = static_cast<std::int32_t>(field(w, p.position));
  if (out.has_velocity) out.velocity = static_cast<std::int32_t>(field(w, p.velocity));
  if (out.has_statusword) out.statusword = static_cast<std::uint16_t>(field(w, p.statusword));
  return Parse::kOk;
}

}  // namespace aslpd::cia402
