// PdoPlan: where, per drive, the objects the master exchanges every SYNC sit in the frames.
// Our own layout (RPDO1 = 0x6040, 0x6071; TPDO1 = 0x6064, 0x606C; TPDO2 = 0x6041) is what the
// master writes; a drive with a fixed (read-only) mapping keeps its own, which the master
// reads back (pdo_setup.cpp) and follows: another order, another COB-ID, extra entries
// (skipped by their bit offset in a TPDO; in the RPDO only dummy entries, sent as zero).
// The plan is built once at bring-up; the tick path only reads it.
//
// Costs: plan_build / plan_locate are O(entries) (at most 8 per PDO), bring-up only.
// encode_rpdo / decode_tpdo are the tick path: O(8) byte moves plus O(1) shifts per object
// we use (the frame is read as one 64-bit little-endian word), no allocation, no branches
// on anything but the plan. For our own layout encode_rpdo gives the bytes rpdo1() gives.
#pragma once

#include <cstdint>

#include "aslpd/cia402/canopen.hpp"

namespace aslpd::cia402 {

inline constexpr int kMaxPdoEntries = 8;  // CiA 301: 8 entries (64 bits) per classic PDO

struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
};

// One PDO as the drive will send or expect it.
struct PdoLayout {
  std::uint32_t cob_id = 0;  // 11-bit CAN id (bit 31 "invalid" and the rest stripped)
  std::uint8_t type = 1;     // transmission type: 1 every SYNC, 254/255 event-driven
  std::uint8_t count = 0;
  PdoEntry entry[kMaxPdoEntries]{};
  std::uint8_t bytes = 0;    // frame length: the entries' bits rounded up to whole bytes
  bool fixed = false;        // read from a read-only mapping, not written by us
};

// Where one object we use sits: which PDO (0: RPDO1 / TPDO1, 1: TPDO2) and its bit offset.
struct PdoSlot {
  std::int8_t pdo = -1;      // -1: in no PDO
  std::uint8_t bit = 0;      // offset from bit 0 of byte 0 (CiA 301: entries packed LSB first)
  std::uint8_t bits = 0;
};

struct PdoPlan {
  PdoLayout rpdo{};          // RPDO1
  PdoLayout tpdo[2]{};       // TPDO1 (synchronous), TPDO2
  PdoSlot controlword{}, target_torque{};           // in rpdo
  PdoSlot brake{};  // 0x60FE:01 digital outputs in rpdo (brake_control: the brake bit, brake_pdo.cpp)
  PdoSlot position{}, velocity{}, statusword{};     // in tpdo[pdo]
  bool statusword_every_sync = false;  // the PDO carrying 0x6041 is synchronous
};

// Why a layout cannot be used (plan_locate's answer; kOk: usable).
enum class PlanProblem : std::uint8_t {
  kOk = 0,
  kMissing,          // a required object is in no PDO (`index`)
  kWrongSize,        // mapped with another length than its data type (`index`, `bits`)
  kForeignRpdoEntry, // the RPDO carries an object the master does not write (`index`)
  kNotInTpdo1,       // position / velocity only in TPDO2, which is not read every SYNC
};
struct PlanCheck {
  PlanProblem problem = PlanProblem::kOk;
  std::uint16_t index = 0;
  std::uint8_t bits = 0;
};

// Our layout for `node` (default COB-IDs 0x200/0x180/0x280 + node); TPDO2 type 1 if
// statusword_every_sync, else 255.
[[nodiscard]] PdoPlan default_plan(std::uint8_t node, bool statusword_every_sync) noexcept;
// Layout from `count` mapping entries (index << 16 | sub << 8 | bits), as read from or
// written to 0x1600 / 0x1A00 + k. False when count > 8 or the entries exceed 64 bits.
[[nodiscard]] bool layout_from_entries(const std::uint32_t* entries, int count, std::uint32_t cob_id,
                                       std::uint8_t type, bool fixed, PdoLayout& out) noexcept;
// Finds the objects we use in the plan's layouts and sets the slots; the first problem in
// the order RPDO, position, velocity (skipped with velocity_needed = false: the velocity is
// derived from position), statusword.
// brake_owned (brake_control): 0x60FE:01 (32 bits) in the RPDO is the master's brake bit
// (slot `brake`); otherwise it is an object the master would send as 0 ("released") every
// SYNC: kForeignRpdoEntry.
[[nodiscard]] PlanCheck plan_locate(PdoPlan& plan, bool velocity_needed, bool brake_owned = false) noexcept;
// Bits one cycle of this drive puts on the bus: RPDO1 + TPDO1 + TPDO2 when synchronous.
[[nodiscard]] int plan_bits_per_cycle(const PdoPlan& plan) noexcept;
// bus_load() (canopen.hpp) from the plans' frames instead of our fixed layout: SYNC + every
// drive's plan_bits_per_cycle, heartbeats amortised as there. Equal to bus_load() for
// default plans.
[[nodiscard]] BusLoad plan_bus_load(const PdoPlan* plans, int drives, double period_s,
                                    double bitrate_bps, double heartbeat_period_s) noexcept;

// Tick path. RPDO1 with the controlword and the target torque at the plan's slots (dummy and
// unused bits zero).
[[nodiscard]] Frame encode_rpdo(const PdoPlan& plan, std::uint16_t controlword,
                                std::int16_t target_torque_per_mille) noexcept;
// Which of the plan's TPDOs (0, 1) a frame is by its id; -1: none.
[[nodiscard]] int tpdo_of(const PdoPlan& plan, const Frame& f) noexcept;
// Decodes TPDO `k` of the plan (tpdo_of gave k): kWrongLength if the length is not the
// plan's. Sets what the PDO carries: position / velocity (has_feedback = it carries the
// position), statusword (has_statusword).
struct TpdoValues {
  std::int32_t position = 0;
  std::int32_t velocity = 0;
  std::uint16_t statusword = 0;
  bool has_feedback = false;
  bool has_velocity = false;
  bool has_statusword = false;
};
[[nodiscard]] Parse decode_tpdo(const PdoPlan& plan, int k, const Frame& f, TpdoValues& out) noexcept;

}  // namespace aslpd::cia402
