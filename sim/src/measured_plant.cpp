#include "aslpd/sim/measured_plant.hpp"

#include <cmath>
#include <numbers>

namespace aslpd::sim {

namespace {
std::size_t usize(int n) { return static_cast<std::size_t>(n); }
}  // namespace

MeasuredPlant::MeasuredPlant(Plant& inner, const SensorModel& model)
    : inner_(inner), model_(model), rng_(model.seed) {}

void MeasuredPlant::measure() {
  const int n = inner_.dof();
  inner_.state(std::span<double>(q_true_, usize(n)), std::span<double>(v_true_, usize(n)));
  const double lsb = model_.encoder_counts_per_rev > 0.0
                         ? 2.0 * std::numbers::pi / model_.encoder_counts_per_rev
                         : 0.0;
  for (int i = 0; i < n; ++i) {
    double q = q_true_[i];
    if (lsb > 0.0) q = std::round(q / lsb) * lsb;
    if (model_.sigma_q_rad > 0.0) q += model_.sigma_q_rad * normal_(rng_);
    double v = v_true_[i];
    if (model_.velocity_lsb_rad_s > 0.0) {
      v = std::round(v / model_.velocity_lsb_rad_s) * model_.velocity_lsb_rad_s;
    }
    if (model_.sigma_qdot_rad_s > 0.0) v += model_.sigma_qdot_rad_s * normal_(rng_);
    q_meas_[i] = q;
    v_meas_[i] = v;
  }
}

void MeasuredPlant::reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
                          double t_s) {
  inner_.reset(q_rad, qdot_rad_s, t_s);
  measure();
}

void MeasuredPlant::step(std::span<const double> torque_Nm, double dt_s) {
  const int n = inner_.dof();
  for (int i = 0; i < n; ++i) {
    double t = torque_Nm[usize(i)];
    if (model_.torque_lsb_Nm > 0.0) t = std::round(t / model_.torque_lsb_Nm) * model_.torque_lsb_Nm;
    tau_[i] = t;
  }
  inner_.step(std::span<const double>(tau_, usize(n)), dt_s);
  measure();
}

void MeasuredPlant::state(std::span<double> q_rad, std::span<double> qdot_rad_s) const {
  const int n = inner_.dof();
  for (int i = 0; i < n; ++i) {
    q_rad[usize(i)] = q_meas_[i];
    qdot_rad_s[usize(i)] = v_meas_[i];
  }
}

}  // namespace aslpd::sim
