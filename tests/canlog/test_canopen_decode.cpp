// The CANopen decoder (tools/canlog) by candump lines written by hand from CiA 301 / CiA 402
// and docs/sim-protocol.md, each with the text a reader expects, written out by hand too.
#include <gtest/gtest.h>

#include <string>

#include "aslpd/canlog/candump_reader.hpp"
#include "aslpd/canlog/canopen_decode.hpp"

namespace aslpd::canlog {
namespace {

struct Case {
  const char* frame;  // candump syntax after the interface name
  const char* service;
  int node;
  const char* text;
};

Decoded decode(const std::string& frame, Record& r) {
  ParseError e;
  EXPECT_TRUE(parse_line("(1700000000.000100) vcan0 " + frame, r, e)) << frame << ": " << e.message;
  return decode_frame(r.frame);
}

TEST(CanopenDecode, EveryServiceOurMasterAndDrivesUse) {
  const Case cases[] = {
      // NMT: [command specifier, node]
      {"000#8200", "NMT", -1, "NMT reset communication all nodes"},
      {"000#0102", "NMT", 2, "NMT start node 2"},
      {"000#0201", "NMT", 1, "NMT stop node 1"},
      {"000#8001", "NMT", 1, "NMT enter pre-operational node 1"},
      {"000#8101", "NMT", 1, "NMT reset node node 1"},
      {"080#", "SYNC", -1, "SYNC"},
      {"080#05", "SYNC", -1, "SYNC counter 5"},
      // EMCY: u16 code LE, error register, 5 vendor bytes
      {"081#1023030000000000", "EMCY", 1,
       "EMCY node 1: 0x2310 continuous over-current (device output side), error register 0x03 "
       "(generic, current)"},
      {"082#5082110000000000", "EMCY", 2,
       "EMCY node 2: 0x8250 RPDO timeout, error register 0x11 (generic, communication)"},
      {"082#3081110102030405", "EMCY", 2,
       "EMCY node 2: 0x8130 life guard error or heartbeat error, error register 0x11 (generic, "
       "communication), vendor data 01 02 03 04 05"},
      {"081#0000000000000000", "EMCY", 1,
       "EMCY node 1: 0x0000 error reset or no error, error register 0x00"},
      // Heartbeat / boot-up 0x700 + n
      {"701#00", "boot-up", 1, "boot-up node 1"},
      {"702#05", "heartbeat", 2, "heartbeat node 2: operational"},
      {"77F#7F", "heartbeat", 127, "heartbeat node 127: pre-operational"},
      {"701#04", "heartbeat", 1, "heartbeat node 1: stopped"},
      {"701#85", "heartbeat", 1, "heartbeat node 1: operational (toggle bit set)"},
      // SDO, expedited: [cmd][index LE][sub][4 data bytes]
      {"601#4000100000000000", "SDO request", 1,
       "SDO request node 1: upload 0x1000:00 (device type)"},
      {"581#4300100092010200", "SDO reply", 1,
       "SDO reply node 1: upload 0x1000:00 (device type) = 0x00020192 (131474)"},
      {"581#4B41600040020000", "SDO reply", 1,
       "SDO reply node 1: upload 0x6041:00 (statusword) = 0x0240 (576)"},
      {"581#4F6160000A000000", "SDO reply", 1,
       "SDO reply node 1: upload 0x6061:00 (modes of operation display) = 0x0A (10)"},
      {"601#2B40600006000000", "SDO request", 1,
       "SDO request node 1: download 0x6040:00 (controlword) = 0x0006 (6) shutdown"},
      {"602#2F6060000A000000", "SDO request", 2,
       "SDO request node 2: download 0x6060:00 (modes of operation) = 0x0A (10)"},
      {"601#2B001405F4010000", "SDO request", 1,
       "SDO request node 1: download 0x1400:05 (RPDO communication parameter, event timer) = "
       "0x01F4 (500)"},
      {"601#23001A0110004060", "SDO request", 1,
       "SDO request node 1: download 0x1A00:01 (TPDO mapping parameter, mapped object 1) = "
       "0x60400010 (1614807056)"},
      {"601#23002F010000803F", "SDO request", 1,
       "SDO request node 1: download 0x2F00:01 (virtual plant simulation reset, initial position "
       "(REAL32 rad)) = 0x3F800000 (1 as REAL32)"},
      {"581#6040600000000000", "SDO reply", 1,
       "SDO reply node 1: download ok 0x6040:00 (controlword)"},
      {"582#8072600020000008", "SDO abort", 2,
       "SDO abort from node 2: 0x6072:00 (max torque): 0x08000020 data cannot be transferred or "
       "stored to the application"},
      {"581#8034120000000206", "SDO abort", 1,
       "SDO abort from node 1: 0x1234:00: 0x06020000 object does not exist in the object "
       "dictionary"},
      {"601#8041600000000405", "SDO abort", 1,
       "SDO abort to node 1: 0x6041:00 (statusword): 0x05040000 SDO protocol timed out"},
      {"581#4108100004000000", "SDO reply", 1,
       "SDO reply node 1: command 0x41 (segmented or block transfer, not decoded) 0x1008:00"},
      // PDOs as our master maps them
      {"181#00001000FFFFFFFF", "TPDO1", 1,
       "TPDO1 node 1: position actual value 1048576, velocity actual value -1"},
      {"282#3712", "TPDO2", 2, "TPDO2 node 2: statusword 0x1237 (operation enabled)"},
      {"281#0802", "TPDO2", 1, "TPDO2 node 1: statusword 0x0208 (fault)"},
      {"281#4002", "TPDO2", 1, "TPDO2 node 1: statusword 0x0240 (switch on disabled)"},
      {"281#A102", "TPDO2", 1, "TPDO2 node 1: statusword 0x02A1 (ready to switch on, warning)"},
      {"201#0F000C00", "RPDO1", 1,
       "RPDO1 node 1: controlword 0x000F (enable operation), target torque 12 per mille"},
      {"202#0200F6FF", "RPDO1", 2,
       "RPDO1 node 2: controlword 0x0002 (quick stop), target torque -10 per mille"},
      {"201#80000000", "RPDO1", 1,
       "RPDO1 node 1: controlword 0x0080 (fault reset), target torque 0 per mille"},
      {"201#07000000", "RPDO1", 1,
       "RPDO1 node 1: controlword 0x0007 (switch on / disable operation), target torque 0 per "
       "mille"},
      {"201#00000000", "RPDO1", 1,
       "RPDO1 node 1: controlword 0x0000 (disable voltage), target torque 0 per mille"},
      {"381#00", "TPDO3", 1, "TPDO3 node 1: 1 byte (not mapped by this master)"},
      {"501#0000", "RPDO4", 1, "RPDO4 node 1: 2 bytes (not mapped by this master)"},
      // Frames that do not fit their service
      {"181#0000", "TPDO1", 1, "TPDO1 node 1 malformed: 2 bytes (expected 8)"},
      {"081#1023", "EMCY", 1, "EMCY node 1 malformed: 2 bytes (expected 8)"},
      {"000#01", "NMT", -1, "NMT malformed: 1 byte (expected 2)"},
      {"000#5501", "NMT", 1, "NMT unknown command 0x55 node 1"},
      {"000#01C8", "NMT", -1, "NMT start node 200 (node id above 127)"},
      {"701#12", "heartbeat", 1, "heartbeat node 1: unknown NMT state 0x12"},
      // The sim protocol (CAN FD): TORQUE tick 5, 2 joints, 1.5 and -2.25 N m as float32 LE
      {"100##005000000020000000000C03F000010C0", "sim", -1,
       "sim TORQUE tick 5, 2 joints: torque_Nm [1.5, -2.25]"},
      // STATE tick 7, 2 joints, part 0, flags 1 (held): q 1.0, 0.5; qdot 0, -1
      {"101##007000000020001000000803F0000003F00000000000080BF", "sim", -1,
       "sim STATE tick 7, 2 joints, part 0: q_rad [1, 0.5] qdot_rad_s [0, -1], held"},
      {"105##0", "sim", -1, "sim HOLD (safe stop)"},
      {"106##0", "sim", -1, "sim QUERY"},
      {"100##005000000", "sim", -1, "sim TORQUE malformed: wrong length (4 bytes)"},
      // Error frames (linux/can/error.h), remote, extended, unknown
      {"20000040#0000000000000000", "error frame", -1, "error frame: bus-off (bus state: bus-off)"},
      {"20000004#0020000000000000", "error frame", -1,
       "error frame: controller problem 0x20 (bus state: error-passive)"},
      {"701#R", "remote", 1, "node guarding request node 1"},
      {"18FF0001#00", "unknown", -1, "extended frame 0x18FF0001, 1 byte (not CANopen)"},
      {"7E5#00", "unknown", -1, "identifier 0x7E5, 1 byte (not decoded)"},
  };
  for (const Case& c : cases) {
    Record r;
    const Decoded d = decode(c.frame, r);
    EXPECT_EQ(d.text, c.text) << c.frame;
    EXPECT_EQ(d.service, c.service) << c.frame;
    EXPECT_EQ(d.node, c.node) << c.frame;
  }
}

TEST(CanopenDecode, MalformedFramesAreFlagged) {
  for (const char* frame :
       {"181#0000", "081#1023", "000#01", "000#5501", "000#01C8", "701#12", "100##005000000"}) {
    Record r;
    EXPECT_TRUE(decode(frame, r).malformed) << frame;
  }
  Record r;
  EXPECT_FALSE(decode("282#3712", r).malformed);
}

TEST(CanopenDecode, TextAndJsonLines) {
  Record r;
  const Decoded d = decode("282#3712", r);
  EXPECT_EQ(
      text_line(r, d),
      "(1700000000.000100) vcan0 282#3712  TPDO2 node 2: statusword 0x1237 (operation enabled)");
  EXPECT_EQ(
      json_line(r, d),
      "{\"time_s\":1700000000.000100,\"iface\":\"vcan0\",\"frame\":\"282#3712\",\"id\":642,"
      "\"len\":2,\"service\":\"TPDO2\",\"node\":2,\"statusword\":4663,\"power_state\":"
      "\"operation enabled\",\"text\":\"TPDO2 node 2: statusword 0x1237 (operation enabled)\"}");
  const Decoded a = decode("582#8072600020000008", r);
  EXPECT_EQ(json_line(r, a),
            "{\"time_s\":1700000000.000100,\"iface\":\"vcan0\",\"frame\":\"582#8072600020000008\","
            "\"id\":1410,\"len\":8,\"service\":\"SDO abort\",\"node\":2,\"index\":\"0x6072\","
            "\"sub\":0,\"object\":\"max torque\",\"kind\":\"abort\",\"abort_code\":\"0x08000020\","
            "\"abort\":\"data cannot be transferred or stored to the application\",\"text\":\"SDO "
            "abort from node 2: 0x6072:00 (max torque): 0x08000020 data cannot be transferred or "
            "stored to the application\"}");
  EXPECT_EQ(json_string("a\"b\\c\n"), "\"a\\\"b\\\\c\\u000a\"");
}

TEST(CanopenDecode, NodeFilter) {
  NodeSet nodes;
  nodes.set(2);
  Record r;
  EXPECT_TRUE(passes(decode("282#3712", r), nodes, true));
  EXPECT_FALSE(passes(decode("281#3712", r), nodes, true));
  EXPECT_TRUE(passes(decode("080#", r), nodes, true));       // SYNC: no node
  EXPECT_TRUE(passes(decode("000#8200", r), nodes, true));   // NMT to all
  EXPECT_FALSE(passes(decode("000#0101", r), nodes, true));  // NMT to node 1
  EXPECT_TRUE(passes(decode("281#3712", r), nodes, false));  // no --nodes
}

}  // namespace
}  // namespace aslpd::canlog
