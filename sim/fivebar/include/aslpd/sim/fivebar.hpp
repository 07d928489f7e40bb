// Planar five-bar parallel robot of Section 4.2 (Table 2): two serial two-link
// chains whose end points coincide. Geometry, conventions and the reasons for
// them are in docs/fivebar.md; in short:
//
//   links numbered around the loop: O1 -1- B -2- P -3- D -4- O2 -5- O1
//   chain 1 = links 1 (proximal, l1 = 0.4) and 2 (distal, l2 = 0.6), base O1
//   chain 2 = links 4 (proximal, l4 = 0.6) and 3 (distal, l3 = 0.8), base O2
//   O1 = (0, 0), O2 = (l5, 0) = (0.6, 0); P is the end effector.
//   Actuated: the two base joints. q = (phi1, phi4), passive = (phi2, phi3).
//   Every phi_i is the ABSOLUTE angle of link i from the +x axis (the same
//   "angles from the horizontal" as the serial study), and the motors sit on
//   the ground, so the actuator torques act on phi1 and phi4 directly.
//   r_i is measured from the link's joint nearer the base along its own chain
//   (link 3: from D), theta_i turns the centre of mass off the link line.
//
// Dynamics: D(q) q'' + h(q, q') + G(q) = T in the two actuated angles, from
// the open-chain Lagrangian of the four links reduced through the loop-closure
// constraint (velocity map W = [I; S], S = -Phi_p^-1 Phi_a).
#pragma once

#include <Eigen/Core>

#include "aslpd/sim/plant.hpp"

namespace aslpd::sim {

// Where gravity acts. Default: the mechanism stands in a vertical plane, y up,
// as the paper's serial arm does (see docs/fivebar.md for why).
enum class FiveBarGravity {
  in_plane,      // g along -y in the plane of motion: G(q) != 0
  normal_to_plane  // horizontal mechanism: gravity is taken by the bearings, G = 0
};

struct FiveBarParams {
  // Table 2. Index i is the link number of the table (1..4; link 5 is the base).
  double m1_kg = 1.0;
  double m2_kg = 1.25;
  double m3_kg = 1.5;
  double m4_kg = 1.0;
  double l1_m = 0.4;
  double l2_m = 0.6;
  double l3_m = 0.8;
  double l4_m = 0.6;
  double l5_m = 0.6;
  double r1_m = 0.2;
  double r2_m = 0.3;
  double r3_m = 0.3;
  double r4_m = 0.2;
  double I1_kgm2 = 0.5;  // about the link's centre of mass
  double I2_kgm2 = 1.0;
  double I3_kgm2 = 1.0;
  double I4_kgm2 = 0.5;
  double theta1_rad = 0.0;
  double theta2_rad = 0.0;
  double theta3_rad = 0.0;
  double theta4_rad = 0.0;

  // Base joints. O2 - O1 has length l5; kept as two points so the other
  // placement (chain 2 on the left) is one edit away.
  double base1_x_m = 0.0;
  double base1_y_m = 0.0;
  double base2_x_m = 0.6;
  double base2_y_m = 0.0;

  // Working mode. elbow = +1: the chain's elbow lies counter-clockwise of the
  // line from its base to P (sin(phi_distal - phi_proximal) < 0); -1: clockwise.
  // Default "elbows out": chain 1's elbow to the left, chain 2's to the right.
  int elbow1 = +1;
  int elbow2 = -1;
  // Assembly mode for forward kinematics: sign of sin(phi3 - phi2), i.e. on
  // which side of the line B->D the end effector sits. +1 is the assembly the
  // default working mode has along the A->B->C path.
  int assembly = +1;

  FiveBarGravity gravity = FiveBarGravity::in_plane;
  double gravity_m_s2 = 9.81;
};

// How the rows of Table 2 enter FiveBarParams. The table gives m, l, r, I, theta
// per link and nothing else; each field below is a reading of it that the
// text and the table both allow. The defaults are the kept geometry
// (docs/fivebar.md, "Readings of Table 2" has the reasons and the numbers).
enum class InertiaReference {
  centre_of_mass,  // I_i about the link's centre of mass (parallel axis m r^2 added once)
  joint_axis,      // I_i about the link's proximal joint axis (m r^2 already in it)
};
enum class ComOrigin {
  chain_base,  // r_i from the link's joint nearer its chain's base (link 3 from D, link 4 from O2)
  loop_order,  // r_i from the joint met first walking the loop O1 -> P -> O2 (with
               // the loop numbering: the joint link i shares with link i-1;
               // link 1 from O1, 2 from B, 3 from P, 4 from D)
};
enum class LinkNumbering {
  around_loop,  // O1 -1- B -2- P -3- D -4- O2 -5- O1: links 1 and 4 actuated
  cranks_1_2,   // links 1 and 2 actuated (on O1 and O2), link 3 on link 1, link 4 on link 2
};
enum class BasePlacement {
  chain1_at_origin,  // O1 = (0, 0), O2 = (l5, 0)
  chain2_at_origin,  // O2 = (0, 0), O1 = (l5, 0)
};
struct Table2Reading {
  InertiaReference inertia = InertiaReference::centre_of_mass;
  ComOrigin com_origin = ComOrigin::chain_base;
  LinkNumbering numbering = LinkNumbering::around_loop;
  BasePlacement base = BasePlacement::chain1_at_origin;
};

// One closed configuration: actuated and passive angles plus the end point.
struct FiveBarPose {
  Eigen::Vector2d q_rad{Eigen::Vector2d::Zero()};        // (phi1, phi4)
  Eigen::Vector2d passive_rad{Eigen::Vector2d::Zero()};  // (phi2, phi3)
  Eigen::Vector2d x_m{Eigen::Vector2d::Zero()};          // end effector P
};

// Closeness to singularity, dimensionless condition numbers (1 = best,
// infinity = singular). See docs/fivebar.md for the definitions.
struct FiveBarConditioning {
  double serial1 = 1.0;  // type I, chain 1 stretched out or folded (u1 parallel u2)
  double serial2 = 1.0;  // type I, chain 2 (u4 parallel u3)
  double parallel = 1.0;  // type II, distal links in line (u2 parallel u3)
};

enum class FiveBarSingularity { none, serial_chain1, serial_chain2, parallel, unreachable };
const char* to_string(FiveBarSingularity s);

// Condition number of a 2x2 matrix (ratio of singular values), closed form.
double condition_number(const Eigen::Matrix2d& m);

// Table 2 entered under `reading` (working mode, gravity: the defaults of
// FiveBarParams; the caller sets them). table2_params({}) == FiveBarParams{}
// in every field.
FiveBarParams table2_params(const Table2Reading& reading = {});

class FiveBarKinematics {
 public:
  using Vec = Eigen::Vector2d;
  using Mat = Eigen::Matrix2d;
  using Vec4 = Eigen::Vector4d;  // (phi1, phi4, phi2, phi3)

  explicit FiveBarKinematics(const FiveBarParams& p = {}) : p_(p) {}
  const FiveBarParams& params() const { return p_; }

  // Passive angles and P from the actuated angles (loop closure, closed form,
  // assembly mode p.assembly). False when the loop cannot close (|BD| outside
  // [|l2 - l3|, l2 + l3]); out is left untouched then.
  bool forward(const Vec& q_rad, FiveBarPose& out) const;
  // All four angles from P in the working mode (p.elbow1, p.elbow2). False
  // when P is out of reach of either chain.
  bool inverse(const Vec& x_m, FiveBarPose& out) const;

  // Loop-closure residual Phi = P_chain1 - P_chain2 over the four angles; zero
  // on a closed configuration. Exposed for tests and diagnostics.
  Vec closure_residual(const Vec4& angles_rad) const;
  // d Phi / d(phi1, phi4) and d Phi / d(phi2, phi3).
  Mat constraint_jacobian_actuated(const FiveBarPose& pose) const;
  Mat constraint_jacobian_passive(const FiveBarPose& pose) const;
  // passive' = S q', S = -Phi_p^-1 Phi_a (singular at type II).
  Mat passive_jacobian(const FiveBarPose& pose) const;
  // Parallel-robot velocity equation  A x' = B q':
  //   A rows = distal link vectors (P - B)^T, (P - D)^T: singular at type II;
  //   B = diag(l1 (P-B).u1perp, l4 (P-D).u4perp): singular at type I.
  Mat parallel_jacobian(const FiveBarPose& pose) const;  // A
  Mat serial_jacobian(const FiveBarPose& pose) const;    // B
  // End-effector Jacobian x' = J q' (J = A^-1 B, through chain 1).
  Mat jacobian(const FiveBarPose& pose) const;
  // Chain Jacobians in that chain's absolute angles: x' = Jc (phi_prox', phi_dist')'.
  // chain 1: (phi1, phi2); chain 2: (phi4, phi3).
  Mat chain_jacobian(int chain, const FiveBarPose& pose) const;

  FiveBarConditioning conditioning(const FiveBarPose& pose) const;
  // The kind with the largest condition number if that exceeds bound, else
  // none; worst receives that largest condition number either way.
  static FiveBarSingularity classify(const FiveBarConditioning& c, double bound, double& worst);

 private:
  FiveBarParams p_;
};

class FiveBarModel {
 public:
  using Vec = Eigen::Vector2d;
  using Mat = Eigen::Matrix2d;

  explicit FiveBarModel(const FiveBarParams& p = {}) : kin_(p) {}

  const FiveBarParams& params() const { return kin_.params(); }
  const FiveBarKinematics& kinematics() const { return kin_; }

  // All terms need the closed pose; these overloads take it from forward().
  // If the loop cannot close, they return NaN-filled values.
  Mat inertia(const Vec& q) const;                          // D(q), SPD off type II
  Vec velocity_product_Nm(const Vec& q, const Vec& qdot) const;  // h = C(q, q') q'
  Vec gravity_Nm(const Vec& q) const;                       // G(q)
  // q'' for rk4_step. torque_Nm acts on (phi1, phi4). NaN when the loop cannot close.
  Vec acceleration(double t_s, const Vec& q, const Vec& qdot, const Vec& torque_Nm) const;
  double kinetic_energy_J(const Vec& q, const Vec& qdot) const;
  double potential_energy_J(const Vec& q) const;  // zero with every centre of mass at y = 0

  // Pose-taking forms, for callers that already solved the closure.
  Mat inertia(const FiveBarPose& pose) const;
  Vec velocity_product_Nm(const FiveBarPose& pose, const Vec& qdot) const;
  Vec gravity_Nm(const FiveBarPose& pose) const;
  double potential_energy_J(const FiveBarPose& pose) const;

 private:
  FiveBarKinematics kin_;
};

// The five-bar as a Plant: RK4 with the torque held over each period,
// optionally sub-stepped. Cost per step(): substeps x 4 model evaluations
// (closed-form loop closure, 4x4 open-chain inertia, two 2x2 solves); no
// allocation. If the loop fails to close (the state was driven through a
// type II singularity, or reset() was given an unassemblable q), the plant
// latches healthy() == false and step() leaves the state where it was.
class FiveBarPlant final : public Plant {
 public:
  explicit FiveBarPlant(const FiveBarParams& p = {}, int substeps = 1);

  int dof() const override { return 2; }
  void reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
             double t_s) override;
  void step(std::span<const double> torque_Nm, double dt_s) override;
  void state(std::span<double> q_rad, std::span<double> qdot_rad_s) const override;
  double time_s() const override { return t_s_; }

  bool healthy() const { return healthy_; }
  const FiveBarModel& model() const { return model_; }

 private:
  using Vec2 = Eigen::Vector2d;
  FiveBarModel model_;
  int substeps_;
  Vec2 q_{Vec2::Zero()};
  Vec2 qdot_{Vec2::Zero()};
  double t_s_ = 0.0;
  bool healthy_ = true;
};

}  // namespace aslpd::sim
