#include "aslpd/canlog/canopen_decode.hpp"

#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "aslpd/cia402/canopen.hpp"
#include "aslpd/cia402/object_names.hpp"
#include "aslpd/sim/sim_protocol.hpp"
#include "aslpd/socketcan/error_frame.hpp"

namespace aslpd::canlog {

namespace {

namespace co = aslpd::cia402;
namespace sp = aslpd::simproto;
using hal::CanFrame;

__attribute__((format(printf, 1, 2))) std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  const int n = std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return n < 0 ? std::string()
               : std::string(buf, static_cast<std::size_t>(n) < sizeof buf
                                      ? static_cast<std::size_t>(n)
                                      : sizeof buf - 1);
}

std::uint16_t get16(const CanFrame& f, int at) {
  return static_cast<std::uint16_t>(f.data[static_cast<std::size_t>(at)] |
                                    f.data[static_cast<std::size_t>(at + 1)] << 8);
}
std::uint32_t get32(const CanFrame& f, int at) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at + i)]) << (8 * i);
  return v;
}

void num(Decoded& d, const char* key, long long v) {
  d.fields.push_back({key, std::to_string(v)});
}
void str(Decoded& d, const char* key, const std::string& v) {
  d.fields.push_back({key, json_string(v)});
}
void hex_field(Decoded& d, const char* key, std::uint32_t v, int digits) {
  str(d, key, fmt("0x%0*X", digits, v));
}

std::string bytes(unsigned n) {
  return fmt("%u byte%s", n, n == 1 ? "" : "s");
}

Decoded malformed(Decoded d, const CanFrame& f, const char* expected) {
  d.malformed = true;
  d.text += " malformed: " + bytes(f.len) + " (expected " + expected + ")";
  return d;
}

// "0x6040:00 (controlword)", "0x1400:05 (RPDO communication parameter, event timer)".
std::string object_label(std::uint16_t index, std::uint8_t sub) {
  std::string s = fmt("0x%04X:%02X", index, sub);
  const char* obj = co::object_name(index);
  const char* sn = co::subindex_name(index, sub);
  if (obj != nullptr && sn != nullptr) return s + " (" + obj + ", " + sn + ")";
  if (obj != nullptr) return s + " (" + obj + ")";
  return s;
}
void object_fields(Decoded& d, std::uint16_t index, std::uint8_t sub) {
  hex_field(d, "index", index, 4);
  num(d, "sub", sub);
  if (const char* obj = co::object_name(index)) str(d, "object", obj);
  if (const char* sn = co::subindex_name(index, sub)) str(d, "subindex_name", sn);
}

// "0x0006 (6)"; REAL32 for the simulation object's initial state.
std::string value_text(std::uint16_t index, std::uint8_t sub, std::uint32_t v, int size) {
  std::string s = fmt("0x%0*X (%u)", 2 * size, v, v);
  if (index == 0x2F00 && (sub == 1 || sub == 2) && size == 4) {
    float x = 0.0f;
    std::memcpy(&x, &v, sizeof x);
    s = fmt("0x%08X (%.7g as REAL32)", v, static_cast<double>(x));
  }
  return s;
}

std::string statusword_text(std::uint16_t sw) {
  std::string s = fmt("0x%04X (%s", sw, co::to_string(co::decode_statusword(sw)));
  if ((sw & co::statusword::kWarning) != 0) s += ", warning";
  return s + ")";
}

Decoded nmt(const CanFrame& f) {
  Decoded d{"NMT", -1, false, "NMT", {}};
  if (f.len != 2) return malformed(d, f, "2");
  const std::uint8_t cs = f.data[0];
  const std::uint8_t node = f.data[1];
  d.node = node == 0 ? -1 : node;
  const char* name = co::nmt_command_name(cs);
  d.text = name != nullptr ? fmt("NMT %s", name) : fmt("NMT unknown command 0x%02X", cs);
  d.text += node == 0 ? " all nodes" : fmt(" node %u", node);
  if (name == nullptr) d.malformed = true;
  if (node > co::kMaxNodeId) {
    // No such node: the frame is for none (a node id of 128..255 would also index past
    // `--nodes`' 128-bit set; found by fuzz_canlog's node-range invariant).
    d.node = -1;
    d.text += " (node id above 127)";
    d.malformed = true;
  }
  str(d, "command", name != nullptr ? name : "unknown");
  hex_field(d, "command_specifier", cs, 2);
  num(d, "target_node", node);
  return d;
}

Decoded sync_frame(const CanFrame& f) {
  Decoded d{"SYNC", -1, false, "SYNC", {}};
  if (f.len == 0) return d;
  if (f.len == 1) {
    d.text = fmt("SYNC counter %u", f.data[0]);
    num(d, "counter", f.data[0]);
    return d;
  }
  return malformed(d, f, "0 or 1");
}

Decoded emcy(const CanFrame& f) {
  std::uint8_t node = 0;
  co::Emcy e{};
  Decoded d{"EMCY",
            static_cast<int>(f.id - co::cob::kEmcy),
            false,
            fmt("EMCY node %u", f.id - co::cob::kEmcy),
            {}};
  if (co::parse_emcy(f, node, e) != co::Parse::kOk) return malformed(d, f, "8");
  d.text +=
      fmt(": 0x%04X %s, error register 0x%02X", e.code, co::emcy_text(e.code), e.error_register);
  std::string bits;
  for (int b = 0; b < 8; ++b) {
    if ((e.error_register & (1u << b)) != 0)
      bits += (bits.empty() ? "" : ", ") + std::string(co::error_register_bit_name(b));
  }
  if (!bits.empty()) d.text += " (" + bits + ")";
  bool vendor = false;
  for (std::uint8_t v : e.vendor) vendor = vendor || v != 0;
  if (vendor) {
    d.text += fmt(", vendor data %02X %02X %02X %02X %02X", e.vendor[0], e.vendor[1], e.vendor[2],
                  e.vendor[3], e.vendor[4]);
  }
  hex_field(d, "error_code", e.code, 4);
  str(d, "error", co::emcy_text(e.code));
  hex_field(d, "error_register", e.error_register, 2);
  return d;
}

Decoded heartbeat(const CanFrame& f) {
  const int node = static_cast<int>(f.id - co::cob::kHeartbeat);
  Decoded d{"heartbeat", node, false, fmt("heartbeat node %d", node), {}};
  std::uint8_t n = 0;
  co::NmtState st{};
  if (co::parse_heartbeat(f, n, st) != co::Parse::kOk) return malformed(d, f, "1");
  const std::uint8_t raw = f.data[0] & 0x7Fu;
  const bool known = raw == 0x00 || raw == 0x04 || raw == 0x05 || raw == 0x7F;
  if (st == co::NmtState::kBootUp) {
    d.service = "boot-up";
    d.text = fmt("boot-up node %d", node);
  } else if (known) {
    d.text += fmt(": %s", co::to_string(st));
  } else {
    d.text += fmt(": unknown NMT state 0x%02X", raw);
    d.malformed = true;
  }
  if ((f.data[0] & 0x80u) != 0) d.text += " (toggle bit set)";
  str(d, "state", known ? co::to_string(st) : "unknown");
  hex_field(d, "state_code", raw, 2);
  return d;
}

Decoded sdo_reply(const CanFrame& f) {
  const int node = static_cast<int>(f.id - co::cob::kSdoTx);
  Decoded d{"SDO reply", node, false, fmt("SDO reply node %d", node), {}};
  co::SdoReply r{};
  const co::Parse p = co::parse_sdo_reply(f, static_cast<std::uint8_t>(node), r);
  if (p == co::Parse::kWrongLength) return malformed(d, f, "8");
  const std::uint16_t index = get16(f, 1);
  const std::uint8_t sub = f.data[3];
  object_fields(d, index, sub);
  if (p == co::Parse::kBadCommand) {
    d.text += fmt(": command 0x%02X (segmented or block transfer, not decoded) %s", f.data[0],
                  object_label(index, sub).c_str());
    str(d, "kind", "not decoded");
    return d;
  }
  switch (r.kind) {
    case co::SdoReply::Kind::kDownloadOk:
      d.text += ": download ok " + object_label(index, sub);
      str(d, "kind", "download ok");
      break;
    case co::SdoReply::Kind::kUploadOk:
      d.text +=
          ": upload " + object_label(index, sub) + " = " + value_text(index, sub, r.value, r.size);
      str(d, "kind", "upload");
      num(d, "value", r.value);
      num(d, "size", r.size);
      break;
    case co::SdoReply::Kind::kAbort:
      d.service = "SDO abort";
      d.text = fmt("SDO abort from node %d: %s: 0x%08X %s", node, object_label(index, sub).c_str(),
                   r.value, co::abort_text(r.value));
      str(d, "kind", "abort");
      hex_field(d, "abort_code", r.value, 8);
      str(d, "abort", co::abort_text(r.value));
      break;
  }
  return d;
}

Decoded sdo_request(const CanFrame& f) {
  const int node = static_cast<int>(f.id - co::cob::kSdoRx);
  Decoded d{"SDO request", node, false, fmt("SDO request node %d", node), {}};
  if (f.len != 8) return malformed(d, f, "8");
  const std::uint8_t cmd = f.data[0];
  const std::uint16_t index = get16(f, 1);
  const std::uint8_t sub = f.data[3];
  const std::uint32_t v = get32(f, 4);
  object_fields(d, index, sub);
  const std::string obj = object_label(index, sub);
  if (cmd == 0x40) {
    d.text += ": upload " + obj;
    str(d, "kind", "upload");
  } else if ((cmd & 0xE3u) == 0x23u) {  // ccs 1, expedited, size indicated
    const int size = 4 - ((cmd >> 2) & 0x03);
    const std::uint32_t value = size == 4 ? v : v & ((1u << (8 * size)) - 1u);
    d.text += ": download " + obj + " = " + value_text(index, sub, value, size);
    if (index == 0x6040 && sub == 0)
      d.text += fmt(" %s", co::controlword_command(static_cast<std::uint16_t>(value)));
    str(d, "kind", "download");
    num(d, "value", value);
    num(d, "size", size);
  } else if (cmd == 0x22) {
    d.text += ": download " + obj + fmt(" = 0x%08X (size not indicated)", v);
    str(d, "kind", "download");
    num(d, "value", v);
  } else if (cmd == 0x80) {
    d.service = "SDO abort";
    d.text = fmt("SDO abort to node %d: %s: 0x%08X %s", node, obj.c_str(), v, co::abort_text(v));
    str(d, "kind", "abort");
    hex_field(d, "abort_code", v, 8);
    str(d, "abort", co::abort_text(v));
  } else {
    d.text +=
        fmt(": command 0x%02X (segmented or block transfer, not decoded) %s", cmd, obj.c_str());
    str(d, "kind", "not decoded");
  }
  return d;
}

Decoded pdo(const CanFrame& f) {
  const std::uint32_t fc = f.id & 0x780u;
  const int node = static_cast<int>(f.id & 0x7Fu);
  // 0x180 TPDO1, 0x200 RPDO1, 0x280 TPDO2, ... 0x500 RPDO4.
  const int number = static_cast<int>((fc - 0x180u) / 0x100u) + 1;
  const bool tpdo = ((fc - 0x180u) % 0x100u) == 0;
  Decoded d{fmt("%s%d", tpdo ? "TPDO" : "RPDO", number), node, false, {}, {}};
  d.text = fmt("%s node %d", d.service.c_str(), node);
  if (fc == co::cob::kTpdo1) {
    co::Tpdo1 t{};
    if (co::parse_tpdo1(f, static_cast<std::uint8_t>(node), t) != co::Parse::kOk)
      return malformed(d, f, "8");
    d.text += fmt(": position actual value %d, velocity actual value %d", t.position, t.velocity);
    num(d, "position_actual", t.position);
    num(d, "velocity_actual", t.velocity);
  } else if (fc == co::cob::kTpdo2) {
    std::uint16_t sw = 0;
    if (co::parse_tpdo2(f, static_cast<std::uint8_t>(node), sw) != co::Parse::kOk)
      return malformed(d, f, "2");
    d.text += ": statusword " + statusword_text(sw);
    num(d, "statusword", sw);
    str(d, "power_state", co::to_string(co::decode_statusword(sw)));
  } else if (fc == co::cob::kRpdo1) {
    if (f.len != 4) return malformed(d, f, "4");
    const std::uint16_t cw = get16(f, 0);
    const auto torque = static_cast<std::int16_t>(get16(f, 2));
    d.text += fmt(": controlword 0x%04X (%s), target torque %d per mille", cw,
                  co::controlword_command(cw), torque);
    num(d, "controlword", cw);
    str(d, "command", co::controlword_command(cw));
    num(d, "target_torque_per_mille", torque);
  } else {
    d.text += ": " + bytes(f.len) + " (not mapped by this master)";
  }
  return d;
}

std::string floats(const double* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += fmt(i == 0 ? "%.7g" : ", %.7g", v[i]);
  return s + "]";
}
std::string json_floats(const double* v, int n) {
  std::string s = floats(v, n);
  std::string out;
  for (char c : s)
    if (c != ' ') out += c;
  return out;
}

const char* reject_text(sp::Reject r) {
  switch (r) {
    case sp::Reject::kNone:
      return "ok";
    case sp::Reject::kLength:
      return "wrong length";
    case sp::Reject::kUnknown:
      return "bad field";
    case sp::Reject::kStale:
      return "stale";
    case sp::Reject::kJointCount:
      return "joint count";
    case sp::Reject::kNotSelected:
      return "not selected";
  }
  return "?";
}

Decoded sim(const CanFrame& f) {
  Decoded d{"sim", -1, false, "sim", {}};
  const int joints = f.len > 4 ? f.data[4] : 0;
  auto bad = [&](const char* what, sp::Reject r) {
    d.malformed = true;
    d.text = fmt("sim %s malformed: %s (", what, reject_text(r)) + bytes(f.len) + ")";
    return d;
  };
  switch (f.id) {
    case sp::kIdTorque: {
      std::uint32_t tick = 0;
      double tau[sp::kMaxJoints] = {};
      const sp::Reject r = sp::decode_torque(f, joints, tick, tau);
      if (r != sp::Reject::kNone) return bad("TORQUE", r);
      d.text = fmt("sim TORQUE tick %u, %d joints: torque_Nm %s", tick, joints,
                   floats(tau, joints).c_str());
      num(d, "tick", tick);
      d.fields.push_back({"torque_Nm", json_floats(tau, joints)});
      str(d, "command", "TORQUE");
      return d;
    }
    case sp::kIdState:
    case sp::kIdReset: {
      const char* what = f.id == sp::kIdState ? "STATE" : "RESET";
      sp::StateHeader h{};
      double q[sp::kMaxJoints] = {};
      double v[sp::kMaxJoints] = {};
      const sp::Reject r = sp::decode_state(f, joints, h, q, v);
      if (r != sp::Reject::kNone) return bad(what, r);
      const int first = h.part * sp::kJointsPerStateFrame;
      const int rest = h.joints - first;
      const int m = rest < sp::kJointsPerStateFrame ? rest : sp::kJointsPerStateFrame;
      d.text = fmt("sim %s %s %u, %d joints, part %d: q_rad %s qdot_rad_s %s%s", what,
                   f.id == sp::kIdState ? "tick" : "iteration", h.index, h.joints, h.part,
                   floats(q + first, m).c_str(), floats(v + first, m).c_str(),
                   (h.flags & sp::kStateFlagHeld) != 0 ? ", held" : "");
      str(d, "command", what);
      num(d, f.id == sp::kIdState ? "tick" : "iteration", h.index);
      num(d, "part", h.part);
      d.fields.push_back({"q_rad", json_floats(q + first, m)});
      d.fields.push_back({"qdot_rad_s", json_floats(v + first, m)});
      return d;
    }
    case sp::kIdSelect: {
      sp::Select sel{};
      const sp::Reject r = sp::decode_select(f, sel);
      if (r != sp::Reject::kNone) return bad("SELECT", r);
      d.text = fmt("sim SELECT %s, substeps %d, disturbance %.7g, period %.7g s",
                   sel.robot == sp::Robot::kSerialArm ? "serial arm" : "five-bar", sel.substeps,
                   sel.disturbance, sel.period_s);
      str(d, "command", "SELECT");
      return d;
    }
    case sp::kIdAck: {
      sp::Ack a{};
      const sp::Reject r = sp::decode_ack(f, a);
      if (r != sp::Reject::kNone) return bad("ACK", r);
      const char* st = a.status == 0   ? "ok"
                       : a.status == 1 ? "malformed"
                       : a.status == 2 ? "refused"
                                       : "?";
      d.text =
          fmt("sim ACK to 0x1%02X status %s, %d joints; rejected length %u, unknown %u, stale %u, "
              "joint count %u, before select/reset %u; ticks stepped %u",
              a.command, st, a.joints, a.rejected_length, a.rejected_unknown, a.rejected_stale,
              a.rejected_joints, a.rejected_not_selected, a.ticks_stepped);
      str(d, "command", "ACK");
      num(d, "status", a.status);
      num(d, "ticks_stepped", a.ticks_stepped);
      return d;
    }
    case sp::kIdHold:
    case sp::kIdQuery:
      d.text = f.id == sp::kIdHold ? "sim HOLD (safe stop)" : "sim QUERY";
      str(d, "command", f.id == sp::kIdHold ? "HOLD" : "QUERY");
      if (f.len != 0) return malformed(d, f, "0");
      return d;
    default:
      d.text = fmt("sim unknown command 0x%03X", f.id);
      d.malformed = true;
      return d;
  }
}

Decoded error_frame(const CanFrame& f) {
  const socketcan::ErrorInfo e = socketcan::decode_error(f);
  Decoded d{"error frame", -1, false, "error frame:", {}};
  std::string parts;
  auto add = [&](bool on, const std::string& what) {
    if (on) parts += (parts.empty() ? " " : ", ") + what;
  };
  add(e.tx_timeout, "TX timeout");
  add(e.lost_arbitration, fmt("lost arbitration at bit %u", e.arbitration_bit));
  add(e.controller, fmt("controller problem 0x%02X", e.controller_bits));
  add(e.protocol,
      fmt("protocol violation type 0x%02X location 0x%02X", e.protocol_type, e.protocol_location));
  add(e.transceiver, fmt("transceiver status 0x%02X", e.transceiver_status));
  add(e.no_ack, "no ACK");
  add(e.bus_off, "bus-off");
  add(e.bus_error, "bus error");
  add(e.restarted, "controller restarted");
  add(e.has_counters, fmt("error counters TX %u RX %u", e.tx_error_count, e.rx_error_count));
  d.text += parts.empty() ? fmt(" class 0x%08X", f.id) : parts;
  if (e.implies_state) {
    d.text += fmt(" (bus state: %s)", socketcan::to_string(e.state));
    str(d, "bus_state", socketcan::to_string(e.state));
  }
  hex_field(d, "error_class", f.id, 8);
  return d;
}

}  // namespace

Decoded decode_frame(const CanFrame& f) {
  if (f.is_error()) return error_frame(f);
  if (f.is_extended()) {
    return Decoded{"unknown",
                   -1,
                   false,
                   fmt("extended frame 0x%08X, ", f.id) + bytes(f.len) + " (not CANopen)",
                   {}};
  }
  if ((f.flags & hal::can_flag::kRemote) != 0) {
    Decoded d{"remote", -1, false, fmt("remote request 0x%03X, DLC %u", f.id, f.len), {}};
    if (f.id > co::cob::kHeartbeat && f.id <= co::cob::kHeartbeat + co::kMaxNodeId) {
      d.node = static_cast<int>(f.id - co::cob::kHeartbeat);
      d.text = fmt("node guarding request node %d", d.node);
    }
    return d;
  }
  if (f.id >= sp::kIdFirst && f.id <= sp::kIdLast) return sim(f);
  if (f.is_fd()) {
    return Decoded{"unknown",
                   -1,
                   false,
                   fmt("CAN FD frame 0x%03X, ", f.id) + bytes(f.len) + " (not CANopen)",
                   {}};
  }
  const std::uint32_t fc = f.id & 0x780u;
  const std::uint32_t node = f.id & 0x7Fu;
  if (f.id == co::cob::kNmt) return nmt(f);
  if (f.id == co::cob::kSync) return sync_frame(f);
  if (fc == co::cob::kEmcy && node != 0) return emcy(f);
  if (fc >= co::cob::kTpdo1 && fc <= 0x500u && node != 0) return pdo(f);
  if (fc == co::cob::kSdoTx && node != 0) return sdo_reply(f);
  if (fc == co::cob::kSdoRx && node != 0) return sdo_request(f);
  if (fc == co::cob::kHeartbeat && node != 0) return heartbeat(f);
  return Decoded{
      "unknown", -1, false, fmt("identifier 0x%03X, ", f.id) + bytes(f.len) + " (not decoded)", {}};
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      out += fmt("\\u%04x", c);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string text_line(const Record& r, const Decoded& d) {
  return fmt("(%010lld.%06u) ", static_cast<long long>(r.time_s), r.time_ns / 1000u) + r.iface +
         " " + format_frame(r.frame, r.len8_dlc) + "  " + d.text;
}

std::string json_line(const Record& r, const Decoded& d) {
  std::string s =
      fmt("{\"time_s\":%lld.%06u,\"iface\":", static_cast<long long>(r.time_s), r.time_ns / 1000u);
  s += json_string(r.iface);
  s += ",\"frame\":" + json_string(format_frame(r.frame, r.len8_dlc));
  s += fmt(",\"id\":%u,\"len\":%u,\"service\":", r.frame.id, r.frame.len) + json_string(d.service);
  if (d.node >= 0) s += fmt(",\"node\":%d", d.node);
  if (d.malformed) s += ",\"malformed\":true";
  for (const Field& f : d.fields) s += "," + json_string(f.key) + ":" + f.json;
  s += ",\"text\":" + json_string(d.text) + "}";
  return s;
}

}  // namespace aslpd::canlog
