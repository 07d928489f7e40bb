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
  // Alternative: B is passed without stopping, with the velocity, acceleration
  // (zero) and jerk that the single rest-to-rest motion from A to C has at
  // t_B (the main choice until the readings study of docs/fivebar.md). Needs B at the midpoint of A and C reached at mid-time, as in the
  // paper (A, B, C are equally spaced on the line x + y = 1).
  pass_through,
  // Main choice: rest (v = a = 0; with the septic also jerk = 0) at B, as at
  // A and C; each segment is its own rest-to-rest motion.
  stop_at_b,
  // Alternative (quintic profile only): B passed at the mean velocity
  // (C - A)/tf with a = 0 (the textbook via-point heuristic), each segment a
  // quintic in p, v, a; by the symmetry of the paper's points the jerk is
  // continuous at B. Refused with the septic profile.
  pass_at_mean_velocity,
};

// The polynomial each rest-to-rest motion (A -> C, or A -> B and B -> C when
// stopping at B) follows. Both are C-infinity inside, so A1 (third-order
// continuity of q_d on [0, tf]) holds with either; they differ at the ends.
enum class PathProfile {
  // Alternative: s(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7, rest to third order
  // (v = a = jerk = 0) at the ends; peak speed 2.19 x the mean.
  septic,
  // Main choice: s(u) = 10u^3 - 15u^4 + 6u^5, the classic quintic that meets
  // exactly "positions, velocities, and accelerations" (the paper's words) at
  // its ends, with v = a = 0 there and a jerk of 60 (span)/T^3 left over;
  // peak speed 1.875 x the mean. When stopping at B the end jerks of the two
  // segments agree (both 60 (B - A)/T^3), so that path is C3 at B as well.
  quintic,
};

struct AbcTask {
  Eigen::Vector2d a_m{0.7, 0.3};
  Eigen::Vector2d b_m{0.6, 0.4};
  Eigen::Vector2d c_m{0.5, 0.5};
  double segment_s = 0.25;  // A->B and B->C each; tf = 2 segment_s
  // The kept reading (docs/fivebar.md, "Readings of the path"): a quintic in
  // p, v, a per segment, at rest at A, B and C.
  ViaMode via = ViaMode::stop_at_b;
  PathProfile profile = PathProfile::quintic;
};

// Rest (v = a = 0; jerk = 0 too with the septic) at A (t = 0) and C (t = tf).
// False if the task is malformed (segment_s <= 0; pass_through with B off the
// A-C midpoint by more than 1 um; the quintic stopping at B, or passing it at
// the mean velocity, with B - A != C - B, where the jerk would step at B;
// pass_at_mean_velocity with the septic).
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
