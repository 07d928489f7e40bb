#include "aslpd/reference.hpp"

#include <cmath>
#include <numbers>

namespace aslpd {

void SinusoidReference::configure(const Joint* joints, int n, double duration_s) {
  n_ = 0;
  if (joints == nullptr || n < 1 || n > kMaxJoints || !(duration_s > 0.0) ||
      !std::isfinite(duration_s)) {
    return;
  }
  for (int i = 0; i < n; ++i) joints_[i] = joints[i];
  n_ = n;
  duration_s_ = duration_s;
}

void SinusoidReference::make_paper_serial(SinusoidReference& out) {
  // q1 = sin 3t, q2 = cos 3t = sin(3t + pi/2), t in [0, 5] s (Section 4.1).
  const Joint j[2] = {{1.0, 3.0, 0.0, 0.0}, {1.0, 3.0, std::numbers::pi / 2.0, 0.0}};
  out.configure(j, 2, 5.0);
}

void SinusoidReference::sample(double t_s, ReferenceSample& out) const {
  out.q_rad.resize(n_);
  out.qdot_rad_s.resize(n_);
  out.qddot_rad_s2.resize(n_);
  for (int i = 0; i < n_; ++i) {
    const Joint& j = joints_[i];
    const double arg = j.omega_rad_s * t_s + j.phase_rad;
    const double s = std::sin(arg);
    const double c = std::cos(arg);
    out.q_rad(i) = j.offset_rad + j.amplitude_rad * s;
    out.qdot_rad_s(i) = j.amplitude_rad * j.omega_rad_s * c;
    out.qddot_rad_s2(i) = -j.amplitude_rad * j.omega_rad_s * j.omega_rad_s * s;
  }
}

bool SinusoidReference::sample_jerk(double t_s, JointVector& out_rad_s3) const {
  out_rad_s3.resize(n_);
  for (int i = 0; i < n_; ++i) {
    const Joint& j = joints_[i];
    const double w = j.omega_rad_s;
    out_rad_s3(i) = -j.amplitude_rad * w * w * w * std::cos(w * t_s + j.phase_rad);
  }
  return true;
}

}  // namespace aslpd
