#include "aslpd/metrics.hpp"

#include <cmath>

namespace aslpd {

void IterationMetrics::reset(int n) {
  joints = n;
  samples = 0;
  for (int i = 0; i < kMaxJoints; ++i) {
    max_abs_e_rad[i] = 0.0;
    max_abs_edot_rad_s[i] = 0.0;
    sum_sq_e_rad2[i] = 0.0;
    max_abs_torque_Nm[i] = 0.0;
    sum_sq_dtorque_Nm2[i] = 0.0;
    last_torque_Nm[i] = 0.0;
  }
}

void IterationMetrics::accumulate(const JointVector& e_rad, const JointVector& edot_rad_s,
                                  const JointVector& torque_Nm) {
  for (int i = 0; i < joints; ++i) {
    const double t = torque_Nm(i);
    if (std::fabs(t) > max_abs_torque_Nm[i]) max_abs_torque_Nm[i] = std::fabs(t);
    if (samples > 0) sum_sq_dtorque_Nm2[i] += (t - last_torque_Nm[i]) * (t - last_torque_Nm[i]);
    last_torque_Nm[i] = t;
    const double ae = std::fabs(e_rad(i));
    const double aed = std::fabs(edot_rad_s(i));
    if (ae > max_abs_e_rad[i]) max_abs_e_rad[i] = ae;
    if (aed > max_abs_edot_rad_s[i]) max_abs_edot_rad_s[i] = aed;
    sum_sq_e_rad2[i] += e_rad(i) * e_rad(i);
  }
  ++samples;
}

double IterationMetrics::rms_e_rad(int joint) const {
  if (samples == 0 || joint < 0 || joint >= joints) return 0.0;
  return std::sqrt(sum_sq_e_rad2[joint] / static_cast<double>(samples));
}


double IterationMetrics::rms_dtorque_Nm(int joint) const {
  if (samples < 2 || joint < 0 || joint >= joints) return 0.0;
  return std::sqrt(sum_sq_dtorque_Nm2[joint] / static_cast<double>(samples - 1));
}

double IterationMetrics::max_abs_e_all_rad() const {
  double m = 0.0;
  for (int i = 0; i < joints; ++i) m = std::fmax(m, max_abs_e_rad[i]);
  return m;
}

}  // namespace aslpd
