#include "aslpd/learning_supervisor.hpp"

#include <cmath>

namespace aslpd {

std::size_t LearningSupervisor::required_scratch(const LearningConfig& cfg,
                                                 std::size_t capacity_ticks, int joints,
                                                 double rate_hz) {
  const std::size_t best = capacity_ticks * static_cast<std::size_t>(joints);
  (void)rate_hz;
  const std::size_t filt = cfg.q_filter_enabled ? QFilter::required_scratch(capacity_ticks) : 0;
  return best + filt;
}

Code LearningSupervisor::configure(const LearningConfig& cfg, int joints, double rate_hz,
                                   std::size_t capacity_ticks, std::span<double> scratch) {
  configured_ = false;
  if (joints < 1 || joints > kMaxJoints) return Code::kConfigJointCount;
  for (int i = 0; i < joints; ++i) {
    if (!(cfg.max_learned_torque_Nm[i] > 0.0)) return Code::kConfigLimitInvalid;
  }
  if (!(cfg.rollback_factor > 1.0) || !(cfg.stop_tolerance_rad >= 0.0) ||
      cfg.stop_iterations < 1) {
    return Code::kConfigLimitInvalid;
  }
  if (scratch.size() < required_scratch(cfg, capacity_ticks, joints, rate_hz)) {
    return Code::kConfigCapacity;
  }
  const std::size_t best = capacity_ticks * static_cast<std::size_t>(joints);
  best_ = scratch.subspan(0, best);
  if (cfg.q_filter_enabled) {
    if (const Code c = filter_.configure(cfg.q_filter, rate_hz, scratch.subspan(best),
                                         capacity_ticks);
        !ok(c)) {
      return c;
    }
  }
  cfg_ = cfg;
  joints_ = joints;
  best_ticks_ = 0;
  best_iteration_ = -1;
  best_e_ = 0.0;
  below_tol_count_ = 0;
  stopped_ = false;
  configured_ = true;
  return Code::kOk;
}

void LearningSupervisor::apply_freeze(AslPdController& controller) const {
  for (int i = 0; i < joints_; ++i) controller.set_learning_frozen(i, cfg_.freeze[i] || stopped_);
}

LearningEvent LearningSupervisor::after_iteration(int iteration, const IterationMetrics& metrics,
                                                  AslPdController& controller) {
  LearningEvent ev{};
  if (!configured_) return ev;
  FeedforwardStore& store = controller.mutable_store();
  const double e = metrics.max_abs_e_all_rad();

  if (best_iteration_ >= 0 && std::isfinite(cfg_.rollback_factor) &&
      e > cfg_.rollback_factor * best_e_) {
    // Start the next iteration from the best profile instead of this one.
    store.load_previous(std::span<const double>(best_.data(), best_ticks_ * static_cast<std::size_t>(joints_)),
                        best_ticks_);
    ev.rolled_back = true;
    ev.best_iteration = best_iteration_;
    ev.best_max_abs_e_rad = best_e_;
    return ev;
  }

  std::span<double> profile = store.previous_profile_mutable();
  const std::size_t ticks = store.previous_length();
  for (int j = 0; j < joints_; ++j) {
    if (controller.learning_frozen(j)) continue;  // a frozen profile is not re-filtered
    if (cfg_.q_filter_enabled) {
      filter_.apply(profile, ticks, joints_, j);
      ev.filtered = true;
    }
    const double m = cfg_.max_learned_torque_Nm[j];
    if (std::isfinite(m)) {
      for (std::size_t k = 0; k < ticks; ++k) {
        double& v = profile[k * static_cast<std::size_t>(joints_) + static_cast<std::size_t>(j)];
        if (v > m || v < -m) {
          v = v > m ? m : -m;
          ++ev.clamped_samples;
        }
      }
    }
  }

  if (best_iteration_ < 0 || e < best_e_) {
    for (std::size_t i = 0; i < profile.size() && i < best_.size(); ++i) best_[i] = profile[i];
    best_ticks_ = ticks;
    best_iteration_ = iteration;
    best_e_ = e;
  }
  ev.best_iteration = best_iteration_;
  ev.best_max_abs_e_rad = best_e_;

  if (cfg_.stop_tolerance_rad > 0.0 && !stopped_) {
    below_tol_count_ = e < cfg_.stop_tolerance_rad ? below_tol_count_ + 1 : 0;
    if (below_tol_count_ >= cfg_.stop_iterations) {
      stopped_ = true;
      ev.learning_stopped = true;
      apply_freeze(controller);
    }
  }
  return ev;
}

}  // namespace aslpd
