// Cia402Hal: the HAL over CANopen (CiA 301) to CiA 402 servo drives in cyclic synchronous
// torque mode (CST, mode 10), one drive per joint, all on one bus (one hal::CanBus object per
// interface: a second bus is a second Cia402Hal later).
//
// Lifecycle:
//  configure(period): checks the configuration (node ids, scales, limits) and the bus load
//    of the PDO layout at this rate (refused above max_bus_load); no bus traffic.
//  activate(): bring-up: NMT reset communication to each of our nodes (never the broadcast:
//    other nodes may share the bus), wait for every boot-up (boot_timeout_s per drive), then
//    every drive is checked before any is configured (drive_checks.cpp): device type, 0x6502
//    (CST supported?), the scale 0x6076/0x608F/0x6091 against the configuration within 0.1 %
//    (kScaleMismatch) or taken from the drive (scale_from_drive), the velocity unit 0x60A9 where
//    present (rpm etc. decoded and compared the same way), which PDOs exist. Then per
//    drive over SDO (expedited, per-drive timeout and retries): PDO configuration in the order CiA 301 requires (invalidate COB-ID, sub0 = 0,
//    entries, sub0 = count, validate; a read-only mapping is read back and followed through
//    the drive's PdoPlan, pdo_setup.cpp; TPDO2 type 255 refused -> type 1, noted; the bus
//    load re-checked from the plans), RPDO1 = controlword + target torque (sync, event
//    timer = rpdo_timeout), TPDO1 = position + velocity actual (sync, type 1), TPDO2 =
//    statusword (event-driven, type 255, by default: it changes rarely, and sending it every
//    SYNC costs 75 bits per drive per cycle), unused PDOs that exist invalidated, 0x1006 /
//    0x60C2 = the period, 0x6072 / 0x6080 (absent: 0x607F) from the limits, the fault
//    reactions 0x605A / 0x605B / 0x605C / 0x605E and 0x1007 (drive_options.cpp), 0x6007,
//    0x1016 (consume our
//    heartbeat), 0x1017 (produce theirs); optional objects absent are skipped with a note
//    (notes()), read-only ones must already hold our value; NMT start; then the power state machine over SDO:
//    fault reset only with clear_faults (a drive in Fault at bring-up is otherwise refused
//    before any drive is configured, fault_report.cpp), mode 10, shutdown -> switch on -> (preload) -> enable operation,
//    each step checked through 0x6041 within state_timeout_s, and 0x6061 == 10 at the end.
//    Preload: before "enable operation" the master reads every drive's position (0x6064),
//    asks the gravity model (set_gravity_model) for the holding torque there and writes it
//    to 0x6071, so the power stage comes on holding the arm instead of letting it drop
//    (without a model: 0, the old behaviour, fine only for an arm without gravity load).
//  prepare_iteration(q0, q0'): takes the bus back from the holder (hold()), sends the SYNC
//    the last RPDOs are owed, waits (tpdo_timeout_s) for its TPDOs; for the virtual plant
//    writes the simulation-only object 0x2F00 (initial state; reset). Sends no SYNC 0: the
//    iteration's first read_state(0) does. (A real arm needs a return move: docs/cia402.md.)
//  The cycle (issue 20, master/cycle.hpp, cycle.cpp): read_state(k) sends SYNC k at the start
//    of cycle k (the executive calls it on waking at the absolute deadline; stamped with the
//    bus clock just before the send), the master heartbeat when due right after it, then
//    waits until SYNC k + tpdo_window_s for TPDO1 of SYNC k from every drive. The window
//    passed without them: kOk with sample_tick = the last complete tick (stale; the executive
//    refuses it), counted (stale_cycles, tpdo_late); stale_limit_cycles in a row: kTpdoTimeout
//    and every later command refused until prepare_iteration. A TPDO of an earlier SYNC still
//    queued when the next SYNC is due is dropped and counted (tpdo_late_dropped), never taken
//    for the new SYNC's. EMCY, a statusword leaving "operation enabled", a boot-up, a lost
//    heartbeat, frames of a wrong length on a drive's ids, a position step no arm can make in
//    one period, a pause of our own loop longer than the drives' RPDO deadline (SIGSTOP, a
//    host stall: the drives have stopped by themselves, so the loop must not resume) -> fault.
//  write_torque(k, T): scales T to per mille of rated torque (round to nearest), checks it
//    against the configured limit (refuses, never clips silently), sends RPDO1 per drive and
//    nothing else; the drives latch it at SYNC k+1 (the one-period delay of synchronous
//    PDOs). The RPDO margin (SYNC k + period - after the last send) is kept (min, < 0 count).
//    Frames as the drives see them are the same as before issue 20 (RPDOs of k, SYNC k+1).
//  hold() (opt-in, between iterations): the holder thread keeps SYNC + holding RPDOs on the
//    grid until prepare_iteration / request_safe_stop / deactivate take the bus back.
//  request_safe_stop(): RPDO1 with each drive's configured reaction (quick stop, whose
//    behaviour the drive's 0x605A option code sets, or disable voltage: the drive's brake
//    logic then holds the arm) and a SYNC at once, so it acts at the next SYNC (within one
//    to two cycles of the fault); then waits (bounded) for each drive's statusword to
//    confirm, and falls back to an SDO write of 0x6040. Never "zero torque": a vertical arm
//    falls. Safe Torque Off is the drive hardware's job (wired STO input), not the bus's.
//  deactivate(): orderly shutdown: the safe-stop reaction, disable voltage, NMT stop.
//
// Rooms (members by value, include/aslpd/cia402/master/, each with its costs): Link (the
// shared frame path and fault record), NmtSupervisor (boot-ups, NMT, heartbeats, reboots),
// SdoClient (one bounded transfer at a time), DrivePower (the power state machine, preload,
// brake), SafeStop (the stop, its retries and confirmation). Cia402Hal is the coordinator:
// configuration, bring-up order, the lockstep (prepare_iteration / read_state /
// write_torque) and the dispatch of every received frame to its room.
// Memory: sizeof(Cia402Hal) ~ 8 KB (7920 bytes on x86-64, the rooms included), all fixed
// arrays (kMaxDrives drives); no heap ever.
// Per tick: read_state: one SYNC send (+1 heartbeat every master_heartbeat_period_s), n TPDO
// receives (+ ppoll while waiting, until the window at most), a few compares, three clock
// reads (stall check, SYNC stamp, heartbeat), one atomic load (is the bus the holder's?) and
// n plausibility checks; at tick 0 and after a stale cycle only, a drain of what is queued. write_torque: n sends, n + 2 clock reads (a stall check
// before every send after the first: a stop taken inside one send must not let the next one
// out), the margin (two compares); O(n) arithmetic. Safe stop (fault path only):
// each refused frame is retried every 200 us for at most safe_stop_confirm_s.
// No exceptions, locks or string building on the tick path: faults are recorded as a
// Cia402Fault (numbers) and turned into text by format_fault() after the run.
#pragma once

#include <cstddef>
#include <climits>
#include <cstdint>

#include "aslpd/hal/can_bus.hpp"
#include "aslpd/cia402/canopen.hpp"
#include "aslpd/cia402/master/cycle.hpp"
#include "aslpd/cia402/master/drive_power.hpp"
#include "aslpd/cia402/master/holder.hpp"
#include "aslpd/cia402/master/link.hpp"
#include "aslpd/cia402/master/nmt_supervisor.hpp"
#include "aslpd/cia402/master/safe_stop.hpp"
#include "aslpd/cia402/master/sdo_client.hpp"
#include "aslpd/cia402/pdo_plan.hpp"
#include "aslpd/hal/gravity_model.hpp"
#include "aslpd/hal/hal.hpp"

namespace aslpd::cia402 {

// kMaxDrives (= kMaxJoints): master/link.hpp.

// Our own detailed error numbers (mapped onto aslpd::Code for the executive), by kind.
enum class Error : std::uint16_t {
  kNone = 0,
  // 1xx configuration
  kConfigDriveCount = 100,
  kConfigNodeId = 101,       // outside 1..127, duplicate, or equal to the master's
  kConfigScale = 102,        // scale factor not positive/finite, sign not +-1
  kConfigLimit = 103,        // limit not positive, or beyond what the PDO can carry
  kConfigPeriod = 104,
  kConfigBusLoad = 105,      // the cyclic frames need more than max_bus_load of the bus
  kConfigTimeout = 106,
  // 2xx bring-up
  kBootTimeout = 200,        // no boot-up message within boot_timeout_s
  kSdoTimeout = 201,         // no SDO reply after 1 + retries attempts
  kSdoAbort = 202,           // the drive aborted the transfer (abort code in the fault)
  kSdoBadReply = 203,        // a reply for another object, or a command we do not handle
  kNotCia402 = 204,          // 0x1000 device profile is not 402
  kCstNotSupported = 205,    // 0x6502 bit 9 clear
  kModeNotReached = 206,     // 0x6061 != 10 after enabling
  kStateTimeout = 207,       // the power state machine did not reach the next state
  kDriveInFault = 208,       // fault reset did not clear the fault
  kScaleMismatch = 209,      // 0x6076 / 0x608F / 0x6091 differ from the configuration (> 0.1 %)
  kRequiredObjectAbsent = 210,  // an object CST or the scale check cannot do without is absent
  kReadOnlyMismatch = 211,   // a read-only object does not hold the value we would have written
  kPdoMappingFixed = 212,    // a fixed (read-only) PDO mapping lacks what the master needs
  kVelocityUnit = 213,       // 0x60A9 holds a velocity unit the master cannot decode
  // Safety policies (fault_report.cpp, drive_options.cpp, brake_pdo.cpp + safe_stop.cpp):
  kFaultAtBringUp = 214,     // a drive was in Fault at bring-up and clear_faults is off
  kReactionRefused = 215,    // a fault-reaction object (0x605A/B/C/E, 0x1007) holds a value we refuse
  kBrakeNotMappable = 216,   // brake_control: the drive's RPDO1 cannot carry 0x60FE:01
  // 3xx run time
  kTpdoTimeout = 300,        // a drive's TPDO for this SYNC did not arrive in time
  kEmcy = 301,               // emergency message (code in the fault)
  kDriveFault = 302,         // statusword reports fault / fault reaction active
  kLeftOperation = 303,      // statusword left "operation enabled" without a fault
  kUnexpectedBootUp = 304,   // boot-up during the run: the drive rebooted, or a duplicate node
  kHeartbeatLost = 305,      // no heartbeat from the drive within heartbeat_timeout_s
  kTorqueLimit = 306,        // commanded torque beyond the configured limit: not sent
  kPositionLimit = 307,
  kVelocityLimit = 308,
  kSendFailed = 309,         // the bus refused a frame (other I/O error; see 311, 313, 314)
  kReceiveFailed = 310,
  kBusOff = 311,
  kOutOfOrder = 312,         // read/write for a tick the lockstep is not at
  kTxQueueFull = 313,        // ENOBUFS: the interface's TX queue is full
  kNetworkDown = 314,        // ENETDOWN: the CAN interface went down
  kErrorPassive = 315,       // our CAN controller went error-passive: the bus is failing
  kImplausibleFeedback = 316,  // a position step no arm can make in one period
  kLoopStalled = 317,        // our loop paused longer than the drives' RPDO deadline
  kMalformedFrames = 318,    // frames on a drive's own ids with the wrong length
  kTorqueIgnored = 319,      // statusword bit 12 = 0 in operation enabled: the target torque is ignored
  kHoldMoved = 320,          // held between iterations (hold()), the arm moved more than max_position_step_rad
  kRxDropped = 321,          // frames lost on reception (SO_RXQ_OVFL, controller RX overflow) during the run
  // 4xx safe stop
  kSafeStopUnconfirmed = 400,  // a drive did not confirm its safe state in time
};
[[nodiscard]] const char* to_string(Error e) noexcept;
[[nodiscard]] Code to_code(Error e) noexcept;

// The per-axis safe-stop reaction (never "zero torque").
enum class SafeStopReaction : std::uint8_t {
  kQuickStop = 0,       // controlword quick stop: the drive ramps/brakes as 0x605A says
  kDisableVoltage = 1,  // power stage off: the drive's holding brake must hold the axis
};

// Units. Joint position q = sign * counts * position_lsb_rad() + offset, with
// position_lsb_rad = 2 pi / (increments_per_rev * gear_ratio) (0x6064 is in motor increments).
// Velocity likewise with velocity_units_per_rev_s (0x606C units per motor rev/s:
// increments/s -> = increments_per_rev; rpm -> 60; 0.1 rpm -> 600).
// Torque: joint N m = per mille * rated_torque_mNm * 1e-6 * gear_ratio (0x6071/0x6076).
struct JointScale {
  double increments_per_rev = 1048576.0;      // motor encoder (0x608F:1 / 0x608F:2)
  double velocity_units_per_rev_s = 1048576.0;
  double gear_ratio = 1.0;                    // motor revs per joint rev (0x6091:1 / 0x6091:2)
  double rated_torque_mNm = 200000.0;         // 0x6076
  int sign = 1;                               // +1 or -1: joint direction vs drive direction
  double position_offset_rad = 0.0;           // joint angle at drive position 0
  [[nodiscard]] double position_lsb_rad() const noexcept;
  [[nodiscard]] double velocity_lsb_rad_s() const noexcept;
  [[nodiscard]] double torque_lsb_Nm() const noexcept;
};

// 0x60A9 SI unit velocity (CiA 402 / DR 303-2 notation: byte 3 prefix, a power of ten as
// INTEGER8; byte 2 unit, 0xB4 revolution, 0xB5 increments; byte 1 time, 0x03 second, 0x47
// minute; byte 0 reserved, 0) as 0x606C units per motor rev/s; increments_per_rev is the
// drive's 0x608F (for increment units). 0: a code the master does not decode (another unit,
// time or prefix beyond 10^+-9): never guessed.
[[nodiscard]] double si_velocity_units_per_rev_s(std::uint32_t code, double increments_per_rev) noexcept;
// O(1), pure (drive_checks.cpp).

struct DriveConfig {
  std::uint8_t node_id = 1;
  JointScale scale{};
  double max_torque_Nm = 150.0;          // joint side; sets 0x6072 and refuses larger commands
  double max_velocity_rad_s = 20.0;      // joint side; sets 0x6080 (rpm, motor side)
  double min_position_rad = -1e9;
  double max_position_rad = 1e9;
  double sdo_timeout_s = 1.0;            // per attempt; generous: short ones fail bring-up
  int sdo_retries = 2;                   // extra attempts after a timeout (never after an abort)
  double boot_timeout_s = 5.0;
  double heartbeat_timeout_s = 1.0;      // consumer: no heartbeat from this drive -> fault
  double state_timeout_s = 1.0;          // per power-state transition
  SafeStopReaction reaction = SafeStopReaction::kQuickStop;
  std::int16_t quick_stop_option = 2;    // 0x605A: 2 = quick-stop ramp, then switch on disabled
  std::int16_t abort_connection_option = 1;  // 0x6007: 1 = fault on heartbeat loss / RPDO timeout
  bool velocity_from_position = false;   // derive q' from position differences (coarse 0x606C)
  // Plausibility of the feedback: a position step between two SYNCs larger than this is no
  // motion the arm can make (a corrupted or foreign TPDO): fault, never fed to the
  // controller. 0: 1.5 x max_velocity_rad_s x period + 2 position LSBs (the 1.5 covers
  // acceleration within one period).
  double max_position_step_rad = 0.0;
  // Frames on this drive's own ids (TPDO, EMCY, heartbeat) with a wrong length during a
  // run: CAN frames are CRC-checked, so a wrong length is never line noise but another
  // sender on the id or a PDO mapping that is not ours. More than this many per iteration
  // fault (0: the first one).
  int malformed_frames_allowed = 0;
  // Holding brake under the master's control through 0x60FE digital outputs (bit 0 of
  // 0x60FE:1 "set brake", enabled by the same bit of the mask 0x60FE:2). false: the drive's
  // own brake logic (nothing written). Released only once the drive is in "operation
  // enabled" with the preload in force, then brake_release_s waited (mechanical release
  // time); applied before any power-stage-off (orderly shutdown, safe stop), then
  // brake_apply_s waited (engage time) before disabling. Each 0..10 s.
  bool brake_control = false;
  double brake_release_s = 0.05;
  double brake_apply_s = 0.05;
  // false: the drive's 0x6076 / 0x608F / 0x6091 must match `scale` within 0.1 % (else
  // bring-up refuses: kScaleMismatch). true: the drive's values replace `scale`'s rated
  // torque, increments per rev and gear ratio (recorded as notes), and everything derived
  // from them is recomputed before anything carrying a torque is sent.
  bool scale_from_drive = false;
  // Fault-reaction objects (drive_options.cpp; docs/cia402.md "Fault reactions"), written at
  // bring-up, or verified where read-only (a value outside the accepted set refuses,
  // kReactionRefused). 0x605B shutdown and 0x605C disable operation: 1 = slow down, then
  // power stage off (the drive's brake then holds); 0 = power stage off at once (accepted
  // where read-only). 0x605E fault reaction: 2 = quick-stop ramp; 0 = "motor free to
  // rotate" (an arm in gravity falls): refused for 0x605E and 0x605A unless coast_allowed.
  std::int16_t shutdown_option = 1;           // 0x605B
  std::int16_t disable_operation_option = 1;  // 0x605C
  std::int16_t fault_reaction_option = 2;     // 0x605E
  bool coast_allowed = false;                 // accept 0 (coast) for 0x605A / 0x605E
  // 0x1007 synchronous window (us, 0 = off). Our RPDOs go out after the compute, anywhere
  // in the cycle up to the next SYNC (the RPDO margin counts how close), so a window shorter than the period would make the drive
  // discard them: 0 by default; a nonzero one must be >= the period (configure refuses
  // less); a read-only window below the period refuses bring-up.
  std::uint32_t sync_window_us = 0;
  // Statusword bit 12 in CST ("drive follows the command value"): true (default) requires
  // it set within follows_command_syncs of the iteration's SYNC 0 and kept set (else
  // kTorqueIgnored: safe stop); false for a drive that does not implement the bit.
  bool follows_command_bit = true;
};

struct Cia402Config {
  int drives = 2;
  DriveConfig drive[kMaxDrives]{};
  std::uint8_t master_node_id = 127;     // our heartbeat id (0x700 + id)
  double master_heartbeat_period_s = 0.1;
  double drive_heartbeat_period_s = 0.1;  // 0x1017
  // Drive side watchdogs on the wall clock; generous for the software-emulated VM.
  double master_heartbeat_timeout_s = 1.0;  // 0x1016: the drive's consumer of our heartbeat
  double rpdo_timeout_s = 0.5;              // 0x1400:5 event timer (deadline monitor)
  // Bring-up and prepare waits only (the TPDOs of the last SYNC before an iteration is
  // prepared, bounded by this); must be shorter than rpdo_timeout_s. The run's TPDOs have
  // their deadline inside the cycle: tpdo_window_s.
  double tpdo_timeout_s = 0.25;
  // The TPDOs of SYNC k are due within this of SYNC k (0: half the period; after that default
  // it must be > 0 and < the period, else kConfigTimeout). A cycle whose window passes
  // without every drive's TPDO is stale: read_state hands back the last complete tick
  // (sample_tick < k), counted in tpdo_late / stale_cycles (master/cycle.hpp).
  double tpdo_window_s = 0.0;
  // That many consecutive stale cycles are a fault (kTpdoTimeout): the HAL then refuses every
  // command until the next prepare_iteration. >= 1.
  int stale_limit_cycles = 3;
  // true: no window. read_state waits up to tpdo_timeout_s for a SYNC's TPDOs and a miss is
  // kTpdoTimeout at once (the lockstep before issue 20). Only for a virtual plant on a host
  // that cannot keep a real-time window (the software-emulated VM of the HIL suite: two
  // processes on one vCPU), where a run must be deterministic whatever the host speed;
  // never for real drives. The SYNC / RPDO / heartbeat order is the same either way.
  // hold() keeps no cycle in lockstep (it sends the SYNC the last RPDOs are owed, nothing
  // more): the virtual arm must not move on SYNCs paced by the host's clock.
  bool lockstep_tpdo_wait = false;
  double safe_stop_confirm_s = 0.2;
  bool statusword_cyclic = false;           // TPDO2 every SYNC instead of on change
  double bitrate_bps = 1e6;
  double max_bus_load = 0.6;                // share of the bus the cyclic frames may take
  // TESTS ONLY, not a feature: true makes configure() (and bring-up's re-check from the
  // drives' PDO plans) compute and keep the bus load (bus_load()) but not refuse a load
  // above max_bus_load, so a test can drive an overloaded bus and show that the cost is
  // counted (tests/cia402/test_cia402_bus_emulated.cpp: stale cycles, late TPDOs). Every
  // other check stays. No configuration file can set it (there is no YAML key, on purpose);
  // false (the default) changes nothing.
  bool bus_load_unchecked_for_test = false;
  // prepare_iteration resets the virtual plant (0x2F00, sim/virtual_drives only): a real
  // drive has no such object, so only the virtual drives' configurations opt in.
  bool simulation_reset = false;
  // A drive found in Fault at bring-up: false (default) refuses bring-up with 0x603F, 0x1001
  // and the EMCYs seen (kFaultAtBringUp) before any drive is enabled; true resets it (a note).
  bool clear_faults = false;
  // SYNCs after an iteration's SYNC 0 within which statusword bit 12 must be set (1..100).
  int follows_command_syncs = 5;
};

// What went wrong, as numbers (formatted after the run, never on the tick path).
struct Cia402Fault {
  Error error = Error::kNone;
  int drive = -1;              // index in the configuration (= joint), -1: none
  std::uint8_t node = 0;
  std::int64_t tick = -1;
  std::uint16_t index = 0;     // SDO object
  std::uint8_t sub = 0;
  bool write = false;
  std::uint32_t abort_code = 0;
  std::uint16_t emcy_code = 0;
  std::uint8_t error_register = 0;
  std::uint16_t statusword = 0;
  PowerState state = PowerState::kUnknown;
  PowerState wanted = PowerState::kUnknown;
  double value = 0.0;          // offending value (torque N m, position rad, ...)
  double limit = 0.0;
};
// "drive 2 (node 2): SDO abort 0x06010002 (attempt to write a read-only object) writing
// 0x6041:00". Returns buf. Uses snprintf: call it off the tick path.
const char* format_fault(const Cia402Fault& f, char* buf, std::size_t size) noexcept;

struct Cia402Counters {
  std::uint64_t frames_sent = 0;
  std::uint64_t syncs_sent = 0;
  std::uint64_t sdo_requests = 0;
  std::uint64_t sdo_retries = 0;
  std::uint64_t tpdos_received = 0;
  std::uint64_t statuswords_received = 0;
  std::uint64_t heartbeats_received = 0;
  std::uint64_t emcys_received = 0;
  std::uint64_t stale_or_duplicate = 0;  // TPDO1 of a drive that already reported this SYNC
  std::uint64_t malformed = 0;           // known id, wrong length
  std::uint64_t unexpected = 0;          // anything else
  std::uint64_t safe_stops = 0;
  std::uint64_t bringup_emcys = 0;       // EMCYs received during bring-up (each also a note)
  // The cycle (master/cycle.hpp, cycle.cpp):
  std::uint64_t stale_cycles = 0;        // cycles whose TPDO window passed incomplete
  std::uint64_t tpdo_late = 0;           // drives' TPDO1 missing at their window's end
  std::uint64_t tpdo_late_dropped = 0;   // TPDO1 of an earlier SYNC arriving after its window: dropped
  // RPDO margin: (t_sync_k + period) - (time after the last RPDO send of tick k), i.e. how
  // long before SYNC k+1 latches them the RPDOs were out. min over the run, count of < 0.
  std::int64_t rpdo_margin_min_ns = INT64_MAX;  // INT64_MAX: none measured
  std::uint64_t rpdo_margin_negative = 0;
  std::uint64_t rpdo_margins = 0;        // how many were measured
  std::uint64_t held_cycles = 0;         // cycles sent by the holder (hold(), master/holder.hpp)
  std::uint64_t held_slots_missed = 0;   // held slots skipped (the holder ran > a period late)
};

// What bring-up found worth saying about a drive that did not stop it: an optional object
// absent, a read-only object that held our value, the scale taken from the drive. Numbers
// only (the HAL builds no strings); format_note() turns one into text after bring-up.
enum class NoteKind : std::uint8_t {
  kAbsent = 0,            // optional object absent (0x06020000 / 0x06090011): skipped
  kReadOnlyVerified = 1,  // write refused as read-only; read back: holds `drive_value`
  kMaxSpeedFromProfile = 2,  // 0x6080 absent: 0x607F (max profile velocity) = drive_value set
  kScaleFromDrive = 3,    // scale_from_drive: the drive's `drive_value` replaces `config_value`
  // TPDO2 type 255 refused (0x06090030): synchronous type `drive_value` (1), `config_value`
  // more bits per cycle on the bus (pdo_setup.cpp).
  kStatuswordEverySync = 4,
  kFixedMapping = 5,      // mapping `index` read-only: the drive's own, `drive_value` entries, followed
  kVelocityUnitUnused = 6,  // 0x60A9 = `drive_value` undecodable; velocity_from_position: unused
  // fault_report.cpp: EMCY `drive_value` (code), register `config_value`, received during
  // bring-up; and a drive found in Fault (0x603F `drive_value`, 0x1001 `config_value`)
  // reset because clear_faults said so.
  kEmcyAtBringUp = 7,
  kFaultCleared = 8,
  // drive_options.cpp: a read-only fault-reaction object holds `drive_value` (not the
  // `config_value` we would have written), a value we accept.
  kReactionAccepted = 9,
};
struct Cia402Note {
  int drive = -1;
  std::uint8_t node = 0;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  NoteKind kind = NoteKind::kAbsent;
  double drive_value = 0.0;
  double config_value = 0.0;
};
inline constexpr int kMaxNotes = 64;  // 12 drives x ~5 notes; further ones are counted only
// "drive 2 (node 2): 0x6080 absent (optional): max speed not set". Returns buf. snprintf:
// call it off the tick path (the CLI prints each note once after bring-up).
const char* format_note(const Cia402Note& n, char* buf, std::size_t size) noexcept;

// What a drive reported at bring-up (0x6076 / 0x608F / 0x6091 are checked against the
// configuration, or with scale_from_drive replace it).
struct DriveInfo {
  std::uint32_t device_type = 0;
  std::uint32_t supported_modes = 0;
  std::uint32_t rated_torque_mNm = 0;     // 0 if absent
  std::uint32_t encoder_increments = 0, encoder_revs = 0;
  std::uint32_t gear_motor_revs = 0, gear_shaft_revs = 0;
  std::int8_t mode_display = 0;
  PowerState state = PowerState::kUnknown;
  NmtState nmt = NmtState::kBootUp;
  bool booted = false;
};

class Cia402Hal final : public hal::Hal {
 public:
  Cia402Hal(hal::CanBus& bus, const Cia402Config& cfg) noexcept;
  // The rooms hold references to this object's members: never copied or moved.
  Cia402Hal(const Cia402Hal&) = delete;
  Cia402Hal& operator=(const Cia402Hal&) = delete;
  ~Cia402Hal() override;  // ends the holder thread (if hold() ever started it) first

  int joints() const override { return cfg_.drives; }
  Code configure(double period_s) override;
  Code activate() override;
  Code prepare_iteration(const JointVector& q0_rad, const JointVector& qdot0_rad_s) override;
  Code read_state(Tick k, hal::JointState& out) override;
  Code write_torque(Tick k, const JointVector& torque_Nm) override;
  Code request_safe_stop(const FaultDetail& why) override;
  Code deactivate() override;
  // Opt-in (callers that never call it see the old frames exactly): after the last
  // write_torque of an iteration, hands the bus to the holder thread (master/holder.hpp),
  // which keeps SYNC + RPDOs on the grid t_sync_last + n * period: the holding torque (the
  // gravity model's at the last sampled position, else the last command), the TPDOs,
  // heartbeats and EMCYs drained each cycle; a step beyond max_position_step_rad from where
  // the arm was held (kHoldMoved), stale_limit_cycles stale cycles, an EMCY or a lost
  // heartbeat: the safe stop (on the holder thread), reported by the next
  // prepare_iteration. prepare_iteration, request_safe_stop and deactivate take the bus back
  // (the holder parks at a cycle boundary). While held, nothing but next_cycle_ns() and
  // held() may be called from another thread (counters() and fault() included: read them
  // after the bus is back); read_state / write_torque refuse (kConfigState) while held.
  // Off the tick path: the first call creates the thread.
  Code hold() override;
  // While held, and after prepare_iteration took the bus back from the holder until the
  // iteration's SYNC 0: the first slot of the held grid at or after now_ns (the drives last
  // saw a SYNC on it, so a paced executive's first deadline keeps the grid); 0 otherwise.
  // O(1); while held it reads atomics only (any thread may ask), otherwise ask from the
  // loop thread.
  std::int64_t next_cycle_ns(std::int64_t now_ns) override;
  bool held() const { return holder_.holding(); }

  // Produce the master heartbeat and process what arrived, when the loop is idle
  // (between iterations, while the tool prints). Bounded: returns by `for_s`.
  Code service(double for_s);

  const Cia402Fault& fault() const { return fault_; }
  const Cia402Counters& counters() const { return counters_; }
  const DriveInfo& info(int drive) const { return info_[drive]; }
  // configure(): from our layout; after activate(): from the drives' PDO plans.
  const BusLoad& bus_load() const { return load_; }
  // Where drive d's objects sit in its PDOs (our layout until activate() read the drive's).
  const PdoPlan& pdo_plan(int drive) const { return plan_[drive]; }
  bool safe_stopped() const { return safe_stop_.stopped(); }
  // The SYNC count at which the safe stop was sent (-1: none) and the tick of the fault.
  std::int64_t safe_stop_sync() const { return safe_stop_.stop_sync(); }
  // The tick (SYNC index of the iteration) at which the safe stop went out (-1: none).
  std::int64_t safe_stop_tick() const { return safe_stop_.stop_tick(); }
  // Drives that confirmed their safe state (statusword) after the last safe stop.
  int safe_confirmed() const { return safe_stop_.confirmed(); }
  const Cia402Config& config() const { return cfg_; }

  // The holding-torque model for the preload at enable and the torque sent with the safe
  // stop (nullptr: zero preload; the safe stop repeats the last command). Not owned; must
  // outlive the HAL and have joints() == drives. Set before activate().
  void set_gravity_model(const hal::GravityModel* model) { power_.set_gravity_model(model); }
  // Notes of the last activate() (each said once), in the order found.
  int note_count() const { return note_count_; }
  const Cia402Note& note(int i) const { return notes_[i]; }
  int notes_dropped() const { return notes_dropped_; }

  // Statusword bit 11 ("internal limit active": the drive clips the torque) per drive: ticks
  // of the current iteration (since prepare_iteration) with it set (run_watch.cpp).
  std::int64_t limit_ticks(int drive) const { return limit_ticks_[drive]; }

  // Per mille written to 0x6071 just before drive d's last "enable operation".
  std::int16_t preload_pm(int drive) const { return power_.preload_pm(drive); }

  // Building blocks, public for the bring-up tests (SdoClient's transfers).
  Error sdo_write(int drive, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                  std::uint8_t size) {
    return sdo_.write(drive, index, sub, value, size);
  }
  Error sdo_read(int drive, std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
    return sdo_.read(drive, index, sub, value);
  }

 private:
  Error bring_up();
  Error configure_drive(int d);
  // drive_checks.cpp: what the drive is and has, before anything is written to it.
  Error check_drive(int d);
  Error check_scale(int d);
  Error probe_pdos(int d);
  // max_torque_pm_[d], max_step_rad_[d] from cfg_.drive[d].scale (configure, and again
  // after the scale was taken from the drive). kConfigLimit: the limit does not fit 0x6072.
  Error derive_limits(int d, double period_s);
  // Reads index:sub; an absent object (0x06020000 / 0x06090011) gives present = false and
  // leaves no fault. Any other failure is the error.
  Error read_optional(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t& value,
                      bool& present);
  // Writes index:sub. Read-only (0x06010002): read back, must hold `value` (note), else
  // kReadOnlyMismatch. Absent and `optional`: present = false, no fault (the caller notes
  // why it matters); absent and required: the abort is the error.
  Error write_checked(int d, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                      std::uint8_t size, bool optional, bool& present);
  // 0x60C2 = period_us exactly; read-only: the period it holds (in whatever encoding) must
  // be period_us; absent: note.
  Error set_interpolation_period(int d, std::uint32_t period_us);
  void add_note(int d, std::uint16_t index, std::uint8_t sub, NoteKind kind,
                double drive_value = 0.0, double config_value = 0.0);
  Error refuse_absent(int d, std::uint16_t index, std::uint8_t sub);
  // pdo_setup.cpp. One PDO in the CiA 301 order; a read-only mapping is read instead and
  // becomes `out` (fixed); type_fallback: a type 255 refused with 0x06090030 becomes 1 (note).
  Error setup_pdo(int d, std::uint16_t comm, std::uint16_t map, std::uint32_t cob_id,
                  std::uint8_t type, const std::uint32_t* entries, int count, bool type_fallback,
                  PdoLayout& out);
  // RPDO1, TPDO1, TPDO2 set up, plan_[d] built from what the drive holds, the bus load
  // re-checked with it (kConfigBusLoad naming d), or kPdoMappingFixed.
  Error plan_pdos(int d);
  // Tick path (dispatch): TPDO k of drive d by its plan. O(1) plus the decode.
  void on_tpdo(int d, int k, const Frame& f);
  void on_malformed(int d, const Frame& f);
  // fault_report.cpp. Before any drive is configured: a drive in Fault is reported (0x603F,
  // 0x1001, the EMCYs seen) and refused (kFaultAtBringUp) unless clear_faults. O(1) SDO reads.
  Error check_boot_fault(int d);
  // DrivePower::enable_drive's gate before a fault reset (through fault_gate_to): kNone =
  // reset allowed (a note at bring-up).
  Error fault_reset_gate(int d, std::uint16_t statusword);
  static Error fault_gate_to(void* self, int d, std::uint16_t statusword);
  // dispatch: an EMCY received before the drives are active (bring-up): kept as a note.
  void on_bringup_emcy(int d, std::uint16_t code, std::uint8_t error_register);
  // drive_options.cpp: 0x605A, 0x605B, 0x605C, 0x605E, 0x1007 written or verified.
  Error configure_reactions(int d);
  Error write_reaction(int d, std::uint16_t index, std::int16_t value, bool& present);
  // configure(): drive d's configured reaction values and sync window must be ones bring-up
  // would accept (fault_ index/value/limit set; the caller records the error).
  Error reaction_config_error(int d, double period_s);
  // run_watch.cpp. Tick path: statusword bits 12 and 11 of every drive at tick k; false on
  // kTorqueIgnored (fault recorded). O(n) bit tests, no allocation. reset: per iteration.
  bool watch_statusword(Tick k);
  void reset_statusword_watch();
  // brake_pdo.cpp. plan_pdos: RPDO1's set-up failed with e (or, kBrakeNotMappable, a fixed
  // RPDO1 lacks 0x60FE:01): with brake_control an abort on the brake entry becomes
  // kBrakeNotMappable naming it; anything else stays e.
  Error brake_mapping_error(int d, Error e);
  Error send(const Frame& f) { return link_.send(f); }
  bool stalled(std::int64_t now_ns, Tick k);
  // cycle.cpp (tick path): SYNC k, the heartbeat after it; the stale result of cycle k;
  // the TPDOs of the sample converted and checked; the SYNC the last RPDOs are owed.
  Code start_cycle(Tick k);
  Code stale_cycle(Tick k, hal::JointState& out);
  Code lockstep_timeout(Tick k);
  Code convert_sample(Tick k);
  void flush_owed_sync();
  // holder.cpp: one held cycle (holder thread), its fault path, taking the bus back.
  bool held_cycle(std::int64_t t_slot_ns);
  static bool held_cycle_to(void* self, std::int64_t t_slot_ns);
  bool hold_fault();
  Code take_back();
  // Every frame received, whichever room waited for it: TPDOs by plan, heartbeats to the
  // NmtSupervisor, SDO replies to the SdoClient, EMCYs recorded here. O(n) + O(1).
  void dispatch(const Frame& f, std::int64_t now_ns);
  static void dispatch_to(void* self, const Frame& f, std::int64_t now_ns);
  Code fail(Error e, int drive) { return link_.fail(e, drive); }
  int drive_of(std::uint8_t node) const;
  std::int64_t ns(double s) const { return static_cast<std::int64_t>(s * 1e9); }

  hal::CanBus& bus_;
  Cia402Config cfg_;
  Cia402Fault fault_{};
  Cia402Counters counters_{};
  double period_s_ = 0.0;
  BusLoad load_{};
  bool configured_ = false;
  bool active_ = false;
  bool prepared_ = false;
  bool running_ = false;  // run-time supervision armed (EMCY/statusword -> fault)

  // Lockstep
  std::int64_t sync_sent_ = -1;   // tick index of the last SYNC sent this iteration
  std::int64_t sync_total_ = 0;   // SYNCs since activate
  std::int64_t have_tick_ = -1;   // tick whose TPDOs are all in
  std::uint32_t got_mask_ = 0;    // drives whose TPDO1 for sync_sent_ arrived
  std::int64_t last_sync_ns_ = 0;  // when the last SYNC went out (stall detection)
  // The cycle (cycle.cpp, master/cycle.hpp)
  CycleClock cycle_{};
  std::uint64_t rx_dropped_base_ = 0;  // bus_.rx_dropped() at prepare_iteration (kRxDropped)
  bool sync_owed_ = false;        // RPDOs of rpdo_tick_ sent, their SYNC not yet
  std::int64_t rpdo_tick_ = -1;   // tick of the last RPDOs sent this iteration
  std::int64_t stale_tick_ = -1;  // the last stale cycle of this iteration
  bool refused_ = false;          // stale_limit_cycles reached: nothing until prepare_iteration
  bool late_drain_ = false;       // dispatching what is queued after a window: TPDO1 dropped
  // The holder (holder.cpp, master/holder.hpp)
  bool grid_after_hold_ = false;  // next_cycle_ns answers (see there)
  bool hold_fault_reported_ = false;
  Frame hold_frame_[kMaxDrives]{};           // the holding RPDO per drive
  std::int32_t hold_position_[kMaxDrives]{};  // where the arm was held (counts)
  bool hold_have_position_[kMaxDrives]{};

  // Per drive
  Tpdo1 tpdo_[kMaxDrives]{};
  PdoPlan plan_[kMaxDrives]{};          // ~130 bytes each
  std::int32_t prev_position_[kMaxDrives]{};
  bool have_prev_[kMaxDrives]{};
  double q_rad_[kMaxDrives]{};        // the converted sample of have_tick_
  double qdot_rad_s_[kMaxDrives]{};
  DriveInfo info_[kMaxDrives]{};
  std::int16_t max_torque_pm_[kMaxDrives]{};
  double max_step_rad_[kMaxDrives]{};   // plausibility bound per period (configure)
  int malformed_[kMaxDrives]{};         // wrong-length frames this iteration
  std::uint8_t rpdo_present_[kMaxDrives]{};  // bit k: 0x1400 + k exists (probe_pdos)
  std::uint8_t tpdo_present_[kMaxDrives]{};  // bit k: 0x1800 + k exists
  Cia402Note notes_[kMaxNotes]{};
  int note_count_ = 0;
  int notes_dropped_ = 0;
  std::int16_t last_pm_[kMaxDrives]{};   // last target torque sent by RPDO
  // Safety policies (run_watch.cpp)
  std::int64_t limit_ticks_[kMaxDrives]{};   // statusword bit 11 ticks this iteration
  std::uint32_t follows_seen_ = 0;           // bit d: bit 12 seen set this iteration
  Frame rx_{};

  // The rooms (master/*.hpp), each owning its state; declared after what they refer to.
  Link link_{bus_, cfg_, fault_, counters_, &Cia402Hal::dispatch_to, this};
  NmtSupervisor nmt_{link_, info_, active_, running_};
  SdoClient sdo_{link_, nmt_};
  DrivePower power_{link_, sdo_, nmt_, info_, last_pm_};
  SafeStop safe_stop_{link_, sdo_, power_, info_, plan_, last_pm_};
  // Last: destroyed first, so its thread never outlives what a held cycle uses.
  Holder holder_{};
};

}  // namespace aslpd::cia402
