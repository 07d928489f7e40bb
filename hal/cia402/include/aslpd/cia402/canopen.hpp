// CANopen (CiA 301) and CiA 402 frames the master builds and parses: pure functions
// over hal::CanFrame (plain data, no Linux header). Classic CAN, 11-bit ids, little
// endian. The identifiers, commands and state words are those of CiA 301 / CiA 402 (see
// /work/shared/notes/can-protocols.md for the summary the unit tests were written from).
//
// Costs: every function is O(8) byte moves on a caller's Frame; nothing allocates, nothing
// throws, no syscalls. Text functions return static strings.
#pragma once

#include <cstdint>

#include "aslpd/hal/can_frame.hpp"

namespace aslpd::cia402 {

// The CANopen layer's short name for the one CAN frame type.
using Frame = hal::CanFrame;

inline constexpr std::uint8_t kMaxNodeId = 127;

// COB-ID bases (function code << 7); add the node id.
namespace cob {
inline constexpr std::uint32_t kNmt = 0x000;
inline constexpr std::uint32_t kSync = 0x080;
inline constexpr std::uint32_t kEmcy = 0x080;
inline constexpr std::uint32_t kTpdo1 = 0x180;
inline constexpr std::uint32_t kRpdo1 = 0x200;
inline constexpr std::uint32_t kTpdo2 = 0x280;
inline constexpr std::uint32_t kSdoTx = 0x580;  // server (drive) -> client (master)
inline constexpr std::uint32_t kSdoRx = 0x600;  // client -> server
inline constexpr std::uint32_t kHeartbeat = 0x700;
inline constexpr std::uint32_t kPdoInvalid = 0x80000000u;  // bit 31 of a PDO COB-ID entry
}  // namespace cob

enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};

enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
[[nodiscard]] const char* to_string(NmtState s) noexcept;

// Builders (node 0 in nmt() = all nodes).
[[nodiscard]] Frame nmt(NmtCommand cmd, std::uint8_t node) noexcept;
[[nodiscard]] Frame sync() noexcept;  // DLC 0 (0x1019 = 0: no counter)
[[nodiscard]] Frame heartbeat(std::uint8_t node, NmtState state) noexcept;
// Expedited download of `size` (1, 2, 3 or 4) bytes: command 0x2F/0x2B/0x27/0x23.
// Any other size is a programming error: the frame gets len 0 (never a valid request).
[[nodiscard]] Frame sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t sub,
                                 std::uint32_t value, std::uint8_t size) noexcept;
[[nodiscard]] Frame sdo_upload(std::uint8_t node, std::uint16_t index, std::uint8_t sub) noexcept;
// RPDO1 as this master maps it: controlword (0x6040, u16) then target torque (0x6071, i16).
[[nodiscard]] Frame rpdo1(std::uint8_t node, std::uint16_t controlword,
                          std::int16_t target_torque_per_mille) noexcept;

enum class Parse : std::uint8_t {
  kOk = 0,
  kWrongId = 1,      // not this service / not this node
  kWrongLength = 2,  // DLC does not match the service
  kBadCommand = 3,   // SDO command specifier we do not handle (segmented, block)
  kMismatch = 4,     // SDO reply for another index:subindex than asked
};

struct SdoReply {
  enum class Kind : std::uint8_t { kDownloadOk, kUploadOk, kAbort };
  Kind kind = Kind::kAbort;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;   // upload: the data, zero-extended; abort: the abort code
  std::uint8_t size = 0;     // upload: bytes indicated (1..4; 4 when the size bit is clear)
};
// Parses an SDO server reply from `node` (0x580 + node, DLC 8).
[[nodiscard]] Parse parse_sdo_reply(const Frame& f, std::uint8_t node, SdoReply& out) noexcept;

// Heartbeat / boot-up 0x700 + n, DLC 1. Node 1..127 from the id.
[[nodiscard]] Parse parse_heartbeat(const Frame& f, std::uint8_t& node, NmtState& state) noexcept;

struct Emcy {
  std::uint16_t code = 0;           // 0x0000: error reset / no error
  std::uint8_t error_register = 0;  // copy of 0x1001
  std::uint8_t vendor[5]{};
};
// EMCY 0x080 + n (n 1..127), DLC 8.
[[nodiscard]] Parse parse_emcy(const Frame& f, std::uint8_t& node, Emcy& out) noexcept;

// TPDO1 as this master maps it: position actual (0x6064, i32), velocity actual (0x606C, i32).
struct Tpdo1 {
  std::int32_t position = 0;
  std::int32_t velocity = 0;
};
[[nodiscard]] Parse parse_tpdo1(const Frame& f, std::uint8_t node, Tpdo1& out) noexcept;
// TPDO2: statusword (0x6041, u16).
[[nodiscard]] Parse parse_tpdo2(const Frame& f, std::uint8_t node, std::uint16_t& statusword) noexcept;

// SDO abort codes (CiA 301 table 22) as text; "unknown abort code" otherwise.
[[nodiscard]] const char* abort_text(std::uint32_t code) noexcept;
// EMCY error codes (CiA 301 / CiA 402 classes) as text; by class when not listed.
[[nodiscard]] const char* emcy_text(std::uint16_t code) noexcept;

namespace abort_code {
inline constexpr std::uint32_t kTimeout = 0x05040000u;
inline constexpr std::uint32_t kBadCommand = 0x05040001u;
inline constexpr std::uint32_t kUnsupportedAccess = 0x06010000u;
inline constexpr std::uint32_t kWriteOnly = 0x06010001u;
inline constexpr std::uint32_t kReadOnly = 0x06010002u;
inline constexpr std::uint32_t kNoObject = 0x06020000u;
inline constexpr std::uint32_t kNotMappable = 0x06040041u;
inline constexpr std::uint32_t kMappingTooLong = 0x06040042u;
inline constexpr std::uint32_t kLengthMismatch = 0x06070010u;
inline constexpr std::uint32_t kNoSubindex = 0x06090011u;
inline constexpr std::uint32_t kValueRange = 0x06090030u;
inline constexpr std::uint32_t kGeneral = 0x08000000u;
inline constexpr std::uint32_t kCannotStore = 0x08000020u;
inline constexpr std::uint32_t kDeviceState = 0x08000022u;
}  // namespace abort_code

// ---- CiA 402 ----
namespace controlword {
inline constexpr std::uint16_t kDisableVoltage = 0x0000;
inline constexpr std::uint16_t kQuickStop = 0x0002;
inline constexpr std::uint16_t kShutdown = 0x0006;
inline constexpr std::uint16_t kSwitchOn = 0x0007;  // also "disable operation" from enabled
inline constexpr std::uint16_t kEnableOperation = 0x000F;
inline constexpr std::uint16_t kFaultReset = 0x0080;  // acts on the rising edge of bit 7
}  // namespace controlword

enum class PowerState : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
  kUnknown,  // a bit pattern CiA 402 does not define
};
// Decodes the statusword 0x6041 (bits 0-3, 5, 6; the rest is ignored).
[[nodiscard]] PowerState decode_statusword(std::uint16_t sw) noexcept;
[[nodiscard]] const char* to_string(PowerState s) noexcept;
namespace statusword {
inline constexpr std::uint16_t kWarning = 0x0080;        // bit 7
inline constexpr std::uint16_t kRemote = 0x0200;         // bit 9
inline constexpr std::uint16_t kFollowsCommand = 0x1000; // bit 12 in the cyclic modes
}  // namespace statusword

inline constexpr std::int8_t kModeCst = 10;
inline constexpr std::uint32_t kSupportsCstBit = 1u << (kModeCst - 1);  // 0x6502 bit 9

// One PDO mapping entry: index << 16 | sub << 8 | bits.
[[nodiscard]] constexpr std::uint32_t map_entry(std::uint16_t index, std::uint8_t sub,
                                                std::uint8_t bits) noexcept {
  return (static_cast<std::uint32_t>(index) << 16) | (static_cast<std::uint32_t>(sub) << 8) | bits;
}

// ---- bus load (classic CAN, 11-bit ids, worst-case bit stuffing, 3-bit interframe space) ----
[[nodiscard]] constexpr int frame_bits(int data_bytes) noexcept { return 55 + 10 * data_bytes; }

struct BusLoad {
  int bits_per_cycle = 0;     // SYNC + every drive's cyclic PDOs
  double cycle_bus_time_s = 0.0;
  double load = 0.0;          // share of the bus, cyclic frames plus amortised heartbeats
  double max_rate_hz = 0.0;   // the rate at which the cyclic frames alone fill the bus
};
// drives: joint count; statusword_cyclic: TPDO2 (2 bytes) every SYNC as well.
// heartbeat_period_s > 0 amortises one 1-byte heartbeat per node (drives + master) per period.
[[nodiscard]] BusLoad bus_load(int drives, bool statusword_cyclic, double period_s,
                               double bitrate_bps, double heartbeat_period_s) noexcept;
// The common tail of bus_load() and plan_bus_load() (pdo_plan.hpp): the load of
// bits_per_cycle every period_s plus the heartbeats amortised as above, at bitrate_bps.
[[nodiscard]] BusLoad finish_bus_load(int bits_per_cycle, int drives, double period_s,
                                      double bitrate_bps, double heartbeat_period_s) noexcept;

}  // namespace aslpd::cia402
