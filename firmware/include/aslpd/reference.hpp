// Desired trajectories. The controller sees q_d, q_d', q_d'' at tick times
// through this small interface; the paper's sinusoid is here, the five-bar
// path and trajectory files implement it elsewhere.
// Implementations must not allocate or throw in sample().
#pragma once

#include "aslpd/types.hpp"

namespace aslpd {

struct ReferenceSample {
  JointVector q_rad;
  JointVector qdot_rad_s;
  JointVector qddot_rad_s2;
};

class Reference {
 public:
  Reference() = default;
  Reference(const Reference&) = delete;
  Reference& operator=(const Reference&) = delete;
  virtual ~Reference() = default;

  virtual int joints() const = 0;
  // Task duration tf, seconds.
  virtual double duration_s() const = 0;
  // Fills out (resized to joints()) with the reference at time t_s.
  virtual void sample(double t_s, ReferenceSample& out) const = 0;
  // Third derivative at t_s, where the reference knows it exactly (out resized to joints());
  // false: unknown (RunUpReference then differentiates q'' numerically at its joins).
  virtual bool sample_jerk(double t_s, JointVector& out_rad_s3) const {
    (void)t_s;
    (void)out_rad_s3;
    return false;
  }
};

// q_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i), exact derivatives.
// The paper's serial-arm reference q_d = (sin 3t, cos 3t) on [0, 5] s is
// SinusoidReference::paper_serial(). Cost of sample(): n sin + n cos.
class SinusoidReference final : public Reference {
 public:
  struct Joint {
    double amplitude_rad = 0.0;
    double omega_rad_s = 0.0;
    double phase_rad = 0.0;
    double offset_rad = 0.0;
  };

  SinusoidReference() = default;
  // joints() == 0 after an invalid call (n outside 1..kMaxJoints, tf <= 0).
  void configure(const Joint* joints, int n, double duration_s);
  static void make_paper_serial(SinusoidReference& out);

  int joints() const override { return n_; }
  double duration_s() const override { return duration_s_; }
  void sample(double t_s, ReferenceSample& out) const override;
  bool sample_jerk(double t_s, JointVector& out_rad_s3) const override;

 private:
  Joint joints_[kMaxJoints]{};
  int n_ = 0;
  double duration_s_ = 0.0;
};

}  // namespace aslpd
