// Planar two-link serial arm of Section 4.1 (Choi & Lee's arm), in a vertical
// plane: D(q) q'' + C(q, q') q' + G(q) + d(t) = T.
// Angles: q1 of link 1 from the horizontal, q2 of link 2 relative to link 1
// (standard Spong/Craig form), so gravity enters through cos q1 and cos(q1 + q2).
#pragma once

#include <Eigen/Core>

#include "aslpd/sim/plant.hpp"

namespace aslpd::sim {

struct SerialArmParams {
  double m1_kg = 10.0;
  double m2_kg = 5.0;
  double l1_m = 1.0;
  double l2_m = 0.5;
  double lc1_m = 0.5;
  double lc2_m = 0.25;
  double I1_kgm2 = 0.83;
  double I2_kgm2 = 0.3;
  double gravity_m_s2 = 9.81;
  // Scale a of the repetitive disturbance d1 = a 0.3 sin t, d2 = a 0.1 (1 - e^-t).
  double disturbance_scale = 1.0;
};

class SerialArmModel {
 public:
  using Vec = Eigen::Vector2d;
  using Mat = Eigen::Matrix2d;

  explicit SerialArmModel(const SerialArmParams& p = {}) : p_(p) {}

  const SerialArmParams& params() const { return p_; }
  Mat inertia(const Vec& q) const;                      // D(q)
  Mat coriolis(const Vec& q, const Vec& qdot) const;    // C(q, q'), Christoffel form
  Vec gravity(const Vec& q) const;                      // G(q)
  Mat inertia_rate(const Vec& q, const Vec& qdot) const;  // dD/dt
  Vec disturbance(double t_s) const;                    // d(t)
  Vec acceleration(double t_s, const Vec& q, const Vec& qdot, const Vec& torque_Nm) const;
  double kinetic_energy_J(const Vec& q, const Vec& qdot) const;
  double potential_energy_J(const Vec& q) const;  // zero with both links horizontal

 private:
  SerialArmParams p_;
};

// The arm as a Plant: RK4 with the torque held over each period, optionally
// sub-stepped. Cost per step(): substeps x 4 model evaluations (2x2 solve each).
class SerialArmPlant final : public Plant {
 public:
  explicit SerialArmPlant(const SerialArmParams& p = {}, int substeps = 1);

  int dof() const override { return 2; }
  void reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
             double t_s) override;
  void step(std::span<const double> torque_Nm, double dt_s) override;
  void state(std::span<double> q_rad, std::span<double> qdot_rad_s) const override;
  double time_s() const override { return t_s_; }

  const SerialArmModel& model() const { return model_; }

 private:
  using Vec2 = Eigen::Vector2d;
  SerialArmModel model_;
  int substeps_;
  Vec2 q_{Vec2::Zero()};
  Vec2 qdot_{Vec2::Zero()};
  double t_s_ = 0.0;
};

}  // namespace aslpd::sim
