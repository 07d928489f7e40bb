// The paper's five-bar study (Section 4.2) wired from the rooms:
// FiveBarReference (A -> B -> C by inverse kinematics) -> AslPdController ->
// TickExecutive -> InProcessHal -> FiveBarPlant. Like SerialStudy:
// configure() allocates everything (store, trace buffers) and refuses a path
// that comes near a singularity; run_iteration() allocates nothing.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "aslpd/executive.hpp"
#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/reference.hpp"
#include "aslpd/sim/fivebar.hpp"
#include "aslpd/sim/fivebar_path.hpp"
#include "serial_study.hpp"  // TraceRow, Trace: the same per-tick rows as the serial study

namespace aslpd::tools {

// The firmware's Reference over the five-bar joint trajectory. The firmware
// must not depend on sim/, so the adapter lives with the tools that wire both.
// Cost of sample(): one IK and two 2x2 solves (FiveBarTrajectory::sample); no
// allocation. A point out of reach (only possible if check_trajectory was
// skipped) yields NaN, which the controller's finite/error guards turn into a
// safe stop instead of a silently wrong reference.
class FiveBarReference final : public Reference {
 public:
  FiveBarReference(const sim::FiveBarParams& params, const sim::SepticPath& path)
      : traj_(params, path) {}
  int joints() const override { return 2; }
  double duration_s() const override { return traj_.duration_s(); }
  void sample(double t_s, ReferenceSample& out) const override;
  const sim::FiveBarTrajectory& trajectory() const { return traj_; }

 private:
  sim::FiveBarTrajectory traj_;
};

// One line naming time, kind, condition number and configuration, for a
// refused trajectory (configure-time error message).
std::string describe_refusal(const sim::TrajectoryRefusal& r, double bound);

struct FiveBarStudyConfig {
  int iterations = 9;       // numbered 0 .. iterations-1
  // docs/fivebar.md: 8 -> 16 kHz moves no cell by more than 1.8 % (4 -> 8 kHz:
  // 3.6 %, all in the start transient of the last iterations, which is O(dt)).
  double rate_hz = 8000.0;
  int substeps = 1;         // RK4 sub-steps per tick
  int actuation_delay_ticks = 0;
  bool feedforward = true;  // false: plain PD with the same switched gains and guards
  // The kept path reading (docs/fivebar.md): quintic segments, rest at B.
  sim::ViaMode via = sim::ViaMode::stop_at_b;
  sim::PathProfile profile = sim::PathProfile::quintic;
  // How Table 2 enters the model (docs/fivebar.md, "Readings of Table 2").
  sim::Table2Reading reading{};
  sim::FiveBarGravity gravity = sim::FiveBarGravity::in_plane;
  int elbow1 = +1;  // working mode (docs/fivebar.md: elbows out)
  int elbow2 = -1;
  // Largest condition number (any kind, docs/fivebar.md) the reference may
  // reach; the A->B->C path peaks at 5.57 (chain 2 folded at A).
  double singularity_bound = 20.0;
  // Fig. 8 wants 2, 5, 8; the "nearly the same torques" check wants 5..8;
  // Figs. 6/7 show the error traces. 9 x 4000 rows x 120 B = 4.3 MB at 8 kHz.
  std::vector<int> trace_iterations{0, 1, 2, 3, 4, 5, 6, 7, 8};
};

class FiveBarStudy final : private TickObserver {
 public:
  FiveBarStudy() = default;
  // Returns a message on error (empty on success); allocation happens here.
  // Refuses a reference that comes near a singularity (time and configuration
  // in the message) before anything moves.
  std::string configure(const FiveBarStudyConfig& cfg);
  // The plant latching unhealthy (driven through a type II configuration) is
  // reported as kHalDeviceFault with the tick it was noticed at.
  IterationReport run_iteration(int iteration);
  const std::vector<Trace>& traces() const { return traces_; }
  const Trace* trace(int iteration) const;
  const FiveBarStudyConfig& config() const { return cfg_; }
  const sim::FiveBarParams& params() const { return params_; }
  const FiveBarReference& reference() const { return *reference_; }
  // Worst condition numbers along the reference (for the report).
  sim::FiveBarConditioning worst_conditioning() const { return worst_; }

 private:
  void on_tick(const TickRecord& r) override;

  FiveBarStudyConfig cfg_{};
  sim::FiveBarParams params_{};
  sim::FiveBarConditioning worst_{};
  std::unique_ptr<FiveBarReference> reference_;
  std::unique_ptr<sim::FiveBarPlant> plant_;
  std::unique_ptr<hal::InProcessHal> hal_;
  std::vector<double> store_storage_;
  AslPdController controller_{};
  TickExecutive executive_{};
  std::vector<Trace> traces_;
  Trace* active_trace_ = nullptr;
};

// The paper's five-bar gains: Kp0 = diag(20, 20), Kd0 = diag(12, 12),
// beta(j) = 2j (beta(0) = 1), guards wide enough never to bind on the paper's run.
ControllerConfig paper_fivebar_controller(double period_s, bool feedforward);

// RMS over the task of the difference between two torque traces, per joint
// (N m); NaN if the traces differ in length or are empty.
double torque_rms_difference_Nm(const Trace& a, const Trace& b, int joint);
// RMS of a torque trace, per joint (N m), to put the difference in proportion.
double torque_rms_Nm(const Trace& t, int joint);

// CSV writers shared by `reproduce parallel` and `report` (same columns as
// the serial study's). False on an I/O error.

}  // namespace aslpd::tools
