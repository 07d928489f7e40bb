// SDO server (expedited only) over a node's object dictionary: uploads, downloads with the
// aborts of CiA 301 (unknown object / sub-index, read-only, wrong length, out of range,
// segmented / block), the PDO mapping order rules (as CANopenNode), object range checks and
// the side effects of a write (controlword, mode, brake, the simulation's reset); and the
// late replies of slow-sdo / kSlowSdo (held here, released by poll()). Cost: O(1) per
// request plus dictionary finds (a mapping write checks up to 8 entries).
#include <cmath>
#include <cstring>

#include "node.hpp"

namespace aslpd::sim {

using namespace vd;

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
  for (int b = 0; b < 4; ++b)
    value |= static_cast<std::uint32_t>(in.data[static_cast<std::size_t>(4 + b)]) << (8 * b);
  CanFrame r = frame(0x580u + n.p.node_id, 8);
  r.data[1] = in.data[1];
  r.data[2] = in.data[2];
  r.data[3] = sub;
  const auto abort = [&](std::uint32_t code) {
    r.data[0] = 0x80;
    for (int b = 0; b < 4; ++b)
      r.data[static_cast<std::size_t>(4 + b)] =
          static_cast<std::uint8_t>((code >> (8 * b)) & 0xFFu);
    emit(r);
    ++counters_.sdo_aborts;
  };
  const std::uint8_t ccs = cmd >> 5;
  if (cmd == 0x80) return;  // abort from the client: nothing to answer
  if (ccs == 2) {           // upload
    Entry* e = n.find(index, sub);
    if (e == nullptr) return abort(n.has_index(index) ? kAbortNoSub : kAbortNoObject);
    r.data[0] = static_cast<std::uint8_t>(0x43u | ((4u - e->size) << 2));
    for (int b = 0; b < 4; ++b) {
      r.data[static_cast<std::size_t>(4 + b)] =
          b < e->size ? static_cast<std::uint8_t>((e->value >> (8 * b)) & 0xFFu) : std::uint8_t{0};
    }
    emit(r);
    return;
  }
  if (ccs != 1 || (cmd & 0x02u) == 0) return abort(kAbortBadCommand);  // only expedited download
  Entry* e = n.find(index, sub);
  if (e == nullptr) return abort(n.has_index(index) ? kAbortNoSub : kAbortNoObject);
  if (e->access != kRW) return abort(kAbortReadOnly);
  const std::uint8_t size =
      (cmd & 0x01u) != 0 ? static_cast<std::uint8_t>(4u - ((cmd >> 2) & 0x03u)) : e->size;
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
        if (!n.mappable_entry(m, rpdo_map)) return abort(kAbortNotMappable);
        bits += m & 0xFFu;
      }
      if (bits > 64) return abort(kAbortMapTooLong);
    } else {
      if (n.get(index, 0) != 0) return abort(kAbortUnsupported);
      if (!n.mappable_entry(value, rpdo_map)) return abort(kAbortNotMappable);
    }
  }
  const bool comm_obj =
      (index >= 0x1400 && index < 0x1400 + kPdos) || (index >= 0x1800 && index < 0x1800 + kPdos);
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
  if (comm_obj && sub == 2 && index >= 0x1800 && n.is(Personality::kCyclicStatusOnly) &&
      value > 240) {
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
  if (index == 0x605E &&
      (static_cast<std::int16_t>(value) < 0 || static_cast<std::int16_t>(value) > 4)) {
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

}  // namespace aslpd::sim
