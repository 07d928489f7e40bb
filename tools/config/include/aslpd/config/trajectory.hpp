// Trajectory files: a CSV of time and, per joint, position, velocity and
// acceleration samples, validated before use, and the Reference that plays it.
//
// File format (docs/config.md): a header line
//   t_s,q1_rad,qdot1_rad_s,qddot1_rad_s2,q2_rad,qdot2_rad_s,qddot2_rad_s2,...
// then one row per sample; '#' lines and blank lines are ignored. Checks:
// t starts at 0 and strictly increases; sampling is uniform (else resampled
// onto the median step, with a warning); every value finite; velocity agrees
// with the derivative of position and acceleration with that of velocity
// (trapezoid rule per interval, within consistency_tolerance x the column's
// peak magnitude, plus a small absolute floor); |jerk| <= max_jerk_rad_s3 (the
// sampled face of assumption A1). Each failure names the row and column.
#pragma once

#include <string>
#include <vector>

#include "aslpd/config/diagnostic.hpp"
#include "aslpd/reference.hpp"

namespace aslpd::config {

struct TrajectoryFileConfig {
  std::string path;  // resolved relative to the config file's directory
  double max_jerk_rad_s3 = 1000.0;
  double consistency_tolerance = 0.02;  // share of the column's peak magnitude
};

// Uniformly sampled joint trajectory, row-major: sample r of joint i at
// [r * joints + i]. duration_s = (rows - 1) * dt_s.
struct TrajectoryData {
  int joints = 0;
  double dt_s = 0.0;
  std::vector<double> q_rad;
  std::vector<double> qdot_rad_s;
  std::vector<double> qddot_rad_s2;
  std::size_t rows() const {
    return joints > 0 ? q_rad.size() / static_cast<std::size_t>(joints) : 0;
  }
  double duration_s() const { return static_cast<double>(rows() - 1) * dt_s; }
};

// Parses and validates; appends diagnostics (file = name, line = the CSV
// line). expected_joints <= 0 accepts any joint count. True when no error.
bool parse_trajectory_csv(const std::string& text, const std::string& name,
                          const TrajectoryFileConfig& cfg, int expected_joints,
                          TrajectoryData& out, std::vector<Diagnostic>& diags);
bool load_trajectory_csv(const TrajectoryFileConfig& cfg, int expected_joints,
                         TrajectoryData& out, std::vector<Diagnostic>& diags);

// Plays a TrajectoryData. Between samples: cubic Hermite for q (from q and
// q' at both ends) and for q' (from q' and q''), linear for q''; so q and q'
// are C1 and exact at the samples. After the end the last sample is held.
// Cost of sample(): O(n), one division, no allocation, no search (uniform grid).
class SampledReference final : public Reference {
 public:
  SampledReference() = default;
  // Keeps a reference to `data` (it must outlive this object). False if the
  // data is empty or has more than kMaxJoints joints.
  bool configure(const TrajectoryData& data);

  int joints() const override { return data_ != nullptr ? data_->joints : 0; }
  double duration_s() const override { return data_ != nullptr ? data_->duration_s() : 0.0; }
  void sample(double t_s, ReferenceSample& out) const override;

 private:
  const TrajectoryData* data_ = nullptr;
};

}  // namespace aslpd::config
