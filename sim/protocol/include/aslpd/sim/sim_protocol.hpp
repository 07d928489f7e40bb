// The frame protocol between the sim backend (hal/sim) and the virtual plant
// process (sim/plant_server). Documented in docs/sim-protocol.md; this header
// is its single definition, used by both sides. Byte-level and OS-free, on the
// one CAN frame type (hal::CanFrame): every encoder makes an FD frame.
//
// CAN FD frames (up to 64 bytes; vcan carries them), 11-bit ids, every
// multi-byte field little-endian, every physical value IEEE-754 float32
// (resolution 2^-24 relative: 6e-8 rad at 1 rad, 6e-6 N m at 100 N m).
//
// Cost: encode/decode are O(n) byte copies, no allocation, no exceptions.
#pragma once

#include <cstddef>
#include <cstdint>

#include "aslpd/hal/can_frame.hpp"

namespace aslpd::simproto {

inline constexpr std::uint32_t kIdTorque = 0x100;  // controller -> plant, per tick
inline constexpr std::uint32_t kIdState = 0x101;   // plant -> controller, per tick
inline constexpr std::uint32_t kIdReset = 0x102;   // controller -> plant, per iteration
inline constexpr std::uint32_t kIdSelect = 0x103;  // controller -> plant, once
inline constexpr std::uint32_t kIdAck = 0x104;     // plant -> controller, reply to select/hold/query
inline constexpr std::uint32_t kIdHold = 0x105;    // controller -> plant: safe stop (brake)
inline constexpr std::uint32_t kIdQuery = 0x106;   // controller -> plant: counters please
inline constexpr std::uint32_t kIdFirst = 0x100;   // the protocol's id range: 0x100..0x10F
inline constexpr std::uint32_t kIdLast = 0x10F;

inline constexpr int kMaxJoints = 12;
inline constexpr int kJointsPerStateFrame = 7;  // 8 header + 7 x 2 x 4 = 64 bytes
inline constexpr std::size_t kMaxLen = hal::kCanMaxPayload;  // an FD frame's payload

enum class Robot : std::uint8_t { kSerialArm = 1, kFiveBar = 2 };

// Why a frame was refused. Never acted on, always counted.
enum class Reject : std::uint8_t {
  kNone = 0,
  kLength,        // length does not match what the header says
  kUnknown,       // id in the protocol range but not a known command, or a bad field
  kStale,         // tick/iteration index not the one expected (late, duplicate, future)
  kJointCount,    // torque set not for every joint of the plant (never completed from old values)
  kNotSelected,   // per-tick command before a plant was selected and reset
};

// Byte lengths (FD lengths are 0..8, 12, 16, 20, 24, 32, 48, 64: payloads are
// padded with zeros up to the next valid length; the header says the count).
std::uint8_t fd_length(std::size_t bytes);
std::uint8_t torque_len(int joints);
std::uint8_t state_len(int joints_in_frame);

// Torque: [u32 tick][u8 joints][u8 0][u16 0][f32 torque_Nm x joints]
hal::CanFrame encode_torque(std::uint32_t tick, const double* torque_Nm, int joints);
Reject decode_torque(const hal::CanFrame& f, int expected_joints, std::uint32_t& tick, double* torque_Nm);

// State (and the reset command, same layout): [u32 tick or iteration]
// [u8 joints total][u8 part][u16 flags][f32 q_rad x m][f32 qdot_rad_s x m],
// part p carrying joints 7p .. 7p + m - 1.
struct StateHeader {
  std::uint32_t index = 0;
  int joints = 0;
  int part = 0;
  std::uint16_t flags = 0;
};
inline constexpr std::uint16_t kStateFlagHeld = 0x0001;  // the plant is braked (safe stop)
int state_parts(int joints);
hal::CanFrame encode_state(std::uint32_t id, std::uint32_t index, const double* q_rad,
                   const double* qdot_rad_s, int joints, int part, std::uint16_t flags);
// Writes the part's joints into q_rad/qdot_rad_s at their joint positions.
Reject decode_state(const hal::CanFrame& f, int expected_joints, StateHeader& h, double* q_rad,
                    double* qdot_rad_s);

// Select: [u8 robot][u8 0][u16 substeps][f32 disturbance a][f32 period_s]
struct Select {
  Robot robot = Robot::kSerialArm;
  int substeps = 1;
  double disturbance = 1.0;
  double period_s = 0.0;
};
hal::CanFrame encode_select(const Select& s);
Reject decode_select(const hal::CanFrame& f, Select& s);

// Ack: [u8 to command (low byte of its id)][u8 status 0 ok][u8 joints][u8 0]
//      [u32 rejected_length][u32 rejected_unknown][u32 rejected_stale]
//      [u32 rejected_joints][u32 rejected_not_selected][u32 ticks_stepped]
struct Ack {
  std::uint8_t command = 0;
  std::uint8_t status = 0;
  int joints = 0;
  std::uint32_t rejected_length = 0;
  std::uint32_t rejected_unknown = 0;
  std::uint32_t rejected_stale = 0;
  std::uint32_t rejected_joints = 0;
  std::uint32_t rejected_not_selected = 0;
  std::uint32_t ticks_stepped = 0;
};
hal::CanFrame encode_ack(const Ack& a);
Reject decode_ack(const hal::CanFrame& f, Ack& a);

// Hold and query: no payload.
hal::CanFrame encode_hold();
hal::CanFrame encode_query();

}  // namespace aslpd::simproto
