// The one configuration file of a run (docs/config.md has every key, its unit
// and range). load_config() parses YAML, refuses unknown and duplicate keys,
// checks type and range of every value and the cross-field rules, and returns
// every problem it found, each located (file:line:column) and naming the key
// path and what was expected. Nothing here is on the tick path.
//
// Extension points for the CAN backends (issues 4 and 5): `backend.bus` holds
// the interface and bus timing, each joint carries its drive's node id and
// scaling; a new drive key goes into the joint's allowed-key table in
// config_load.cpp and into JointConfig, a new bus key into BusConfig.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "aslpd/config/diagnostic.hpp"
#include "aslpd/config/trajectory.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/gain_schedule.hpp"
#include "aslpd/limits.hpp"

namespace aslpd::config {

inline constexpr int kFormatVersion = 1;

enum class BackendKind : std::uint8_t { kInProcess, kSimCan, kCia402 };
enum class PlantModel : std::uint8_t { kSerialArm, kFiveBar };
enum class ReferenceKind : std::uint8_t { kPaperSerial, kFiveBarAbc, kTrajectoryFile };
// CiA 402 TPDO layout: statusword + position + velocity in two cyclic TPDOs,
// or position + velocity in one TPDO with the statusword event-driven.
enum class PdoLayout : std::uint8_t { kStatuswordCyclic, kStatuswordEvent };
// A drive's reaction to a fault or a stop (never zero torque): quick stop (the drive
// ramps down as 0x605A says) or disable voltage (its holding brake must hold the axis).
enum class SafeStop : std::uint8_t { kQuickStop, kDisableVoltage };
// The loop's model of the arm's gravity G(q) (issue 14): one model for the holding-torque
// preload before enable, the safe stop's holding torque and the return move. serial-arm-paper:
// the paper's two-link arm (Section 4.1, tools/aslpd/serial_arm_gravity.hpp); none: zero
// everywhere. A wrong model is a wrong torque, so a real arm must name it.
enum class GravityModelKind : std::uint8_t { kSerialArmPaper, kNone };

const char* to_string(BackendKind k);
const char* to_string(PlantModel m);
const char* to_string(ReferenceKind k);
const char* to_string(GravityModelKind g);

struct BusConfig {
  std::string interface;  // e.g. "can0", "vcan0"
  double bitrate_bit_s = 1'000'000.0;
  double max_load = 0.6;  // share of the bus a cycle may use
  PdoLayout pdo_layout = PdoLayout::kStatuswordCyclic;
  // sim-can: the virtual plant must answer each tick within this.
  double reply_timeout_s = 0.5;
  // cia402: the CANopen master on this bus (defaults: hal/cia402's Cia402Config).
  int master_node_id = 127;                 // our heartbeat, 0x700 + id
  double master_heartbeat_period_s = 0.1;   // we produce
  double master_heartbeat_timeout_s = 1.0;  // the drives' consumer of it (0x1016)
  double drive_heartbeat_period_s = 0.1;    // they produce (0x1017)
  double rpdo_timeout_s = 0.5;              // drives' RPDO event timer (0x1400:5)
  double tpdo_timeout_s = 0.25;             // bring-up / prepare waits for TPDOs
  double tpdo_window_s = 0.0;               // a SYNC's TPDOs due within this (0: period / 2)
  int stale_limit_cycles = 3;               // stale cycles in a row that are a fault
  // The master's lockstep with a SYNC-locked virtual plant (Cia402Config::lockstep_tpdo_wait):
  // never for real drives. Unset (lockstep_set false): backend.virtual_drives decides.
  bool lockstep = false;
  bool lockstep_set = false;
  double safe_stop_confirm_s = 0.2;         // wait for the drives to confirm a safe stop
};

struct BackendConfig {
  BackendKind kind = BackendKind::kInProcess;
  // In-process (and the virtual plant behind sim-can): which model and how.
  PlantModel plant = PlantModel::kSerialArm;
  double disturbance_scale = 1.0;
  int substeps = 1;
  int actuation_delay_ticks = 0;
  BusConfig bus{};  // sim-can and cia402 only
  // cia402 only: the drives are `aslpd plant --protocol cia402` (virtual), which have the
  // simulation-reset object 0x2F00; the opt-in that task.between_iterations.mode: reset needs.
  bool virtual_drives = false;
  // cia402 only: a drive found in Fault at bring-up is reset (a note) instead of refused
  // (hal/cia402 Cia402Config::clear_faults; `aslpd run --clear-faults` sets it too).
  bool clear_faults = false;
  // cia402 only: SYNCs of an iteration within which every drive's statusword bit 12 ("follows
  // the command value") must be set (Cia402Config::follows_command_syncs).
  int follows_command_syncs = 5;
};

// Per joint: identity, drive calibration and the hardware torque limit.
struct JointConfig {
  std::string name;
  int node_id = 0;                          // CANopen node id 1..127; 0 = none (in-process)
  std::int64_t encoder_counts_per_rev = 0;  // 0 = not given
  double gear_ratio = 1.0;                  // motor turns per joint turn
  int sign = 1;                             // +1 or -1: joint direction vs motor
  double offset_rad = 0.0;                  // joint angle at encoder zero
  double motor_rated_torque_Nm = 0.0;       // 0x6076; 0 = not given
  double max_torque_Nm = std::numeric_limits<double>::infinity();  // joint side saturation
  JointLimits limits{};  // max_torque_Nm is copied in here
  // cia402 only: the drive (defaults: hal/cia402's DriveConfig).
  std::int64_t velocity_units_per_rev_s = 0;  // 0x606C units per motor rev/s; 0 = increments/s
  bool velocity_from_position = false;        // derive q' from positions (coarse 0x606C)
  // false: bring-up refuses a drive whose 0x6076 / 0x608F / 0x6091 differ from
  // motor_rated_torque_Nm / encoder_counts_per_rev / gear_ratio by more than 0.1 %;
  // true: the drive's values are used (and printed as notes).
  bool scale_from_drive = false;
  double max_velocity_rad_s = 20.0;           // joint side; sets 0x6080
  double sdo_timeout_s = 1.0;                 // per SDO attempt
  int sdo_retries = 2;                        // extra attempts after a timeout
  double boot_timeout_s = 5.0;
  double heartbeat_timeout_s = 1.0;  // no heartbeat from the drive -> fault
  double state_timeout_s = 1.0;      // per power-state transition
  SafeStop safe_stop = SafeStop::kQuickStop;
  int quick_stop_option = 2;        // 0x605A
  int abort_connection_option = 1;  // 0x6007
  // Fault reactions (hal/cia402 drive_options.cpp, docs/cia402.md "Fault reactions").
  int shutdown_option = 1;            // 0x605B: slow down, then power stage off
  int disable_operation_option = 1;   // 0x605C: the same
  int fault_reaction_option = 2;      // 0x605E: quick-stop ramp
  bool coast_allowed = false;         // accept 0 (motor free to rotate) in 0x605A / 0x605E
  std::int64_t sync_window_us = 0;    // 0x1007: 0 = off; else >= the SYNC period
  bool follows_command_bit = true;    // the drive implements statusword bit 12 (CST)
  // Holding brake under the master's control through 0x60FE (hal/cia402 DriveConfig
  // brake_control, brake_release_s, brake_apply_s); false: the drive's own brake logic.
  bool brake_control = false;
  double brake_release_s = 0.05;  // mechanical release time, waited after enable
  double brake_apply_s = 0.05;    // engage time, waited before the power stage goes off
  // The drive's EDS (CiA 306), resolved against the configuration file's directory; empty:
  // none. Validation only: the configuration is checked against it (config_eds.cpp).
  std::string eds_path;
};

// Between iterations (assumption A2): the simulated plant's reset to the task's start, or
// on a real arm the return move (firmware ReturnMove) from where the run-out left the arm.
enum class BetweenIterations : std::uint8_t { kReset, kReturnMove };
struct BetweenIterationsConfig {
  BetweenIterations mode = BetweenIterations::kReset;
  // The return move (mode return-move only); defaults: `reproduce serial --return-move`.
  bool gravity_compensation = true;  // G(q) of the serial arm's model; false: the learned hold
  double max_velocity_rad_s = 1.0;   // every joint's bound on the move's reference
  double max_acceleration_rad_s2 = 4.0;
  double position_tolerance_rad = 2e-3;    // settled: |q - q0| within this ...
  double velocity_tolerance_rad_s = 1e-2;  // ... and |q'| below this ...
  double settle_s = 0.2;                   // ... for this long without a break
  double timeout_s = 15.0;                 // not settled by then: fault (exit 3)
  double max_error_rad = 0.5;              // |q_r - q| guard while moving and settling
  // Per joint; the loader fills in the paper arm's (400, 200), (80, 40), (500, 500) for two
  // joints when the file gives none (kReturnMoveKp..), and requires them otherwise.
  std::vector<double> kp_Nm_per_rad;
  std::vector<double> kd_Nm_s_per_rad;
  std::vector<double> max_torque_Nm;
};
// The defaults of the return move's per-joint lists for the paper's two-link arm (the
// values `reproduce serial --return-move` uses).
inline constexpr double kReturnMoveKp_Nm_per_rad[2] = {400.0, 200.0};
inline constexpr double kReturnMoveKd_Nm_s_per_rad[2] = {80.0, 40.0};
inline constexpr double kReturnMoveMaxTorque_Nm[2] = {500.0, 500.0};

struct TaskConfig {
  ReferenceKind reference = ReferenceKind::kPaperSerial;
  TrajectoryFileConfig trajectory{};
  double rate_hz = 4000.0;
  int iterations = 9;
  Pacing pacing = Pacing::kFreeRunning;
  // Run-up from rest into the reference and run-out to rest (RunUpReference); 0: none.
  // The task learned is all of it: run-up + reference + run-out.
  double run_up_s = 0.0;
  double run_out_s = 0.0;
  BetweenIterationsConfig between_iterations{};
  // task.gravity_model: the arm the task moves, for the preload, the safe stop and the return
  // move. When not given (gravity_model_given false) the loader fills in the plant's
  // (serial-arm: serial-arm-paper, fivebar: none), except on a real arm (cia402,
  // virtual_drives false), where the key is required.
  GravityModelKind gravity_model = GravityModelKind::kSerialArmPaper;
  bool gravity_model_given = false;
  // The production loop (issue 20, docs/timing.md). task.max_overruns: an iteration with
  // more overruns (paced) is not committed to the feedforward store; -1: no limit. When not
  // given the run resolves it: 0 on real drives (cia402 on an interface that is not a
  // virtual one, tools/aslpd/production_loop.hpp), -1 elsewhere.
  std::int64_t max_overruns = -1;
  bool max_overruns_given = false;
  // task.stale_policy / task.stale_hold_max_ticks: ExecutiveConfig's; stop everywhere unless
  // the file says hold.
  StalePolicy stale_policy = StalePolicy::kStop;
  std::int64_t stale_hold_max_ticks = 3;
};

// `realtime:` (issue 20): the loop thread's real-time set-up, applied by `run` (and
// `reproduce ... --backend cia402` from its options) through hal::RtSetup before the first
// tick. Each step optional; strict: on real drives a step not applied refuses the run.
struct RealtimeConfig {
  bool given = false;            // the section is present
  int priority = 0;              // SCHED_FIFO 1..99; 0: no SCHED_FIFO
  int cpu = -1;                  // 0..63: pin the loop thread; -1: no pinning
  bool lock_memory = false;      // mlockall(MCL_CURRENT | MCL_FUTURE)
  int dma_latency_us = -1;       // >= 0: hold /dev/cpu_dma_latency there; -1: leave it
  bool strict = false;           // on real drives: refuse to start when a step is denied
};

// The robust variant of issue 6 (docs/robust-learning.md); `enabled` false is exactly the
// paper's law. The gain bound needs the nominal inertia model: serial-arm plant only.
enum class GainBoundMode : std::uint8_t { kCap, kRefuse, kOff };
struct RobustConfig {
  bool enabled = false;  // the `controller.robust` section is present
  GainBoundMode gain_bound = GainBoundMode::kCap;
  double bound_safety = 0.5;  // fraction of the stability limit beta may reach
  bool q_filter = true;       // zero-phase Butterworth between iterations
  double q_filter_cutoff_hz = 20.0;
  int q_filter_order = 2;  // 2, 4, 6 or 8
};

struct ControllerSection {
  std::vector<double> kp0_Nm_per_rad;
  std::vector<double> kd0_Nm_s_per_rad;
  ScheduleConfig schedule{};
  bool feedforward = true;
  std::int64_t feedforward_capacity_ticks = 1'000'000;  // budget per bank
  RobustConfig robust{};
};

struct LoggingConfig {
  std::string out_dir = "out/run";  // resolved relative to the working directory
  std::vector<int> trace_iterations{};
};

struct ProfileConfig {
  std::string path;                  // empty: persistence off
  bool load = true;                  // load at start when the file exists
  double ramp_in_s = 0.5;            // a loaded profile is ramped in over this
  bool allow_other_backend = false;  // accept a profile learned on another backend
};

struct Config {
  std::string source;  // the file it came from
  int format_version = kFormatVersion;
  BackendConfig backend{};
  std::vector<JointConfig> joints;
  ControllerSection controller{};
  TaskConfig task{};
  LoggingConfig logging{};
  ProfileConfig profile{};
  RealtimeConfig realtime{};

  int joint_count() const { return static_cast<int>(joints.size()); }
  // Real drives moving a real arm (cia402 without backend.virtual_drives): where the
  // hardware policies of issue 14 apply (bounded beta, a named gravity model).
  bool real_arm_backend() const {
    return backend.kind == BackendKind::kCia402 && !backend.virtual_drives;
  }
};

struct LoadResult {
  Config config{};
  std::vector<Diagnostic> diagnostics;  // errors and warnings, in file order
  TrajectoryData trajectory{};          // filled for a trajectory-file reference
  bool io_error = false;                // the file could not be read at all
  bool ok() const;                      // no errors (warnings allowed)
};

// Reads and validates `path`; the trajectory file of the task is loaded and
// validated too (its problems are diagnostics of the trajectory file).
LoadResult load_config(const std::string& path);
// Same, from text (tests); `name` stands in for the file name in messages and
// `base_dir` for the directory relative paths are resolved against.
LoadResult load_config_text(const std::string& text, const std::string& name,
                            const std::string& base_dir = ".");

// Bits on the bus per control cycle for the configured backend (worst-case
// bit stuffing, 11-bit identifiers); 0 for in-process. Used by the rate check.
double bus_bits_per_cycle(const Config& cfg);

// Task duration tf, seconds: 5 s for paper-serial, 0.5 s for fivebar-abc,
// the file's for a trajectory; plus task.run_up_s and task.run_out_s.
double task_duration_s(const LoadResult& res);

// The controller configuration the file describes (gains, schedule, limits).
ControllerConfig to_controller_config(const Config& cfg);

// The actuation delay the loop sees on the cia402 backend, whole ticks: the synchronous
// RPDO acts at the next SYNC (as tools/aslpd BackendHolder::delay_ticks() says).
inline constexpr int kCia402DelayTicks = 1;

// FNV-1a 64 hashes for the learned-profile header: of the reference the task
// describes (kind, and the trajectory samples if any) and of the plant or
// drive calibration (backend, model, disturbance, per-joint scaling).
std::uint64_t reference_hash(const Config& cfg, const TrajectoryData& trajectory);
std::uint64_t calibration_hash(const Config& cfg);

}  // namespace aslpd::config
