// A task that starts and ends at rest, for real drives (issue 5, assumption A2): a base
// reference that starts (or ends) moving - the paper's sinusoid has q_d'(0) = (3, 0) rad/s -
// gets a run-up segment from rest that joins it with matching position, velocity,
// acceleration and jerk (assumption A1: the reference is smooth), and a run-out segment
// that brings it back to rest the same way. The controller learns over the whole task:
//   t in [0, Tu)             run-up,  q(t) = p0 + c4 t^4 + c5 t^5 + c6 t^6
//   t in [Tu, Tu + tf]       the base reference at t - Tu
//   t in (Tu + tf, Tu+tf+To] run-out, the same polynomial form in (Tu + tf + To - t)
//   beyond: at rest at the run-out's end.
// Why this polynomial: rest at the free end (q' = q'' = q''' = 0) kills c1..c3, and the four
// join conditions (q, q', q'', q''') fix c4..c6 and the start p0 = P - V Tu/2 + A Tu^2/10
// - J Tu^3/120 (P, V, A, J: the base's state at the join). The start position is therefore a
// result, not a choice (start_position()); a longer run-up starts farther away.
// Jerk at the joins comes from Reference::sample_jerk() where the base knows it, else from a
// second-order one-sided difference of q'' (error O(h^2), h = 1e-4 s).
// Memory: the object (2 x kMaxJoints x 4 doubles + the base pointer). Cost of sample():
// the base's sample() inside the task, else n polynomial evaluations. No allocation.
#pragma once

#include "aslpd/hal/fault.hpp"
#include "aslpd/reference.hpp"

namespace aslpd {

class RunUpReference final : public Reference {
 public:
  // base must outlive this object. run_up_s, run_out_s >= 0 (0: no segment) and finite.
  // Errors: kConfigReference (base without joints or duration, bad durations).
  Code configure(const Reference& base, double run_up_s, double run_out_s);

  int joints() const override { return base_ != nullptr ? base_->joints() : 0; }
  double duration_s() const override { return run_up_s_ + base_tf_s_ + run_out_s_; }
  void sample(double t_s, ReferenceSample& out) const override;
  bool sample_jerk(double t_s, JointVector& out_rad_s3) const override;

  double run_up_s() const { return run_up_s_; }
  double run_out_s() const { return run_out_s_; }
  // Where the task starts (at rest) and where it ends (at rest).
  void start_position(JointVector& q_rad) const;
  void end_position(JointVector& q_rad) const;

 private:
  // q(u) = c[0] + c[1] u^4 + c[2] u^5 + c[3] u^6 and derivatives in u.
  struct Poly {
    double c[4];
  };
  static Poly join(double p, double v, double a, double j, double T);
  static void eval(const Poly& p, double u, double& q, double& v, double& a, double& jerk);
  void join_state(double t_s, ReferenceSample& s, JointVector& jerk) const;

  const Reference* base_ = nullptr;
  double base_tf_s_ = 0.0;
  double run_up_s_ = 0.0;
  double run_out_s_ = 0.0;
  Poly up_[kMaxJoints]{};
  Poly out_[kMaxJoints]{};
};

}  // namespace aslpd
