#include "aslpd/sim/serial_arm.hpp"

#include <Eigen/LU>
#include <cmath>

#include "aslpd/sim/rk4.hpp"

namespace aslpd::sim {

using Vec = SerialArmModel::Vec;
using Mat = SerialArmModel::Mat;

Mat SerialArmModel::inertia(const Vec& q) const {
  const double c2 = std::cos(q(1));
  const double m2l1lc2 = p_.m2_kg * p_.l1_m * p_.lc2_m;
  const double d22 = p_.m2_kg * p_.lc2_m * p_.lc2_m + p_.I2_kgm2;
  const double d12 = d22 + m2l1lc2 * c2;
  const double d11 = p_.m1_kg * p_.lc1_m * p_.lc1_m + p_.I1_kgm2 +
                     p_.m2_kg * (p_.l1_m * p_.l1_m + p_.lc2_m * p_.lc2_m) + p_.I2_kgm2 +
                     2.0 * m2l1lc2 * c2;
  Mat d;
  d << d11, d12, d12, d22;
  return d;
}

Mat SerialArmModel::coriolis(const Vec& q, const Vec& qdot) const {
  // Christoffel symbols of the first kind; h = -m2 l1 lc2 sin q2.
  const double h = -p_.m2_kg * p_.l1_m * p_.lc2_m * std::sin(q(1));
  Mat c;
  c << h * qdot(1), h * (qdot(0) + qdot(1)), -h * qdot(0), 0.0;
  return c;
}

Mat SerialArmModel::inertia_rate(const Vec& q, const Vec& qdot) const {
  const double s = -p_.m2_kg * p_.l1_m * p_.lc2_m * std::sin(q(1)) * qdot(1);
  Mat dd;
  dd << 2.0 * s, s, s, 0.0;
  return dd;
}

Vec SerialArmModel::gravity(const Vec& q) const {
  const double g = p_.gravity_m_s2;
  const double c12 = std::cos(q(0) + q(1));
  const double g2 = p_.m2_kg * p_.lc2_m * g * c12;
  const double g1 = (p_.m1_kg * p_.lc1_m + p_.m2_kg * p_.l1_m) * g * std::cos(q(0)) + g2;
  return {g1, g2};
}

Vec SerialArmModel::disturbance(double t_s) const {
  const double a = p_.disturbance_scale;
  return {a * 0.3 * std::sin(t_s), a * 0.1 * (1.0 - std::exp(-t_s))};
}

Vec SerialArmModel::acceleration(double t_s, const Vec& q, const Vec& qdot,
                                 const Vec& torque_Nm) const {
  const Vec rhs = torque_Nm - coriolis(q, qdot) * qdot - gravity(q) - disturbance(t_s);
  // 2x2 SPD: Eigen's fixed-size inverse is closed form, no allocation.
  return inertia(q).inverse() * rhs;
}

double SerialArmModel::kinetic_energy_J(const Vec& q, const Vec& qdot) const {
  return 0.5 * qdot.dot(inertia(q) * qdot);
}

double SerialArmModel::potential_energy_J(const Vec& q) const {
  const double g = p_.gravity_m_s2;
  return (p_.m1_kg * p_.lc1_m + p_.m2_kg * p_.l1_m) * g * std::sin(q(0)) +
         p_.m2_kg * p_.lc2_m * g * std::sin(q(0) + q(1));
}

SerialArmPlant::SerialArmPlant(const SerialArmParams& p, int substeps)
    : model_(p), substeps_(substeps < 1 ? 1 : substeps) {}

void SerialArmPlant::reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
                           double t_s) {
  q_ << q_rad[0], q_rad[1];
  qdot_ << qdot_rad_s[0], qdot_rad_s[1];
  t_s_ = t_s;
}

void SerialArmPlant::step(std::span<const double> torque_Nm, double dt_s) {
  const Vec2 tau(torque_Nm[0], torque_Nm[1]);
  const double h = dt_s / substeps_;
  for (int i = 0; i < substeps_; ++i) {
    rk4_step(model_, t_s_, h, tau, q_, qdot_);
    t_s_ += h;
  }
}

void SerialArmPlant::state(std::span<double> q_rad, std::span<double> qdot_rad_s) const {
  q_rad[0] = q_(0);
  q_rad[1] = q_(1);
  qdot_rad_s[0] = qdot_(0);
  qdot_rad_s[1] = qdot_(1);
}

}  // namespace aslpd::sim
