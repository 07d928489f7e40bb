// Pieces of `aslpd run` that are not the run itself: the per-tick trace recorder
// (buffers reserved and touched at configure, filled without allocation), the
// iterations.csv writer (the format of `reproduce serial`) and the learned-profile
// header the run expects. Included by cmd_run.cpp only.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "aslpd/config/config.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/profile/profile.hpp"

namespace aslpd::cli::run_support {

using config::Config;

// Per-tick trace of selected iterations into buffers reserved at configure.
class TraceRecorder final : public TickObserver {
 public:
  void configure(const std::vector<int>& iterations, int joints, std::size_t ticks) {
    n_ = static_cast<std::size_t>(joints);
    for (int it : iterations) {
      traces_.push_back({it, std::vector<double>((1 + 5 * n_) * ticks)});
      traces_.back().values.clear();  // keeps (and has touched) the capacity
    }
  }
  void begin(int iteration) {
    active_ = nullptr;
    for (auto& t : traces_) {
      if (t.iteration == iteration) active_ = &t;
    }
    if (active_ != nullptr) active_->values.clear();
  }
  void on_tick(const TickRecord& r) override {
    if (active_ == nullptr || active_->values.size() + 1 + 5 * n_ > active_->values.capacity())
      return;
    std::vector<double>& v = active_->values;
    v.push_back(r.t_s);
    const int n = static_cast<int>(n_);
    for (int i = 0; i < n; ++i) v.push_back(r.ref->q_rad(i));
    for (int i = 0; i < n; ++i) v.push_back(r.state->q_rad(i));
    for (int i = 0; i < n; ++i) v.push_back(r.out->e_rad(i));
    for (int i = 0; i < n; ++i) v.push_back(r.out->edot_rad_s(i));
    for (int i = 0; i < n; ++i) v.push_back(r.out->torque_Nm(i));
  }
  bool write(const std::filesystem::path& dir) const {
    bool good = true;
    for (const auto& t : traces_) {
      if (t.values.empty()) continue;
      std::FILE* f =
          std::fopen((dir / ("trace_iter" + std::to_string(t.iteration) + ".csv")).c_str(), "w");
      if (f == nullptr) return false;
      std::fprintf(f, "t_s");
      for (auto [name, unit] : {std::pair{"q_d", "rad"},
                                {"q", "rad"},
                                {"e", "rad"},
                                {"edot", "rad_s"},
                                {"torque", "Nm"}}) {
        for (std::size_t i = 1; i <= n_; ++i) std::fprintf(f, ",%s%zu_%s", name, i, unit);
      }
      const std::size_t w = 1 + 5 * n_;
      for (std::size_t r = 0; r + w <= t.values.size(); r += w) {
        std::fprintf(f, "\n%.6f", t.values[r]);
        for (std::size_t c = 1; c < w; ++c) std::fprintf(f, ",%.9g", t.values[r + c]);
      }
      std::fputc('\n', f);
      good = std::fclose(f) == 0 && good;
    }
    return good;
  }

 private:
  struct Trace {
    int iteration;
    std::vector<double> values;
  };
  std::size_t n_ = 0;
  std::vector<Trace> traces_;
  Trace* active_ = nullptr;
};

// Same format as `reproduce serial` writes: the example test compares them.
inline bool write_iterations_csv(const std::filesystem::path& path,
                                 const std::vector<IterationReport>& reps) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "iteration,joint,max_abs_e_rad,max_abs_edot_rad_s,rms_e_rad\n");
  for (const IterationReport& r : reps) {
    for (int i = 0; i < r.metrics.joints; ++i) {
      std::fprintf(f, "%d,%d,%.9g,%.9g,%.9g\n", r.iteration, i + 1, r.metrics.max_abs_e_rad[i],
                   r.metrics.max_abs_edot_rad_s[i], r.metrics.rms_e_rad(i));
    }
  }
  return std::fclose(f) == 0;
}

inline profile::ProfileHeader expected_header(const config::LoadResult& res, std::size_t ticks) {
  const Config& c = res.config;
  profile::ProfileHeader h{};
  h.joints = static_cast<std::uint32_t>(c.joint_count());
  h.samples = ticks;
  h.rate_hz = c.task.rate_hz;
  h.duration_s = static_cast<double>(ticks) / c.task.rate_hz;
  for (std::size_t i = 0; i < c.joints.size(); ++i) {
    h.kp0_Nm_per_rad[i] = c.controller.kp0_Nm_per_rad[i];
    h.kd0_Nm_s_per_rad[i] = c.controller.kd0_Nm_s_per_rad[i];
  }
  h.schedule_kind = static_cast<std::uint32_t>(c.controller.schedule.kind);
  h.schedule_a = c.controller.schedule.a;
  h.schedule_b = c.controller.schedule.b;
  h.schedule_r = c.controller.schedule.r;
  h.schedule_cap = c.controller.schedule.cap;
  h.feedback_delay_ticks = c.backend.actuation_delay_ticks;
  h.backend_kind = static_cast<std::uint32_t>(c.backend.kind);
  h.reference_hash = config::reference_hash(c, res.trajectory);
  h.calibration_hash = config::calibration_hash(c);
  return h;
}

}  // namespace aslpd::cli::run_support
