// One CAN frame as CANopen (CiA 301) / CiA 402 text, the way this project's master uses the
// bus: NMT, SYNC, EMCY, heartbeat and boot-up, expedited SDO (index:subindex with the
// object's name, abort codes as text), the PDOs with the layout hal/cia402 configures
// (RPDO1 controlword + target torque, TPDO1 position + velocity actual, TPDO2 statusword
// with the CiA 402 state) and the sim-protocol frames 0x100-0x10F (docs/sim-protocol.md).
// Names and texts come from hal/cia402 (canopen.hpp, object_names.hpp) and the sim
// protocol's own decoders, so the tool and the master cannot disagree on a name.
// Used by `aslpd decode` (docs/decode.md).
//
// Cost: O(frame length) and a few small strings per frame; tool code, not for a tick path.
#pragma once

#include <bitset>
#include <string>
#include <vector>

#include "aslpd/canlog/candump_reader.hpp"
#include "aslpd/hal/can_frame.hpp"

namespace aslpd::canlog {

// A key and its value already written as JSON (a number, a quoted string or an array).
struct Field {
  std::string key;
  std::string json;
};

struct Decoded {
  std::string service;        // "NMT", "SYNC", "EMCY", "boot-up", "heartbeat", "SDO request",
                              // "SDO reply", "RPDO1".."RPDO4", "TPDO1".."TPDO4", "sim",
                              // "error frame", "remote", "unknown"
  int node = -1;              // the CANopen node the frame is from or for; -1: none / all
  bool malformed = false;     // the frame does not fit its service (length, command)
  std::string text;           // e.g. "TPDO2 node 1: statusword 0x1237 (operation enabled)"
  std::vector<Field> fields;  // the decoded values, for --json
};

[[nodiscard]] Decoded decode_frame(const hal::CanFrame& f);

// Node filter of `--nodes`: frames for no particular node (SYNC, NMT to all, sim protocol,
// error frames) always pass; node frames pass when their node is in the set.
using NodeSet = std::bitset<128>;
[[nodiscard]] inline bool passes(const Decoded& d, const NodeSet& nodes, bool filter) {
  return !filter || d.node < 0 || (d.node < 128 && nodes.test(static_cast<std::size_t>(d.node)));
}

// "(1700000000.123456) vcan0 701#00  boot-up node 1" (timestamp in us, as candump -L).
[[nodiscard]] std::string text_line(const Record& r, const Decoded& d);
// {"time_s":1700000000.123456,"iface":"vcan0","frame":"701#00","id":1793,...,"text":"..."}
[[nodiscard]] std::string json_line(const Record& r, const Decoded& d);
// A JSON string literal of s (quotes, backslash and control characters escaped).
[[nodiscard]] std::string json_string(const std::string& s);

}  // namespace aslpd::canlog
