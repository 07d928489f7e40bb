// Virtual CiA 402 drives: up to kMaxVirtualDrives (12) CANopen nodes answering on a
// CAN bus like servo drives in cyclic synchronous torque mode. Pure engine: frames in,
// frames out, the wall clock passed in; `aslpd plant --protocol cia402` runs it on a socket
// and the unit tests drive it in memory. It shares no code with the master (hal/cia402):
// both are written from CiA 301 / CiA 402, so a test over the pair checks two readings of
// the spec against each other.
//
// What a node does:
//  - boot-up (0x700+n, 0x00), NMT start/stop/pre-operational/reset node/reset communication;
//  - SDO server (expedited only) over an object dictionary: unknown object 0x06020000,
//    unknown sub-index 0x06090011, read-only 0x06010002, wrong length 0x06070010, value out
//    of range 0x06090030, segmented/block 0x05040001;
//  - PDOs as the master maps them (4 RPDOs, 4 TPDOs; generic mapping). Mapping written in
//    the wrong order is refused: a mapping entry or sub0 while the PDO is valid, or an entry
//    while sub0 != 0 -> 0x06010000 (as CANopenNode); unmappable object 0x06040041; more
//    than 64 bits 0x06040042. A synchronous RPDO acts at the next SYNC; synchronous TPDOs
//    carry values sampled at the SYNC; event-driven TPDOs (254/255) go when their data change;
//  - the CiA 402 power state machine (controlword from SDO at once, from RPDO at SYNC),
//    quick stop per 0x605A, fault on injected faults with EMCY, fault reset;
//  - fault injection (FaultPlan): fault + EMCY, silent TPDOs / heartbeat, SDO aborts, slow
//    SDO replies (held, released by poll() on the wall clock), one absurd position TPDO;
//  - heartbeat production (0x1017) and consumption of the master's (0x1016), and the RPDO
//    event timer (0x1400+k sub5): both on the wall clock (now_ns), both starting with the
//    first heartbeat / RPDO seen; on expiry EMCY 0x8130 / 0x8250 and the 0x6007 reaction.
// Physics, slaved to SYNC: each SYNC first advances the arm one period with the torques
// latched at the previous SYNC, samples, sends the TPDOs, then latches the RPDOs received
// since the previous SYNC. So a torque received after SYNC k acts from SYNC k+1. The first
// SYNC after a reset (object 0x2F00, simulation only) only samples. While any node is not
// in "operation enabled" in mode 10 the arm is held (modelled brakes: position frozen,
// velocity zero) - the simulation's rendering of every drive's safe stop. A node entering
// "operation enabled" applies its 0x6071 at once (recorded: enable_torque_pm, 0x2F01).
//
// Wall-clock mode (VirtualDrivesConfig::clock = PlantClock::kWall, `aslpd plant --clock
// wall`; issue 20): the drives live in real time instead. The arm integrates in wall time with
// a fixed internal step (wall_step_ns, default 100 us = 10 kHz; RK4 per step), independent
// of SYNC: every boot/handle/poll first integrates as many whole steps as wall time has
// passed since the last one (catch-up, at most wall_max_steps_per_call per call; the rest is
// carried to the next call and counted in wall_overruns, never dropped). The torque is
// latched at each SYNC as a CST drive does (the RPDO received before SYNC k is applied from
// SYNC k on) and held when SYNCs stop; the TPDOs carry the state at the SYNC. Nothing is
// frozen: a late cycle, a dead master or a falling arm shows. The drives' reactions:
//  - fault (0x605E), quick stop (0x605A), abort connection (0x6007 -> fault / quick stop):
//    option 0 switches the power stage off at once; every other option ramps the torque to
//    zero with the torque slope 0x6087 (per mille of 0x6076 per second) while the power stage
//    stays on (statusword "fault reaction active" 0x021F / "quick stop active"), then the
//    power stage goes off. Modelling choice: in CST a drive has no velocity loop to
//    decelerate with, so "slow down on the (quick stop) ramp" ramps the torque (current
//    limit / voltage limit options too); 0x6087 = 0 means no ramp. The arm moves under the
//    actual torque throughout (piecewise constant per internal step);
//  - with the power stage off the torque is zero and the arm falls under gravity until the
//    holding brake grips. The brake's command is today's logic (brake_applied(): 0x60FE
//    when the master owns it, the drive's latch at power-off, else "not operation enabled";
//    brake_applied_ns the command's instant); it grips brake_engage_s after being commanded
//    (VirtualDriveParams). An ideal brake: once gripped the joint is held (velocity set to
//    zero, no slip); the other joint moves on with the gripped one fixed. Release is instant.
//    At power-on the brake is already gripped.
//  - counters: per node (joint), stops (the power stage left operation enabled),
//    stop_fall_max_rad (max |q - q_at_stop| while the stop lasts, the largest of all stops)
//    and stop_standstill_max_s (stop to standstill: |qdot| < kStandstill_rad_s held
//    kStandstillHold_s (the time counts from the hold's start), or the brake gripped);
//    stop_moving: the last stop has not reached standstill (a joint nothing holds).
// The statusword, EMCYs and state changes are those of SYNC-locked mode except that the final
// state of a ramped reaction comes at the ramp's end. SYNC-locked mode (the default) is
// unchanged by all this, byte for byte.
// Resolutions: torque 0.1 % of 0x6076 (round to nearest), position 1 increment of 0x608F,
// velocity 1 unit of 0x606C (velocity_units_per_rev_s per motor rev/s), all configurable.
//
// Personalities (VirtualDriveParams::personality, per node, so one bus can mix them): each
// node is by default our own idealised drive (`standard`); a personality gives it one
// documented behaviour of real CiA 402 drives that a master written against the idealised
// drive may not expect. Absent objects are absent from the dictionary (every read or write
// aborts 0x06020000, and no internal path sees them). The class of real drive each stands
// for is described from the drives' published behaviour; none is a model of one product.
//  - standard: today's behaviour, byte for byte.
//  - minimal-pdos: only RPDO1 (0x1400/0x1600), TPDO1 (0x1800/0x1A00), TPDO2 (0x1801/0x1A01)
//    exist, as on small drives that implement fewer than the four PDOs of the predefined
//    connection set. Tests a master that maps into RPDO2+/TPDO3+.
//  - ro-interpolation: 0x60C2:1/2 read-only at 1 ms (mantissa 1, exponent -3; writes abort
//    0x06010002) and no 0x1006 (0x06020000), as on drives with a fixed control cycle that
//    publish it only through 0x60C2. The node's SYNC period (physics) comes from 0x60C2.
//    Tests a master that insists on writing 0x1006 or 0x60C2.
//  - no-speed-limit: no 0x6080 and no 0x6007 (0x06020000); 0x607F max profile velocity
//    (UNSIGNED32, rw, 0x606C units) instead, as on drives that implement the profile-velocity
//    limit only. Without 0x6007 the reaction to heartbeat loss / RPDO timeout is the fixed
//    default: fault. Tests a master that requires 0x6080 / 0x6007.
//  - fixed-mapping: 0x1600, 0x1A00, 0x1A01 read-only (writes to any sub 0x06010002) with a
//    default mapping in another order: RPDO1 = 0x6071, 0x6040; TPDO1 = 0x606C, 0x6064;
//    TPDO2 = 0x6041 (drives with static PDO mapping). The communication objects stay
//    writable, and the PDOs follow this mapping. Tests a master that assumes its own order.
//  - fixed-mapping-short: as fixed-mapping, but TPDO1 = 0x6064 only and 0x606C is not
//    mappable at all (velocity actual in no PDO). Tests a master that needs 0x606C.
//  - rpm-velocity: 0x606C in rpm (velocity_units_per_rev_s = 60, whatever the params say)
//    and 0x60A9 SI unit velocity (UNSIGNED32, ro) = 0x00B44700 (rpm), as drives whose
//    velocity unit defaults to rpm. Tests a master that assumes increments/s.
//  - cyclic-status-only: TPDO transmission types 254/255 (event-driven) refused with
//    0x06090030 on every TPDO, only synchronous 0..240 (default 1), as drives that transmit
//    only on SYNC. Tests a master that relies on an event-driven statusword TPDO.
//  - scale-mismatch: 0x6076 is 1/20 of the params' rated torque (the drive's real rating
//    differs from the configuration); the physics uses the drive's 0x6076, so a per-mille
//    command gives 1/20 of the torque the configuration expects. Tests a master that reads
//    and checks 0x6076 against its configuration.
//  - slow-boot: boot-up 3 s (wall clock, released by poll()) after power-on and after every
//    NMT reset node / reset communication; until then the node answers nothing (drives that
//    boot slowly: firmware checks, encoder initialisation). Tests the master's boot wait.
//  - slow-sdo: every SDO reply 20 ms late (held, released by poll()), as drives whose SDO
//    server runs in a slow background task. Tests the master's SDO timeouts and pacing.
//  - torque-ignored: in operation enabled statusword bit 12 stays 0 and no torque comes
//    from 0x6071 (a drive in the wrong internal mode). Tests a master that checks bit 12.
//  - current-limit: an internal current limit at kCurrentLimitPermille of 0x6076 (below
//    0x6072) clips the torque, statusword bit 11 set while it does.
//  - faulted-at-boot: in Fault from its boot-up (0x603F = 0x2310, 0x1001 bit 0, one EMCY
//    once pre-operational), at every power-on / reset node until a fault reset clears it
//    (0x603F = 0, EMCY 0x0000, switch on disabled).
//  - fixed-reactions: 0x605A and 0x605E read-only at 0 (coast), unsafe for an arm in gravity.
// Every node (standard too): statusword bit 12 = 1 only in operation enabled in CST, bit 11
// while the applied torque is clipped; 0x605A/B/C/E option codes and 0x1007 synchronous
// window (a later RPDO is discarded, counters().rpdos_late); a master-owned brake is applied
// by the drive itself whenever its power stage goes off (docs/cia402.md).
//
// Nodes 1..kArmJoints drive the serial arm (2 joints); every further node drives its own
// 1-DOF inertia (kIndependentInertia_kgm2, no gravity, no friction, same hold rule).
// Rooms (src/): object_dictionary (the table and its defaults per personality), sdo_server,
// pdo_engine, state_machine (power states, NMT, boot, brake latch), physics_coupling (arm
// and inertias), virtual_drives.cpp (dispatch, SYNC sequence, wall-clock duties).
// Memory: fixed arrays (object dictionary <= 160 entries per node), the plant and the node
// array made at construction, no heap afterwards. Cost of a SYNC: one arm step (RK4 x
// substeps) + O(nodes) inertias + O(nodes x PDOs x mapped objects x dictionary finds).
// Wall mode: per internal step one RK4 arm step (4 evaluations of the 2x2 model) + O(nodes)
// (brake, ramp, stop monitor; a few dictionary finds per node), so a call costs
// O(steps due x nodes), at most wall_max_steps_per_call steps (2000: 200 ms of arm time).
#pragma once

#include <cstdint>
#include <memory>

#include "aslpd/sim/serial_arm.hpp"
#include "aslpd/sim/plant.hpp"
#include "aslpd/hal/can_frame.hpp"

namespace aslpd::sim {

using hal::CanFrame;

// Nodes one VirtualDrives serves. The first kArmJoints drive the paper's serial arm; every
// further node drives an independent 1-DOF inertia (kIndependentInertia_kgm2, no gravity).
inline constexpr int kMaxVirtualDrives = 12;
inline constexpr int kArmJoints = 2;
inline constexpr double kIndependentInertia_kgm2 = 0.5;

enum class Personality : std::uint8_t {
  kStandard = 0,
  kMinimalPdos,
  kRoInterpolation,
  kNoSpeedLimit,
  kFixedMapping,
  kFixedMappingShort,
  kRpmVelocity,
  kCyclicStatusOnly,
  kScaleMismatch,
  kSlowBoot,
  kSlowSdo,
  kTorqueIgnored,
  kCurrentLimit,
  kFaultedAtBoot,
  kFixedReactions,
};
inline constexpr Personality kPersonalities[] = {
    Personality::kStandard,         Personality::kMinimalPdos,      Personality::kRoInterpolation,
    Personality::kNoSpeedLimit,     Personality::kFixedMapping,     Personality::kFixedMappingShort,
    Personality::kRpmVelocity,      Personality::kCyclicStatusOnly, Personality::kScaleMismatch,
    Personality::kSlowBoot,         Personality::kSlowSdo,          Personality::kTorqueIgnored,
    Personality::kCurrentLimit,     Personality::kFaultedAtBoot,    Personality::kFixedReactions,
};
// The names of the CLI and the docs ("standard", "minimal-pdos", ...).
const char* to_string(Personality p);
// A name of to_string() -> true and p set; anything else (or nullptr) -> false, p unchanged.
bool personality_from_string(const char* name, Personality& p);

// 0x60A9 SI unit velocity of rpm-velocity (DR 303-2 / CiA 402 notation: byte 3 prefix,
// byte 2 unit, byte 1 denominator): 0x00 prefix, 0xB4 revolution, 0x47 minute.
inline constexpr std::uint32_t kSiUnitVelocityRpm = 0x00B44700u;
inline constexpr std::int64_t kSlowBootNs = 3'000'000'000;  // slow-boot: boot-up delay
inline constexpr std::int64_t kSlowSdoNs = 20'000'000;      // slow-sdo: reply delay
// current-limit: the drive's internal (current / i2t) limit, per mille of 0x6076.
inline constexpr std::int32_t kCurrentLimitPermille = 300;
// faulted-at-boot: 0x603F / EMCY code of the fault present at power-on (continuous over-current).
inline constexpr std::uint16_t kBootFaultCode = 0x2310;

struct VirtualDriveParams {
  std::uint8_t node_id = 1;
  std::uint32_t rated_torque_mNm = 200000;     // 0x6076
  std::uint32_t encoder_increments = 1048576;  // 0x608F:1 per 0x608F:2 motor revs
  std::uint32_t encoder_revs = 1;
  std::uint32_t gear_motor_revs = 1;           // 0x6091:1 : 0x6091:2
  std::uint32_t gear_shaft_revs = 1;
  double velocity_units_per_rev_s = 1048576.0; // 0x606C units per motor rev/s
  // Wall mode: the holding brake grips this long after it is commanded (datasheets: 20-200
  // ms). Not used in SYNC-locked mode (the arm is frozen there).
  double brake_engage_s = 0.05;
  // {} (= kStandard, 0): "= Personality::kStandard" breaks `VirtualDrivesConfig c = {}` default
  // arguments inside a class under GCC 12 (the existing test Bench has one).
  Personality personality{};
};

enum class InjectedFault : std::uint8_t {
  kNone = 0,
  kFault = 1,            // at step K: EMCY (emcy_code) + fault state
  kSilentTpdo = 2,       // from step K: no more TPDOs
  kSilentHeartbeat = 3,  // from step K: no more heartbeats
  kSdoAbort = 4,         // every SDO write to sdo_index is aborted with abort_code
  kSlowSdo = 5,          // every SDO reply to sdo_index (0: any) goes out sdo_delay_ns late
  kAbsurdTpdo = 6,       // at step K: one TPDO whose 0x6064 is off by position_jump increments
};

struct FaultPlan {
  InjectedFault kind = InjectedFault::kNone;
  std::uint8_t node = 0;
  std::uint64_t at_step = 0;           // plant steps since start (all iterations)
  std::uint16_t sdo_index = 0;
  std::uint32_t abort_code = 0x08000020u;
  std::uint16_t emcy_code = 0x2310;    // continuous over-current
  std::int64_t sdo_delay_ns = 0;       // kSlowSdo (poll() releases the held reply)
  std::int32_t position_jump = 1 << 19;  // kAbsurdTpdo: half a motor revolution
};

// What advances the arm: SYNC (one period per SYNC, frozen on any stop; bit-equal HIL runs)
// or the wall clock (now_ns; see "Wall-clock mode" above).
enum class PlantClock : std::uint8_t { kSync = 0, kWall = 1 };
const char* to_string(PlantClock c);  // "sync", "wall"
// Wall mode: the internal step's bounds (>= 10 kHz; >= 1 us) and the stop monitor's standstill.
inline constexpr std::int64_t kMinWallStepNs = 1'000;
inline constexpr std::int64_t kMaxWallStepNs = 100'000;
inline constexpr double kStandstill_rad_s = 0.005;
inline constexpr double kStandstillHold_s = 0.05;

struct VirtualDrivesConfig {
  int count = 2;
  VirtualDriveParams drive[kMaxVirtualDrives]{};
  double disturbance = 1.0;
  int substeps = 1;
  FaultPlan fault{};
  PlantClock clock{};                       // {} = kSync (see VirtualDriveParams::personality)
  std::int64_t wall_step_ns = 100'000;      // clamped to [kMinWallStepNs, kMaxWallStepNs]
  int wall_max_steps_per_call = 2000;       // catch-up bound per call (>= 1)
};

struct VirtualDrivesCounters {
  std::uint64_t syncs = 0;
  std::uint64_t steps = 0;           // periods the arm advanced
  std::uint64_t resets = 0;
  std::uint64_t sdo_requests = 0;
  std::uint64_t sdo_aborts = 0;
  std::uint64_t rpdos = 0;
  std::uint64_t rpdo_length_errors = 0;
  std::uint64_t tpdos_sent = 0;
  std::uint64_t emcys_sent = 0;
  std::uint64_t heartbeats_sent = 0;
  std::uint64_t nmt_commands = 0;
  std::uint64_t malformed = 0;       // frames of a known service with a wrong length
  std::uint64_t foreign = 0;         // ids no node uses
  std::uint64_t heartbeat_timeouts = 0;
  std::uint64_t rpdo_timeouts = 0;
  std::uint64_t sdo_delayed = 0;     // replies held back (kSlowSdo)
  std::uint64_t rpdos_late = 0;      // RPDOs discarded: later than 0x1007 us after the SYNC
  // Wall mode only (zero in SYNC-locked mode).
  std::uint64_t wall_steps = 0;          // internal steps integrated
  std::uint64_t wall_overruns = 0;       // calls that hit wall_max_steps_per_call (rest carried)
  std::int64_t wall_lag_max_ns = 0;      // largest wall time not yet integrated at a call's start
  std::int64_t wall_sync_lag_max_ns = 0; // the same left over at a SYNC's sample (stale TPDO)
  std::uint64_t torque_ramps = 0;        // reactions that ramped the torque with 0x6087
  std::uint32_t stops[kMaxVirtualDrives]{};           // node i left operation enabled
  double stop_fall_max_rad[kMaxVirtualDrives]{};      // max |q - q_at_stop| over all stops
  double stop_standstill_max_s[kMaxVirtualDrives]{};  // longest stop -> standstill
  bool stop_moving[kMaxVirtualDrives]{};              // last stop: no standstill (yet)
};

// Power states, numbered as this file needs (the master has its own decoding).
enum class DriveState : std::uint8_t {
  kNotReady, kSwitchOnDisabled, kReady, kSwitchedOn, kOperationEnabled, kQuickStopActive, kFault,
};
const char* to_string(DriveState s);

class VirtualDrives {
 public:
  // Worst case of one call: every node's 4 synchronous TPDOs and 4 event TPDOs at a SYNC.
  static constexpr int kMaxOut = 8 * kMaxVirtualDrives;
  explicit VirtualDrives(const VirtualDrivesConfig& cfg);
  ~VirtualDrives();
  VirtualDrives(const VirtualDrives&) = delete;
  VirtualDrives& operator=(const VirtualDrives&) = delete;

  // Power-on: every node sends its boot-up. Returns the frame count.
  int boot(std::int64_t now_ns, CanFrame* out);
  // One received frame; the replies (in order) into out. Returns the count (<= kMaxOut).
  int handle(const CanFrame& in, std::int64_t now_ns, CanFrame* out);
  // Wall-clock duties: heartbeats, consumer heartbeat and RPDO timers.
  int poll(std::int64_t now_ns, CanFrame* out);

  const VirtualDrivesCounters& counters() const { return counters_; }
  int count() const { return cfg_.count; }
  DriveState state(int i) const;
  std::uint8_t nmt_state(int i) const;  // 0x00 boot, 0x04 stopped, 0x05 operational, 0x7F pre-op
  bool held() const { return held_; }
  std::uint16_t last_emcy(int i) const;
  // Target torque (per mille, after the 0x6072 limit) in force at the instant node i last
  // entered "operation enabled" (also readable as object 0x2F01), and how often it did.
  std::int16_t enable_torque_pm(int i) const;
  std::uint32_t enables(int i) const;
  // Holding brake (0x60FE bit 0 when the master owns it via the mask 0x60FE:2, else the
  // drive's own logic: applied whenever not in operation enabled). The arm is held while any
  // brake is applied. brake_drops: how often node i had its brake open while its power stage
  // was not in operation enabled (a real arm would have fallen).
  bool brake_applied(int i) const;
  std::uint32_t brake_drops(int i) const;
  // now_ns of the last moment node i's brake went from open to applied (the boot's now_ns at
  // power-on, when it starts applied): "applied within the drive's reaction time" in tests.
  std::int64_t brake_applied_ns(int i) const;
  // The arm's true state (for tests): its kArmJoints joints.
  void plant_state(double* q_rad, double* qdot_rad_s) const;
  PlantClock clock() const { return cfg_.clock; }
  // Wall mode: node i's brake has gripped (the joint is held), and the torque (per mille of
  // 0x6076) its power stage applies now (the ramp's value during a ramped reaction).
  bool brake_gripped(int i) const;
  double applied_torque_pm(int i) const;
  // The true state of node i's joint (the arm's joint, or the node's own inertia).
  void joint_state(int i, double& q_rad, double& qdot_rad_s) const;

  struct Node;  // object dictionary + runtime state of one drive (in the .cpp)

 private:
  // virtual_drives.cpp: dispatch and the SYNC sequence.
  void on_sync(std::int64_t now_ns);
  void inject_planned_fault();
  // pdo_engine.cpp
  void send_sync_tpdos();
  void latch_rpdos();
  bool receive_rpdo(int i, const CanFrame& in, std::int64_t now_ns);
  // physics_coupling.cpp
  void step_physics();
  void sample_physics();
  void on_nmt(const CanFrame& in, std::int64_t now_ns);
  void on_sdo(int i, const CanFrame& in, std::int64_t now_ns);
  void emit(const CanFrame& f);
  void emit_events(int i);
  void emcy(int i, std::uint16_t code);
  void controlword(int i, std::uint16_t cw);
  void set_state(int i, DriveState s);
  void enter_fault(int i, std::uint16_t code);
  void abort_connection(int i, std::uint16_t code);
  void update_hold();
  void check_brake(int i);
  void reset_plant();
  void boot_node(int i, bool whole_node, std::int64_t now_ns);
  void hold_sdo_reply(int i, std::uint16_t index, int first, std::int64_t now_ns);
  void finish_boot(int i, std::int64_t now_ns);
  // wall_clock.cpp
  bool wall() const { return cfg_.clock == PlantClock::kWall; }
  void advance_wall(std::int64_t now_ns);
  void wall_step(double h_s);
  void watch_stop(int i, std::int64_t t_ns);
  void begin_stop(int i);
  // fault_reaction.cpp
  void begin_quick_stop(int i);
  bool begin_ramp(int i, DriveState to);
  void end_ramp(int i);

  VirtualDrivesConfig cfg_;
  std::unique_ptr<SerialArmPlant> plant_;
  std::unique_ptr<Node[]> nodes_;
  double inertia_q_rad_[kMaxVirtualDrives]{};  // nodes past kArmJoints (physics_coupling)
  double inertia_qdot_rad_s_[kMaxVirtualDrives]{};
  bool held_ = true;
  bool sample_only_ = true;
  std::int64_t now_ns_ = 0;       // the wall clock of the call in progress (brake timing)
  std::int64_t last_sync_ns_ = 0; // 0x1007 synchronous window: the last SYNC's arrival
  bool sync_seen_ = false;
  std::int64_t wall_t_ns_ = 0;    // wall mode: the instant the arm has been integrated to
  bool wall_started_ = false;
  CanFrame* out_ = nullptr;
  int out_n_ = 0;
  VirtualDrivesCounters counters_{};
};

}  // namespace aslpd::sim
