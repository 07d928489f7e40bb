// The largest gain switching factor a sampled PD loop can take.
//
// Why: beta(j) = 2j grows without bound, while a PD loop sampled at period T
// with d ticks of feedback delay has a finite gain margin. Near the velocity
// loop's crossover the arm is an inertia D(q); with u_k = -beta Kd0 v_{k-d} the
// modes of v_{k+1} = v_k + T D^-1 u_k are scalar loops with loop gain
// a_i = T beta lambda_i, lambda_i the eigenvalues of D^-1 Kd0 (the whole
// matrix, so coupling counts), each stable iff a_i < a_max(d) with
//   a_max(d) = 2 sin(pi / (2 (2d + 1)))   (d = 0: 2, d = 1: 1, d = 2: 0.618).
// So beta < a_max(d) / (T max_t lambda_max(D(q_d(t))^-1 Kd0)), times a safety
// factor for what the model leaves out (Kp, friction, unmodelled modes).
// Reflected rotor inertia (J_rotor * gear^2) adds to diag(D) where known.
//
// Configure-time only (allocation is allowed there); cost: `samples`
// generalized n x n symmetric eigenproblems.
#pragma once

#include <Eigen/Core>

#include "aslpd/gain_schedule.hpp"
#include "aslpd/reference.hpp"

namespace aslpd {

using JointMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;

// The loop's view of the plant's inertia: a nominal model (from the plant
// description or the drives' configuration), not the simulated truth.
class InertiaModel {
 public:
  InertiaModel() = default;
  InertiaModel(const InertiaModel&) = delete;
  InertiaModel& operator=(const InertiaModel&) = delete;
  virtual ~InertiaModel() = default;
  virtual int joints() const = 0;
  virtual void inertia(const JointVector& q_rad, JointMatrix& d_kgm2) const = 0;
};

struct GainBoundConfig {
  double period_s = 0.0;
  int delay_ticks = 0;        // feedback + actuation delay, whole ticks
  double safety_factor = 0.5;  // fraction of the stability limit used, (0, 1]
  JointVector reflected_inertia_kgm2;  // empty, or n entries added to diag(D)
  int samples = 1000;          // reference samples over [0, tf]
};

struct GainBound {
  double beta_max = 0.0;             // safety_factor * beta_limit
  double beta_limit = 0.0;           // the stability limit itself
  double lambda_max_per_s = 0.0;     // max over t of lambda_max(D^-1 Kd0)
  double worst_t_s = 0.0;            // where that maximum is
  double loop_gain_limit = 0.0;      // a_max(d)
};

double loop_gain_limit(int delay_ticks);

// Errors: kConfigRate (period), kConfigLimitInvalid (safety factor, delay < 0,
// reflected inertia negative or mis-sized), kConfigReference (joint counts),
// kConfigGainNotPositive (a non-positive-definite inertia along the path).
Code compute_gain_bound(const GainBoundConfig& cfg, const JointVector& kd0,
                        const Reference& reference, const InertiaModel& model, GainBound& out);

enum class GainBoundPolicy : std::uint8_t { kCap, kRefuse };

// Applies the bound to a schedule run for `iterations` iterations. kCap: the
// cap becomes min(cap, beta_max), and `capped` says whether that bites within
// the run (the caller warns). kRefuse: kConfigScheduleInvalid when the
// schedule would exceed beta_max within the run.
Code apply_gain_bound(ScheduleConfig& schedule, double beta_max, int iterations,
                      GainBoundPolicy policy, bool& capped);

}  // namespace aslpd
