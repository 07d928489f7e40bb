// What happens to the learned profile between iterations, so that learning
// stays stable past the paper's eight iterations:
//  1. best-so-far rollback: if an iteration's max |e| exceeds rollback_factor
//     times the best so far, the next iteration starts from the best profile
//     (a copy made between iterations) and the event is reported;
//  2. Q-filter (zero-phase low-pass) of the new profile, per learning joint;
//  3. clamp of the learned torque per joint;
//  4. stop criterion: max |e| below stop_tolerance_rad for stop_iterations
//     iterations in a row -> learning frozen on every joint, profile kept.
// Per-joint freeze is configured here too and applied by the controller.
//
// Memory: scratch of required_scratch() doubles (filter work area plus the
// best-profile copy), handed in at configure. Cost of after_iteration(): one
// filter pass per learning joint, one clamp pass and at most one profile copy
// (O(ticks x joints)); it runs in the gap between iterations, never on a tick.
#pragma once

#include <limits>

#include "aslpd/controller.hpp"
#include "aslpd/metrics.hpp"
#include "aslpd/q_filter.hpp"

namespace aslpd {

struct LearningConfig {
  static constexpr double kNone = std::numeric_limits<double>::infinity();
  bool q_filter_enabled = false;
  QFilterConfig q_filter{};
  double max_learned_torque_Nm[kMaxJoints] = {kNone, kNone, kNone, kNone, kNone, kNone,
                                              kNone, kNone, kNone, kNone, kNone, kNone};
  bool freeze[kMaxJoints]{};
  double stop_tolerance_rad = 0.0;  // 0: no stop criterion
  int stop_iterations = 1;
  double rollback_factor = kNone;   // > 1, or infinity: no rollback
};

struct LearningEvent {
  bool filtered = false;
  bool rolled_back = false;
  bool learning_stopped = false;  // this iteration triggered the stop
  long clamped_samples = 0;
  int best_iteration = -1;
  double best_max_abs_e_rad = 0.0;
};

class LearningSupervisor {
 public:
  static std::size_t required_scratch(const LearningConfig& cfg, std::size_t capacity_ticks,
                                      int joints, double rate_hz);
  // Errors: kConfigLimitInvalid (filter settings, clamp <= 0, rollback <= 1,
  // negative tolerance), kConfigCapacity (scratch), kConfigJointCount.
  Code configure(const LearningConfig& cfg, int joints, double rate_hz,
                 std::size_t capacity_ticks, std::span<double> scratch);
  // Applies the configured per-joint freeze to the controller (call once
  // after both are configured).
  void apply_freeze(AslPdController& controller) const;
  // After a completed (committed) iteration with its metrics.
  LearningEvent after_iteration(int iteration, const IterationMetrics& metrics,
                                AslPdController& controller);
  bool learning_stopped() const { return stopped_; }

 private:
  LearningConfig cfg_{};
  int joints_ = 0;
  QFilter filter_{};
  std::span<double> best_{};
  std::size_t best_ticks_ = 0;
  int best_iteration_ = -1;
  double best_e_ = 0.0;
  int below_tol_count_ = 0;
  bool stopped_ = false;
  bool configured_ = false;
};

}  // namespace aslpd
