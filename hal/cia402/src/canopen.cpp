#include "aslpd/cia402/canopen.hpp"

namespace aslpd::cia402 {

namespace {

Frame make(std::uint32_t id, std::uint8_t len) noexcept {
  Frame f{};
  f.id = id;
  f.len = len;
  f.flags = 0;
  return f;
}

void put16(Frame& f, int at, std::uint16_t v) noexcept {
  f.data[static_cast<std::size_t>(at)] = static_cast<std::uint8_t>(v & 0xFFu);
  f.data[static_cast<std::size_t>(at + 1)] = static_cast<std::uint8_t>(v >> 8);
}
void put32(Frame& f, int at, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) {
    f.data[static_cast<std::size_t>(at + i)] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
  }
}
std::uint16_t get16(const Frame& f, int at) noexcept {
  return static_cast<std::uint16_t>(f.data[static_cast<std::size_t>(at)] |
                                    (f.data[static_cast<std::size_t>(at + 1)] << 8));
}
std::uint32_t get32(const Frame& f, int at) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= static_cast<std::uint32_t>(f.data[static_cast<std::size_t>(at + i)]) << (8 * i);
  }
  return v;
}
bool classic_std(const Frame& f) noexcept { return !f.is_fd() && !f.is_extended() && !f.is_error(); }

}  // namespace

const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::kBootUp: return "boot-up";
    case NmtState::kStopped: return "stopped";
    case NmtState::kOperational: return "operational";
    case NmtState::kPreOperational: return "pre-operational";
  }
  return "unknown NMT state";
}

Frame nmt(NmtCommand cmd, std::uint8_t node) noexcept {
  Frame f = make(cob::kNmt, 2);
  f.data[0] = static_cast<std::uint8_t>(cmd);
  f.data[1] = node;
  return f;
}

Frame sync() noexcept { return make(cob::kSync, 0); }

Frame heartbeat(std::uint8_t node, NmtState state) noexcept {
  Frame f = make(cob::kHeartbeat + node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

Frame sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                   std::uint8_t size) noexcept {
  if (size < 1 || size > 4) return make(cob::kSdoRx + node, 0);
  Frame f = make(cob::kSdoRx + node, 8);
  // ccs = 1, n = 4 - size, e = 1, s = 1: 0x23 | (n << 2)
  f.data[0] = static_cast<std::uint8_t>(0x23u | ((4u - size) << 2));
  put16(f, 1, index);
  f.data[3] = sub;
  const std::uint32_t mask = size == 4 ? 0xFFFFFFFFu : ((1u << (8u * size)) - 1u);
  put32(f, 4, value & mask);
  return f;
}

Frame sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept {
  Frame f = make(cob::kSdoRx + node, 8);
  f.data[0] = 0x40;
  put16(f, 1, index);
  f.data[3] = sub;
  return f;
}

Frame rpdo1(std::uint8_t node, std::uint16_t controlword, std::int16_t target_torque_per_mille) noexcept {
  Frame f = make(cob::kRpdo1 + node, 4);
  put16(f, 0, controlword);
  put16(f, 2, static_cast<std::uint16_t>(target_torque_per_mille));
  return f;
}

Parse parse_sdo_reply(const Frame& f, std::uint8_t node, SdoReply& out) noexcept {
  if (!classic_std(f) || f.id != cob::kSdoTx + node) return Parse::kWrongId;
  if (f.len != 8) return Parse::kWrongLength;
  const std::uint8_t cmd = f.data[0];
  out.index = get16(f, 1);
  out.sub = f.data[3];
  out.value = get32(f, 4);
  out.size = 0;
  if (cmd == 0x80) {
    out.kind = SdoReply::Kind::kAbort;
    return Parse::kOk;
  }
  if (cmd == 0x60) {
    out.kind = SdoReply::Kind::kDownloadOk;
    return Parse::kOk;
  }
  if ((cmd & 0xE0u) == 0x40u && (cmd & 0x02u) != 0) {  // scs = 2, expedited
    out.kind = SdoReply::Kind::kUploadOk;
    out.size = (cmd & 0x01u) != 0 ? static_cast<std::uint8_t>(4u - ((cmd >> 2) & 0x03u)) : 4;
    if (out.size < 4) out.value &= (1u << (8u * out.size)) - 1u;
    return Parse::kOk;
  }
  return Parse::kBadCommand;  // segmented or block transfer: not in our subset
}

Parse parse_heartbeat(const Frame& f, std::uint8_t& node, NmtState& state) noexcept {
  if (!classic_std(f) || f.id <= cob::kHeartbeat || f.id > cob::kHeartbeat + kMaxNodeId) {
    return Parse::kWrongId;
  }
  if (f.len != 1) return Parse::kWrongLength;
  node = static_cast<std::uint8_t>(f.id - cob::kHeartbeat);
  state = static_cast<NmtState>(f.data[0] & 0x7Fu);  // bit 7: toggle bit of node guarding
  return Parse::kOk;
}

Parse parse_emcy(const Frame& f, std::uint8_t& node, Emcy& out) noexcept {
  if (!classic_std(f) || f.id <= cob::kEmcy || f.id > cob::kEmcy + kMaxNodeId) return Parse::kWrongId;
  if (f.len != 8) return Parse::kWrongLength;
  node = static_cast<std::uint8_t>(f.id - cob::kEmcy);
  out.code = get16(f, 0);
  out.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) out.vendor[i] = f.data[static_cast<std::size_t>(3 + i)];
  return Parse::kOk;
}

Parse parse_tpdo1(const Frame& f, std::uint8_t node, Tpdo1& out) noexcept {
  if (!classic_std(f) || f.id != cob::kTpdo1 + node) return Parse::kWrongId;
  if (f.len != 8) return Parse::kWrongLength;
  out.position = static_cast<std::int32_t>(get32(f, 0));
  out.velocity = static_cast<std::int32_t>(get32(f, 4));
  return Parse::kOk;
}

Parse parse_tpdo2(const Frame& f, std::uint8_t node, std::uint16_t& sw) noexcept {
  if (!classic_std(f) || f.id != cob::kTpdo2 + node) return Parse::kWrongId;
  if (f.len != 2) return Parse::kWrongLength;
  sw = get16(f, 0);
  return Parse::kOk;
}

const char* abort_text(std::uint32_t code) noexcept {
  switch (code) {
    case 0x05030000u: return "toggle bit not alternated";
    case 0x05040000u: return "SDO protocol timed out";
    case 0x05040001u: return "client/server command specifier not valid or unknown";
    case 0x05040005u: return "out of memory";
    case 0x06010000u: return "unsupported access to an object";
    case 0x06010001u: return "attempt to read a write-only object";
    case 0x06010002u: return "attempt to write a read-only object";
    case 0x06020000u: return "object does not exist in the object dictionary";
    case 0x06040041u: return "object cannot be mapped to the PDO";
    case 0x06040042u: return "number and length of objects to be mapped exceed the PDO length";
    case 0x06040043u: return "general parameter incompatibility";
    case 0x06040047u: return "general internal incompatibility in the device";
    case 0x06060000u: return "access failed due to a hardware error";
    case 0x06070010u: return "data type does not match, length of service parameter does not match";
    case 0x06070012u: return "data type does not match, length of service parameter too high";
    case 0x06070013u: return "data type does not match, length of service parameter too low";
    case 0x06090011u: return "sub-index does not exist";
    case 0x06090030u: return "invalid value for parameter (download only)";
    case 0x06090031u: return "value of parameter written too high";
    case 0x06090032u: return "value of parameter written too low";
    case 0x08000000u: return "general error";
    case 0x08000020u: return "data cannot be transferred or stored to the application";
    case 0x08000021u: return "data cannot be transferred or stored because of local control";
    case 0x08000022u: return "data cannot be transferred or stored because of the present device state";
  }
  return "unknown abort code";
}

const char* emcy_text(std::uint16_t code) noexcept {
  switch (code) {
    case 0x0000: return "error reset or no error";
    case 0x2310: return "continuous over-current (device output side)";
    case 0x3210: return "DC link over-voltage";
    case 0x4210: return "excess temperature device";
    case 0x5530: return "data storage (non-volatile memory) error";
    case 0x7305: return "incremental sensor 1 fault";
    case 0x8110: return "CAN overrun (objects lost)";
    case 0x8120: return "CAN in error passive mode";
    case 0x8130: return "life guard error or heartbeat error";
    case 0x8140: return "recovered from bus off";
    case 0x8210: return "PDO not processed due to length error";
    case 0x8220: return "PDO length exceeded";
    case 0x8250: return "RPDO timeout";
    case 0x8611: return "following error";
    default: break;
  }
  switch (code & 0xF000u) {
    case 0x1000: return "generic error";
    case 0x2000: return "current";
    case 0x3000: return "voltage";
    case 0x4000: return "temperature";
    case 0x5000: return "device hardware";
    case 0x6000: return "device software";
    case 0x7000: return "additional modules";
    case 0x8000: return "monitoring";
    case 0x9000: return "external error";
    case 0xF000: return "additional functions";
    default: return "unknown emergency code";
  }
}

PowerState decode_statusword(std::uint16_t sw) noexcept {
  switch (sw & 0x4Fu) {
    case 0x00: return PowerState::kNotReadyToSwitchOn;
    case 0x40: return PowerState::kSwitchOnDisabled;
    case 0x0F: return PowerState::kFaultReactionActive;
    case 0x08: return PowerState::kFault;
    default: break;
  }
  switch (sw & 0x6Fu) {
    case 0x21: return PowerState::kReadyToSwitchOn;
    case 0x23: return PowerState::kSwitchedOn;
    case 0x27: return PowerState::kOperationEnabled;
    case 0x07: return PowerState::kQuickStopActive;
    default: break;
  }
  return PowerState::kUnknown;
}

const char* to_string(PowerState s) noexcept {
  switch (s) {
    case PowerState::kNotReadyToSwitchOn: return "not ready to switch on";
    case PowerState::kSwitchOnDisabled: return "switch on disabled";
    case PowerState::kReadyToSwitchOn: return "ready to switch on";
    case PowerState::kSwitchedOn: return "switched on";
    case PowerState::kOperationEnabled: return "operation enabled";
    case PowerState::kQuickStopActive: return "quick stop active";
    case PowerState::kFaultReactionActive: return "fault reaction active";
    case PowerState::kFault: return "fault";
    case PowerState::kUnknown: return "undefined statusword";
  }
  return "undefined statusword";
}

BusLoad bus_load(int drives, bool statusword_cyclic, double period_s, double bitrate_bps,
                 double heartbeat_period_s) noexcept {
  const int per_drive = frame_bits(4) + frame_bits(8) + (statusword_cyclic ? frame_bits(2) : 0);
  return finish_bus_load(frame_bits(0) + drives * per_drive, drives, period_s, bitrate_bps,
                         heartbeat_period_s);
}

BusLoad finish_bus_load(int bits_per_cycle, int drives, double period_s, double bitrate_bps,
                        double heartbeat_period_s) noexcept {
  BusLoad b{};
  b.bits_per_cycle = bits_per_cycle;
  b.cycle_bus_time_s = static_cast<double>(b.bits_per_cycle) / bitrate_bps;
  double bits_per_s = static_cast<double>(b.bits_per_cycle) / period_s;
  if (heartbeat_period_s > 0.0) {
    bits_per_s += static_cast<double>((drives + 1) * frame_bits(1)) / heartbeat_period_s;
  }
  b.load = bits_per_s / bitrate_bps;
  b.max_rate_hz = 1.0 / b.cycle_bus_time_s;
  return b;
}

}  // namespace aslpd::cia402
