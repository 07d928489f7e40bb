// The A -> B -> C task of Section 4.2: an end-effector path through
// A (0.7, 0.3), B (0.6, 0.4), C (0.5, 0.5), 0.25 s between points, matching
// position, velocity and acceleration at the points and third-order
// continuous (assumption A1), and its joint references by inverse kinematics.
// Boundary conditions and the alternative at B: docs/fivebar.md.
//
// Nothing here allocates or throws after configure: the joint reference can
// sit behind the firmware's Reference interface and be sampled every tick.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <span>

#include "aslpd/sim/fivebar.hpp"

namespace aslpd::sim {

// Position and its first three time derivatives at a knot.
struct PathKnot {
  double t_s = 0.0;
  Eigen::Vector2d x_m{Eigen::Vector2d::Zero()};
  Eigen::Vector2d v_m_s{Eigen::Vector2d::Zero()};
  Eigen::Vector2d a_m_s2{Eigen::Vector2d::Zero()};
  Eigen::Vector2d j_m_s3{Eigen::Vector2d::Zero()};
};

inline constexpr int kMaxPathKnots = 8;

// Piecewise degree-7 Hermite curve in the plane: on each segment the unique
// septic matching position, velocity, acceleration and jerk at both knots, so
// the curve is C3 at every knot (C-infinity inside a segment). Memory: one
// 8x2 coefficient block per segment, fixed capacity kMaxPathKnots - 1.
class SepticPath {
 public:
  // False (and the path left empty) unless 2 <= knots.size() <= kMaxPathKnots
  // and the knot times strictly increase.
  bool configure(std::span<const PathKnot> knots);
  bool empty() const { return segments_ == 0; }
  double start_s() const { return t_[0]; }
  double end_s() const { return t_[static_cast<std::size_t>(segments_)]; }

  // Outside [start_s, end_s] the end point is held at rest (v = a = j = 0).
  void sample(double t_s, Eigen::Vector2d& x_m, Eigen::Vector2d& v_m_s, Eigen::Vector2d& a_m_s2,
              Eigen::Vector2d& j_m_s3) const;

 private:
  using Coeffs = Eigen::Matrix<double, 8, 2>;  // row k: tau^k coefficient, tau in [0, 1]
  std::array<Coeffs, kMaxPathKnots - 1> c_{};
  std::array<double, kMaxPathKnots> t_{};
  int segments_ = 0;
};

// What the path does at the middle point B.
enum class ViaMode {
  // Main choice: B is passed without stopping, with the velocity, acceleration
  // (zero) and jerk that the single rest-to-rest septic from A to C has at
  // t_B. Needs B at the midpoint of A and C reached at mid-time, as in the
  // paper (A, B, C are equally spaced on the line x + y = 1).
  pass_through,
  // Alternative: rest (v = a = j = 0) at B; each segment is a rest-to-rest septic.
  stop_at_b,
};

struct AbcTask {
  Eigen::Vector2d a_m{0.7, 0.3};
  Eigen::Vector2d b_m{0.6, 0.4};
  Eigen::Vector2d c_m{0.5, 0.5};
  double segment_s = 0.25;  // A->B and B->C each; tf = 2 segment_s
  ViaMode via = ViaMode::pass_through;
};

// Rest (v = a = j = 0) at A (t = 0) and C (t = tf). False if the task is
// malformed (segment_s <= 0, or pass_through with B off the A-C midpoint by
// more than 1 um).
bool make_abc_path(const AbcTask& task, SepticPath& out);

// Why a trajectory was refused: where, what, and how badly.
struct TrajectoryRefusal {
  double t_s = 0.0;
  FiveBarSingularity kind = FiveBarSingularity::none;
  double condition = 0.0;  // the offending condition number (inf if unreachable)
  Eigen::Vector2d x_m{Eigen::Vector2d::Zero()};
  FiveBarPose pose;  // valid unless kind == unreachable
};

// Joint references of the five-bar along a Cartesian path:
//   q = IK(x) in the working mode of the params,
//   (phi_prox', phi_dist')  = Jc^-1 x'                 per chain,
//   (phi_prox'', phi_dist'') = Jc^-1 (x'' - Jc' (phi')) per chain,
// with Jc the chain Jacobian (exact; no differencing). Angles are unwrapped
// to within pi of the configuration at the path start.
// Cost of sample(): one IK (two acos, four atan2) and two 2x2 solves.
class FiveBarTrajectory {
 public:
  FiveBarTrajectory(const FiveBarParams& params, const SepticPath& path);

  // Time runs from 0 at the path start; tf = end - start.
  double duration_s() const { return path_.end_s() - path_.start_s(); }
  const SepticPath& path() const { return path_; }
  const FiveBarKinematics& kinematics() const { return kin_; }

  // False if the path point is out of reach at t_s (outputs then untouched).
  bool sample(double t_s, Eigen::Vector2d& q_rad, Eigen::Vector2d& qdot_rad_s,
              Eigen::Vector2d& qddot_rad_s2) const;
  // Same, plus the full pose (passive angles, x).
  bool sample(double t_s, FiveBarPose& pose, Eigen::Vector2d& qdot_rad_s,
              Eigen::Vector2d& qddot_rad_s2) const;

  // Samples the path every step_s (and at tf) and refuses it at the first
  // point that is out of reach or whose worst condition number exceeds bound.
  // Meant for configure time: cost ~ tf / step_s samples.
  std::optional<TrajectoryRefusal> check_trajectory(double bound, double step_s = 1e-4) const;
  // Largest condition number of each kind over the same sampling (for reports).
  FiveBarConditioning worst_conditioning(double step_s = 1e-4) const;

 private:
  FiveBarKinematics kin_;
  SepticPath path_;
  Eigen::Vector2d q_start_{Eigen::Vector2d::Zero()};
  Eigen::Vector2d passive_start_{Eigen::Vector2d::Zero()};
};

}  // namespace aslpd::sim
