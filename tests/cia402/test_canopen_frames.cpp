// Every frame the master builds and parses, against bytes written out by hand from
// CiA 301 (NMT, SYNC, heartbeat, SDO, EMCY, PDO) and CiA 402 (controlword, statusword).
#include <gtest/gtest.h>

#include <cstring>
#include <initializer_list>
#include <string>

#include "aslpd/cia402/canopen.hpp"
#include "aslpd/cia402/cia402_hal.hpp"

namespace aslpd::cia402 {
namespace {

Frame raw(std::uint32_t id, std::initializer_list<int> bytes) {
  Frame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (int b : bytes) f.data[i++] = static_cast<std::uint8_t>(b);
  return f;
}

void expect_frame(const Frame& got, std::uint32_t id, std::initializer_list<int> bytes) {
  EXPECT_EQ(got.id, id);
  ASSERT_EQ(got.len, bytes.size());
  EXPECT_EQ(got.flags, 0);  // classic, 11-bit
  std::size_t i = 0;
  for (int b : bytes) {
    EXPECT_EQ(got.data[i], b) << "byte " << i;
    ++i;
  }
}

TEST(CanopenFrames, Nmt) {
  expect_frame(nmt(NmtCommand::kStart, 2), 0x000, {0x01, 0x02});
  expect_frame(nmt(NmtCommand::kStop, 1), 0x000, {0x02, 0x01});
  expect_frame(nmt(NmtCommand::kPreOperational, 0), 0x000, {0x80, 0x00});
  expect_frame(nmt(NmtCommand::kResetNode, 5), 0x000, {0x81, 0x05});
  expect_frame(nmt(NmtCommand::kResetCommunication, 0), 0x000, {0x82, 0x00});
}

TEST(CanopenFrames, SyncAndHeartbeat) {
  expect_frame(sync(), 0x080, {});
  expect_frame(heartbeat(127, NmtState::kOperational), 0x77F, {0x05});
  expect_frame(heartbeat(1, NmtState::kBootUp), 0x701, {0x00});
  std::uint8_t node = 0;
  NmtState st{};
  ASSERT_EQ(parse_heartbeat(raw(0x702, {0x7F}), node, st), Parse::kOk);
  EXPECT_EQ(node, 2);
  EXPECT_EQ(st, NmtState::kPreOperational);
  ASSERT_EQ(parse_heartbeat(raw(0x701, {0x00}), node, st), Parse::kOk);
  EXPECT_EQ(st, NmtState::kBootUp);
  ASSERT_EQ(parse_heartbeat(raw(0x703, {0x85}), node, st), Parse::kOk);  // toggle bit ignored
  EXPECT_EQ(st, NmtState::kOperational);
  EXPECT_EQ(parse_heartbeat(raw(0x702, {0x05, 0x00}), node, st), Parse::kWrongLength);
  EXPECT_EQ(parse_heartbeat(raw(0x700, {0x05}), node, st), Parse::kWrongId);  // node 0 does not exist
  EXPECT_EQ(parse_heartbeat(raw(0x602, {0x05}), node, st), Parse::kWrongId);
}

TEST(CanopenFrames, SdoExpeditedDownloadBySize) {
  // ccs=1, n=(4-size), e=1, s=1
  expect_frame(sdo_download(1, 0x6040, 0x00, 0x000F, 2), 0x601, {0x2B, 0x40, 0x60, 0x00, 0x0F, 0x00, 0x00, 0x00});
  expect_frame(sdo_download(2, 0x6060, 0x00, 10, 1), 0x602, {0x2F, 0x60, 0x60, 0x00, 0x0A, 0x00, 0x00, 0x00});
  expect_frame(sdo_download(1, 0x1400, 0x01, 0x80000201u, 4), 0x601, {0x23, 0x00, 0x14, 0x01, 0x01, 0x02, 0x00, 0x80});
  expect_frame(sdo_download(3, 0x2000, 0x07, 0x00ABCDEFu, 3), 0x603, {0x27, 0x00, 0x20, 0x07, 0xEF, 0xCD, 0xAB, 0x00});
  // 0x1016:1 = master 127 << 16 | 1000 ms
  expect_frame(sdo_download(2, 0x1016, 0x01, (127u << 16) | 1000u, 4), 0x602, {0x23, 0x16, 0x10, 0x01, 0xE8, 0x03, 0x7F, 0x00});
  // Bytes beyond the size are zero even when the value has more bits.
  expect_frame(sdo_download(1, 0x6060, 0x00, 0xFFFFFF0Au, 1), 0x601, {0x2F, 0x60, 0x60, 0x00, 0x0A, 0x00, 0x00, 0x00});
  EXPECT_EQ(sdo_download(1, 0x6060, 0, 1, 5).len, 0);  // no such expedited size
}

TEST(CanopenFrames, SdoUploadRequest) {
  expect_frame(sdo_upload(1, 0x6041, 0x00), 0x601, {0x40, 0x41, 0x60, 0x00, 0x00, 0x00, 0x00, 0x00});
  expect_frame(sdo_upload(127, 0x608F, 0x02), 0x67F, {0x40, 0x8F, 0x60, 0x02, 0x00, 0x00, 0x00, 0x00});
}

TEST(CanopenFrames, SdoReplies) {
  SdoReply r{};
  ASSERT_EQ(parse_sdo_reply(raw(0x581, {0x60, 0x40, 0x60, 0x00, 0, 0, 0, 0}), 1, r), Parse::kOk);
  EXPECT_EQ(r.kind, SdoReply::Kind::kDownloadOk);
  EXPECT_EQ(r.index, 0x6040);
  EXPECT_EQ(r.sub, 0);
  ASSERT_EQ(parse_sdo_reply(raw(0x581, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x12, 0xEE, 0xEE}), 1, r), Parse::kOk);
  EXPECT_EQ(r.kind, SdoReply::Kind::kUploadOk);
  EXPECT_EQ(r.size, 2);
  EXPECT_EQ(r.value, 0x1237u);  // bytes beyond the indicated size are ignored
  ASSERT_EQ(parse_sdo_reply(raw(0x582, {0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0}), 2, r), Parse::kOk);
  EXPECT_EQ(r.size, 1);
  EXPECT_EQ(r.value, 10u);
  ASSERT_EQ(parse_sdo_reply(raw(0x582, {0x47, 0x00, 0x20, 0x01, 0x01, 0x02, 0x03, 0x04}), 2, r), Parse::kOk);
  EXPECT_EQ(r.size, 3);
  EXPECT_EQ(r.value, 0x030201u);
  ASSERT_EQ(parse_sdo_reply(raw(0x581, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}), 1, r), Parse::kOk);
  EXPECT_EQ(r.size, 4);
  EXPECT_EQ(r.value, 0x00020192u);
  EXPECT_EQ(r.index, 0x1000);
  ASSERT_EQ(parse_sdo_reply(raw(0x581, {0x42, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00}), 1, r), Parse::kOk);
  EXPECT_EQ(r.size, 4);  // expedited, size not indicated
  // Abort: code in bytes 4..7, little endian.
  ASSERT_EQ(parse_sdo_reply(raw(0x582, {0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06}), 2, r), Parse::kOk);
  EXPECT_EQ(r.kind, SdoReply::Kind::kAbort);
  EXPECT_EQ(r.value, 0x06010002u);
  EXPECT_EQ(r.index, 0x6041);
  // Not ours / not expedited / wrong length.
  EXPECT_EQ(parse_sdo_reply(raw(0x582, {0x60, 0x40, 0x60, 0x00, 0, 0, 0, 0}), 1, r), Parse::kWrongId);
  EXPECT_EQ(parse_sdo_reply(raw(0x601, {0x60, 0x40, 0x60, 0x00, 0, 0, 0, 0}), 1, r), Parse::kWrongId);
  EXPECT_EQ(parse_sdo_reply(raw(0x581, {0x41, 0x00, 0x10, 0x00, 0x20, 0, 0, 0}), 1, r), Parse::kBadCommand);
  EXPECT_EQ(parse_sdo_reply(raw(0x581, {0x60, 0x40, 0x60, 0x00, 0, 0, 0}), 1, r), Parse::kWrongLength);
}

TEST(CanopenFrames, AbortCodesAsText) {
  EXPECT_STREQ(abort_text(0x06010002u), "attempt to write a read-only object");
  EXPECT_STREQ(abort_text(0x06020000u), "object does not exist in the object dictionary");
  EXPECT_STREQ(abort_text(0x06090011u), "sub-index does not exist");
  EXPECT_STREQ(abort_text(0x06070010u), "data type does not match, length of service parameter does not match");
  EXPECT_STREQ(abort_text(0x05040000u), "SDO protocol timed out");
  EXPECT_STREQ(abort_text(0x08000022u), "data cannot be transferred or stored because of the present device state");
  EXPECT_STREQ(abort_text(0x12345678u), "unknown abort code");
}

TEST(CanopenFrames, Emcy) {
  std::uint8_t node = 0;
  Emcy e{};
  ASSERT_EQ(parse_emcy(raw(0x081, {0x10, 0x23, 0x03, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE}), node, e), Parse::kOk);
  EXPECT_EQ(node, 1);
  EXPECT_EQ(e.code, 0x2310);
  EXPECT_EQ(e.error_register, 0x03);
  EXPECT_EQ(e.vendor[0], 0xAA);
  EXPECT_EQ(e.vendor[4], 0xEE);
  ASSERT_EQ(parse_emcy(raw(0x0FF, {0x50, 0x82, 0x11, 0, 0, 0, 0, 0}), node, e), Parse::kOk);
  EXPECT_EQ(node, 127);
  EXPECT_EQ(e.code, 0x8250);
  EXPECT_STREQ(emcy_text(0x8250), "RPDO timeout");
  EXPECT_STREQ(emcy_text(0x8130), "life guard error or heartbeat error");
  EXPECT_STREQ(emcy_text(0x2311), "current");  // by class
  EXPECT_EQ(parse_emcy(raw(0x080, {}), node, e), Parse::kWrongId);  // that is SYNC
  EXPECT_EQ(parse_emcy(raw(0x082, {0x10, 0x23, 0x03}), node, e), Parse::kWrongLength);
}

TEST(CanopenFrames, Pdos) {
  // RPDO1: controlword 0x000F, target torque -500 per mille (0xFE0C)
  expect_frame(rpdo1(1, 0x000F, -500), 0x201, {0x0F, 0x00, 0x0C, 0xFE});
  expect_frame(rpdo1(2, 0x0002, 0), 0x202, {0x02, 0x00, 0x00, 0x00});
  expect_frame(rpdo1(2, 0x000F, 32767), 0x202, {0x0F, 0x00, 0xFF, 0x7F});
  Tpdo1 t{};
  ASSERT_EQ(parse_tpdo1(raw(0x181, {0x00, 0x00, 0x10, 0x00, 0xFF, 0xFF, 0xFF, 0xFF}), 1, t), Parse::kOk);
  EXPECT_EQ(t.position, 1048576);
  EXPECT_EQ(t.velocity, -1);
  ASSERT_EQ(parse_tpdo1(raw(0x182, {0x18, 0xFC, 0xFF, 0xFF, 0x40, 0x42, 0x0F, 0x00}), 2, t), Parse::kOk);
  EXPECT_EQ(t.position, -1000);
  EXPECT_EQ(t.velocity, 1000000);
  EXPECT_EQ(parse_tpdo1(raw(0x181, {0, 0, 0, 0, 0, 0}), 1, t), Parse::kWrongLength);
  EXPECT_EQ(parse_tpdo1(raw(0x182, {0, 0, 0, 0, 0, 0, 0, 0}), 1, t), Parse::kWrongId);
  std::uint16_t sw = 0;
  ASSERT_EQ(parse_tpdo2(raw(0x281, {0x37, 0x12}), 1, sw), Parse::kOk);
  EXPECT_EQ(sw, 0x1237);
  EXPECT_EQ(parse_tpdo2(raw(0x281, {0x37}), 1, sw), Parse::kWrongLength);
  EXPECT_EQ(map_entry(0x6071, 0, 16), 0x60710010u);
  EXPECT_EQ(map_entry(0x6064, 0, 32), 0x60640020u);
  EXPECT_EQ(map_entry(0x608F, 2, 32), 0x608F0220u);
}

TEST(Cia402Statusword, EveryState) {
  struct Case { std::uint16_t sw; PowerState st; };
  const Case cases[] = {
      {0x0000, PowerState::kNotReadyToSwitchOn}, {0x0010, PowerState::kNotReadyToSwitchOn},
      {0x0040, PowerState::kSwitchOnDisabled},   {0x0250, PowerState::kSwitchOnDisabled},
      {0x0021, PowerState::kReadyToSwitchOn},    {0x0231, PowerState::kReadyToSwitchOn},
      {0x0023, PowerState::kSwitchedOn},         {0x0233, PowerState::kSwitchedOn},
      {0x0027, PowerState::kOperationEnabled},   {0x1237, PowerState::kOperationEnabled},
      {0x02B7, PowerState::kOperationEnabled},   // warning bit 7 set: still enabled
      {0x0007, PowerState::kQuickStopActive},    {0x0217, PowerState::kQuickStopActive},
      {0x000F, PowerState::kFaultReactionActive}, {0x021F, PowerState::kFaultReactionActive},
      {0x0008, PowerState::kFault},              {0x0288, PowerState::kFault},
      {0x0001, PowerState::kUnknown},            {0x0003, PowerState::kUnknown},
      {0x0060, PowerState::kSwitchOnDisabled},   // bit 5 is "don't care" there
  };
  for (const Case& c : cases) {
    EXPECT_EQ(decode_statusword(c.sw), c.st) << std::hex << c.sw;
  }
  EXPECT_STREQ(to_string(PowerState::kQuickStopActive), "quick stop active");
  EXPECT_EQ(controlword::kShutdown, 0x06);
  EXPECT_EQ(controlword::kSwitchOn, 0x07);
  EXPECT_EQ(controlword::kEnableOperation, 0x0F);
  EXPECT_EQ(controlword::kQuickStop, 0x02);
  EXPECT_EQ(controlword::kFaultReset, 0x80);
  EXPECT_EQ(kSupportsCstBit, 0x200u);
}

TEST(Cia402BusLoad, NumbersOfTheNote) {
  EXPECT_EQ(frame_bits(0), 55);
  EXPECT_EQ(frame_bits(4), 95);
  EXPECT_EQ(frame_bits(8), 135);
  const BusLoad ev = bus_load(2, false, 1e-3, 1e6, 0.0);
  EXPECT_EQ(ev.bits_per_cycle, 515);
  EXPECT_NEAR(ev.load, 0.515, 1e-12);
  EXPECT_NEAR(ev.max_rate_hz, 1e6 / 515.0, 1e-9);
  const BusLoad cyc = bus_load(2, true, 1e-3, 1e6, 0.0);
  EXPECT_EQ(cyc.bits_per_cycle, 55 + 2 * (95 + 135 + 75));  // 665 (note: 6 B + 4 B layout is the same 305 bits)
  EXPECT_EQ(bus_load(6, false, 1e-3, 1e6, 0.0).bits_per_cycle, 1435);
  // Heartbeats of 3 nodes every 100 ms: 3 x 65 bits / 0.1 s = 1950 bit/s on top.
  EXPECT_NEAR(bus_load(2, false, 1e-3, 1e6, 0.1).load, 0.515 + 1950.0 / 1e6, 1e-12);
}

TEST(Cia402Fault, MessageNamesDriveObjectAndCause) {
  Cia402Fault f{};
  f.error = Error::kSdoAbort;
  f.drive = 1;
  f.node = 2;
  f.index = 0x6041;
  f.sub = 0;
  f.write = true;
  f.abort_code = 0x06010002u;
  char buf[256];
  EXPECT_STREQ(format_fault(f, buf, sizeof buf),
               "drive 2 (node 2, joint 2): SDO abort 0x06010002 (attempt to write a read-only object) "
               "writing 0x6041:00");
  f = {};
  f.error = Error::kEmcy;
  f.drive = 0;
  f.node = 1;
  f.emcy_code = 0x2310;
  f.error_register = 0x03;
  f.tick = 2500;
  EXPECT_STREQ(format_fault(f, buf, sizeof buf),
               "drive 1 (node 1, joint 1): EMCY 0x2310 (continuous over-current (device output side)), "
               "error register 0x03, at tick 2500");
  f = {};
  f.error = Error::kStateTimeout;
  f.drive = 0;
  f.node = 5;
  f.state = PowerState::kSwitchOnDisabled;
  f.wanted = PowerState::kReadyToSwitchOn;
  f.statusword = 0x0240;
  EXPECT_STREQ(format_fault(f, buf, sizeof buf),
               "drive 1 (node 5, joint 1): power state machine stuck in 'switch on disabled' "
               "(statusword 0x0240) waiting for 'ready to switch on'");
}

}  // namespace
}  // namespace aslpd::cia402
