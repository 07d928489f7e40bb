// Classic fourth-order Runge-Kutta for second-order mechanical systems
// q'' = f(t, q, q', tau), with tau held over the step (zero-order hold).
#pragma once

namespace aslpd::sim {

// Model must provide:  Vec acceleration(double t_s, const Vec& q, const Vec& qdot,
//                                       const Vec& torque) const;
// Cost: four acceleration evaluations; no allocation for fixed-size Vec.
template <typename Model, typename Vec>
void rk4_step(const Model& model, double t_s, double dt_s, const Vec& torque, Vec& q, Vec& qdot) {
  const double h = dt_s;
  const Vec k1q = qdot;
  const Vec k1v = model.acceleration(t_s, q, qdot, torque);
  const Vec q2 = q + 0.5 * h * k1q;
  const Vec v2 = qdot + 0.5 * h * k1v;
  const Vec k2v = model.acceleration(t_s + 0.5 * h, q2, v2, torque);
  const Vec q3 = q + 0.5 * h * v2;
  const Vec v3 = qdot + 0.5 * h * k2v;
  const Vec k3v = model.acceleration(t_s + 0.5 * h, q3, v3, torque);
  const Vec q4 = q + h * v3;
  const Vec v4 = qdot + h * k3v;
  const Vec k4v = model.acceleration(t_s + h, q4, v4, torque);
  q = q + (h / 6.0) * (k1q + 2.0 * v2 + 2.0 * v3 + v4);
  qdot = qdot + (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
}

}  // namespace aslpd::sim
