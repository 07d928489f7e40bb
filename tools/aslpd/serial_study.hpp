// The paper's serial-arm study (Section 4.1, Table 1) wired from the rooms:
// SinusoidReference -> AslPdController -> TickExecutive -> InProcessHal ->
// SerialArmPlant. configure() allocates everything (store, trace buffers);
// run_iteration() allocates nothing (the zero-allocation test holds it to it).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "aslpd/executive.hpp"
#include "aslpd/gain_bound.hpp"
#include "aslpd/learning_supervisor.hpp"
#include "aslpd/return_move.hpp"
#include "aslpd/run_up_reference.hpp"
#include "aslpd/sim/measured_plant.hpp"
#include "aslpd/sim/serial_arm.hpp"
#include "backend_study.hpp"

namespace aslpd::tools {

struct SerialStudyConfig {
  Backend backend = Backend::kInProcess;
  std::string iface = "vcan0";   // sim-can only
  double reply_timeout_s = 0.5;  // sim-can only: the plant must answer within this
  // cia402 only: the drives (node ids, scales, limits, timeouts); see paper_cia402_config().
  // cia402_bus: use this bus instead of opening `iface` (tests connect drives in memory).
  cia402::Cia402Config cia402{};
  hal::CanBus* cia402_bus = nullptr;
  int iterations = 9;        // numbered 0 .. iterations-1
  double rate_hz = 4000.0;   // see README: 4 -> 8 kHz moves no cell > 2 %
  double disturbance = 1.0;  // a in d1 = a 0.3 sin t, d2 = a 0.1 (1 - e^-t)
  int substeps = 1;          // RK4 sub-steps per tick
  int actuation_delay_ticks = 0;
  bool feedforward = true;  // false: plain PD with the same guards
  std::vector<int> trace_iterations{0, 6, 8};
  // Encoder-like noise and quantisation in the simulated plant (off: ideal).
  sim::SensorModel sensor{};
  // The robust variant: beta capped at the computed gain bound and the stored
  // profile Q-filtered between iterations. Off: exactly the paper's law.
  bool robust = false;
  bool q_filter = true;                    // robust only: false leaves just the gain cap
  double beta_cap = __builtin_huge_val();  // explicit cap on beta, either mode
  double bound_safety = 0.5;               // fraction of the stability limit
  LearningConfig learning{};               // used when robust (q_filter_enabled set by robust)
  // A real arm between iterations (issue 5). run_up_s / run_out_s > 0: the sinusoid gets a
  // run-up from rest and a run-out to rest (RunUpReference) and the task is learned over
  // all of it. return_move: the backend no longer resets the plant (in-process: no reset;
  // cia402: no 0x2F00); the executive drives the arm back to the start and waits until it
  // settles, with PD + the serial arm's gravity (return_gravity = false: the learned hold
  // torque instead). Needs a task that starts at rest (a run-up).
  double run_up_s = 0.0;
  double run_out_s = 0.0;
  bool return_move = false;
  bool return_gravity = true;
  double return_max_velocity_rad_s = 1.0;
  double return_max_acceleration_rad_s2 = 4.0;
  double return_position_tolerance_rad = 2e-3;
  double return_velocity_tolerance_rad_s = 1e-2;
  double return_settle_s = 0.2;
  double return_timeout_s = 15.0;
  double return_max_error_rad = 0.5;
  // Per joint: the move's PD gains and torque bound (the paper's arm; `run CONFIG` takes
  // them from task.between_iterations).
  std::vector<double> return_kp_Nm_per_rad{400.0, 200.0};
  std::vector<double> return_kd_Nm_s_per_rad{80.0, 40.0};
  std::vector<double> return_max_torque_Nm{500.0, 500.0};
  // The production loop (issue 20; `reproduce serial --paced --max-overruns`): paced on
  // `clock` (the caller's, e.g. hal::PosixClock; required when paced), and an iteration with
  // more overruns than max_overruns is not committed (-1: no limit).
  Pacing pacing = Pacing::kFreeRunning;
  hal::Clock* clock = nullptr;
  std::int64_t max_overruns = -1;
};

// The return move of the study's settings (configure_return_move, shared with `run CONFIG`).
ReturnMoveSpec return_move_spec(const SerialStudyConfig& cfg);

// One per-tick row of a trace, for Figs. 2 and 3.
struct TraceRow {
  double t_s;
  double q_d_rad[2];
  double q_rad[2];
  double qdot_d_rad_s[2];
  double qdot_rad_s[2];
  double e_rad[2];
  double edot_rad_s[2];
  double torque_Nm[2];
};

struct Trace {
  int iteration = -1;
  std::vector<TraceRow> rows;  // reserved at configure, filled without allocation
};

class SerialStudy final : private TickObserver {
 public:
  SerialStudy() = default;
  // Returns a message on error (empty on success); allocation happens here.
  std::string configure(const SerialStudyConfig& cfg);
  IterationReport run_iteration(int iteration);
  // After a failed configure(): the bus or the virtual plant was not there
  // (exit code 4), as opposed to a bad configuration (exit code 2).
  bool bus_unavailable() const { return bus_unavailable_; }
  const std::vector<Trace>& traces() const { return traces_; }
  const SerialStudyConfig& config() const { return cfg_; }
  hal::Hal& hal() { return backend_.hal(); }
  BackendHolder& backend() { return backend_; }
  // The in-process backend, or nullptr when running over CAN.
  hal::InProcessHal* inprocess_hal() { return backend_.inprocess_hal(); }
  // The sim-can backend, or nullptr when running in-process.
  hal::SimCanHal* sim_can_hal() { return backend_.sim_can_hal(); }
  // The CiA 402 backend, or nullptr.
  cia402::Cia402Hal* cia402_hal() { return backend_.cia402_hal(); }
  // The gain bound computed at configure (whether or not it was applied).
  const GainBound& gain_bound() const { return bound_; }
  bool beta_capped() const { return capped_; }
  double beta_cap() const { return cap_; }
  AslPdController& controller() { return controller_; }
  // The task the loop runs (the sinusoid, or it with run-up and run-out).
  const Reference& reference() const { return *task_; }

 private:
  void on_tick(const TickRecord& r) override;

  SerialStudyConfig cfg_{};
  SinusoidReference reference_{};
  RunUpReference extended_{};
  const Reference* task_ = &reference_;
  std::unique_ptr<hal::GravityModel> gravity_;
  ReturnMove return_move_{};
  std::unique_ptr<sim::SerialArmPlant> plant_;
  BackendHolder backend_;  // after plant_: its HAL refers to the plant
  bool bus_unavailable_ = false;
  std::vector<double> supervisor_scratch_;
  LearningSupervisor supervisor_{};
  GainBound bound_{};
  bool capped_ = false;
  double cap_ = 0.0;
  std::vector<double> store_storage_;
  AslPdController controller_{};
  TickExecutive executive_{};
  std::vector<Trace> traces_;
  Trace* active_trace_ = nullptr;
};

// The studies' CSV files: iterations.csv (header
// iteration,joint,max_abs_e_rad,max_abs_edot_rad_s,rms_e_rad) and per-tick traces.
bool write_iterations_csv(const std::string& path, const std::vector<IterationReport>& reports);
bool write_trace_csv(const std::string& path, const Trace& t);

// Default controller configuration for the paper's arm: Kp0 = Kd0 = diag(20, 10),
// beta(j) = 2j, guards wide enough never to bind on the paper's run.
ControllerConfig paper_serial_controller(double period_s, bool feedforward);

// The serial arm on two identical CiA 402 drives (node ids 1, 2): 200 N m rated torque
// (0.2 N m steps), 2^20-increment encoders, 0x606C in increments/s, gear 1; limits and
// watchdogs generous for the software-emulated VM.
cia402::Cia402Config paper_cia402_config();
// The in-process sensor model with the same torque, position and velocity quantisation
// as those drives (joint 1's scale; paper_cia402_config() gives both joints the same).
sim::SensorModel cia402_equivalent_sensor(const cia402::Cia402Config& c);

// The loop's nominal inertia model of the serial arm (for the gain bound).
class SerialArmInertia final : public InertiaModel {
 public:
  explicit SerialArmInertia(const sim::SerialArmParams& p) : model_(p) {}
  int joints() const override { return 2; }
  void inertia(const JointVector& q_rad, JointMatrix& d_kgm2) const override;

 private:
  sim::SerialArmModel model_;
};

}  // namespace aslpd::tools
