// What a controller on real hardware sees instead of the true state: a Plant
// decorator adding seeded, reproducible sensor and actuator imperfections.
//  - Gaussian noise on position (sigma_q_rad) and velocity (sigma_qdot_rad_s);
//  - encoder quantisation: position rounded to 2 pi / counts_per_rev;
//  - torque quantisation: commands rounded to torque_lsb_Nm before the plant;
//  - velocity quantisation: velocity rounded to velocity_lsb_rad_s (a drive's 0x606C unit).
// The feedback delay is the backend's (InProcessHal's actuation delay).
// One measurement is drawn per step()/reset() and returned by every state()
// call until the next step, like a drive's latched sample.
// Cost per step: the inner step plus 2 n normal draws; no allocation.
#pragma once

#include <random>

#include "aslpd/sim/plant.hpp"

namespace aslpd::sim {

struct SensorModel {
  double sigma_q_rad = 0.0;
  double sigma_qdot_rad_s = 0.0;
  double encoder_counts_per_rev = 0.0;  // 0: no quantisation
  double torque_lsb_Nm = 0.0;           // 0: no quantisation
  double velocity_lsb_rad_s = 0.0;      // 0: no quantisation
  unsigned long long seed = 1;
};

class MeasuredPlant final : public Plant {
 public:
  MeasuredPlant(Plant& inner, const SensorModel& model);

  int dof() const override { return inner_.dof(); }
  void reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
             double t_s) override;
  void step(std::span<const double> torque_Nm, double dt_s) override;
  void state(std::span<double> q_rad, std::span<double> qdot_rad_s) const override;
  double time_s() const override { return inner_.time_s(); }

 private:
  void measure();

  Plant& inner_;
  SensorModel model_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double q_true_[kMaxPlantDof]{};
  double v_true_[kMaxPlantDof]{};
  double q_meas_[kMaxPlantDof]{};
  double v_meas_[kMaxPlantDof]{};
  double tau_[kMaxPlantDof]{};
};

}  // namespace aslpd::sim
