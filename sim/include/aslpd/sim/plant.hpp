// Plant interface: what a backend (in-process, or the virtual plant process on a
// CAN bus) drives. sim/ knows nothing of firmware/ or the HAL; they meet here
// (in-process) or on the bus (virtual plant).
#pragma once

#include <span>

namespace aslpd::sim {

// Largest plant any sim model offers. Backends size fixed buffers with it.
inline constexpr int kMaxPlantDof = 12;

class Plant {
 public:
  Plant() = default;
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;
  virtual ~Plant() = default;

  virtual int dof() const = 0;
  // Puts the plant in the given state at time t_s (assumption A2: every
  // iteration starts from the desired initial state). Spans have dof() entries.
  virtual void reset(std::span<const double> q_rad, std::span<const double> qdot_rad_s,
                     double t_s) = 0;
  // Advances by dt_s with torque_Nm held constant (zero-order hold).
  // Cost: one RK4 step per sub-step, no allocation.
  virtual void step(std::span<const double> torque_Nm, double dt_s) = 0;
  virtual void state(std::span<double> q_rad, std::span<double> qdot_rad_s) const = 0;
  virtual double time_s() const = 0;
};

}  // namespace aslpd::sim
