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
  }
}

void IterationMetrics::accumulate(const JointVector& e_rad, const JointVector& edot_rad_s) {
  for (int i = 0; i < joints; ++i) {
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

}  // namespace aslpd
