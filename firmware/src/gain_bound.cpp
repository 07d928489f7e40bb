#include "aslpd/gain_bound.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>

namespace aslpd {

double loop_gain_limit(int delay_ticks) {
  return 2.0 * std::sin(std::numbers::pi / (2.0 * (2.0 * delay_ticks + 1.0)));
}

Code compute_gain_bound(const GainBoundConfig& cfg, const JointVector& kd0,
                        const Reference& reference, const InertiaModel& model, GainBound& out) {
  const int n = reference.joints();
  if (!(cfg.period_s > 0.0) || !std::isfinite(cfg.period_s)) return Code::kConfigRate;
  if (!(cfg.safety_factor > 0.0) || cfg.safety_factor > 1.0 || cfg.delay_ticks < 0 ||
      cfg.samples < 2) {
    return Code::kConfigLimitInvalid;
  }
  if (n < 1 || model.joints() != n || kd0.size() != n) return Code::kConfigReference;
  const bool add_rotor = cfg.reflected_inertia_kgm2.size() != 0;
  if (add_rotor && cfg.reflected_inertia_kgm2.size() != n) return Code::kConfigLimitInvalid;
  for (int i = 0; add_rotor && i < n; ++i) {
    if (!(cfg.reflected_inertia_kgm2(i) >= 0.0)) return Code::kConfigLimitInvalid;
  }

  JointMatrix kd = JointMatrix::Zero(n, n);
  for (int i = 0; i < n; ++i) kd(i, i) = kd0(i);
  JointMatrix d(n, n);
  ReferenceSample s;
  double worst = 0.0;
  double worst_t = 0.0;
  for (int k = 0; k < cfg.samples; ++k) {
    const double t = reference.duration_s() * k / (cfg.samples - 1);
    reference.sample(t, s);
    model.inertia(s.q_rad, d);
    for (int i = 0; add_rotor && i < n; ++i) d(i, i) += cfg.reflected_inertia_kgm2(i);
    // Kd0 x = lambda D x: lambda are the eigenvalues of D^-1 Kd0.
    Eigen::GeneralizedSelfAdjointEigenSolver<JointMatrix> es(kd, d, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return Code::kConfigGainNotPositive;
    const double lam = es.eigenvalues().maxCoeff();
    if (!(lam > 0.0) || !std::isfinite(lam)) return Code::kConfigGainNotPositive;
    if (lam > worst) {
      worst = lam;
      worst_t = t;
    }
  }
  out.loop_gain_limit = loop_gain_limit(cfg.delay_ticks);
  out.lambda_max_per_s = worst;
  out.worst_t_s = worst_t;
  out.beta_limit = out.loop_gain_limit / (cfg.period_s * worst);
  out.beta_max = cfg.safety_factor * out.beta_limit;
  return Code::kOk;
}

Code apply_gain_bound(ScheduleConfig& schedule, double beta_max, int iterations,
                      GainBoundPolicy policy, bool& capped) {
  capped = false;
  GainSchedule probe;
  if (const Code c = probe.configure(schedule); !ok(c)) return c;
  if (!(beta_max >= 1.0)) return Code::kConfigScheduleInvalid;  // not even beta(0) = 1 fits
  const double peak = probe.beta(iterations > 0 ? iterations - 1 : 0);
  if (peak <= beta_max) return Code::kOk;
  if (policy == GainBoundPolicy::kRefuse) return Code::kConfigScheduleInvalid;
  schedule.cap = beta_max < schedule.cap ? beta_max : schedule.cap;
  capped = true;
  return Code::kOk;
}

}  // namespace aslpd
