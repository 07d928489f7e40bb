#include "aslpd/q_filter.hpp"

#include <cmath>
#include <numbers>

namespace aslpd {

Code QFilter::configure(const QFilterConfig& cfg, double rate_hz, std::span<double> scratch,
                        std::size_t capacity_ticks) {
  n_sections_ = 0;
  if (cfg.order < 2 || cfg.order > 2 * kMaxSections || cfg.order % 2 != 0) {
    return Code::kConfigLimitInvalid;
  }
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) return Code::kConfigRate;
  if (!(cfg.cutoff_hz > 0.0) || !(cfg.cutoff_hz < 0.5 * rate_hz)) {
    return Code::kConfigLimitInvalid;
  }
  if (scratch.size() < required_scratch(capacity_ticks)) {
    return Code::kConfigCapacity;
  }
  // RBJ low-pass biquads with the Butterworth section Qs: the bilinear
  // transform with pre-warping at the cut-off.
  const double w0 = 2.0 * std::numbers::pi * cfg.cutoff_hz / rate_hz;
  const double cw = std::cos(w0);
  const int n = cfg.order;
  for (int k = 0; k < n / 2; ++k) {
    const double q = 1.0 / (2.0 * std::sin(std::numbers::pi * (2.0 * k + 1.0) / (2.0 * n)));
    const double alpha = std::sin(w0) / (2.0 * q);
    const double a0 = 1.0 + alpha;
    Biquad& s = sections_[k];
    s.b0 = (1.0 - cw) / 2.0 / a0;
    s.b1 = (1.0 - cw) / a0;
    s.b2 = s.b0;
    s.a1 = -2.0 * cw / a0;
    s.a2 = (1.0 - alpha) / a0;
  }
  n_sections_ = n / 2;
  capacity_ticks_ = capacity_ticks;
  scratch_ = scratch;
  return Code::kOk;
}

void QFilter::run_pass(double* x, std::size_t n) const {
  for (int si = 0; si < n_sections_; ++si) {
    const Biquad& s = sections_[si];
    // Transposed direct form II, started in the steady state of x[0] (unit
    // DC gain: output equals a constant input).
    const double c = x[0];
    double z2 = c * (s.b2 - s.a2);
    double z1 = c * (s.b1 - s.a1) + z2;
    for (std::size_t i = 0; i < n; ++i) {
      const double in = x[i];
      const double y = s.b0 * in + z1;
      z1 = s.b1 * in - s.a1 * y + z2;
      z2 = s.b2 * in - s.a2 * y;
      x[i] = y;
    }
  }
}

void QFilter::apply(std::span<double> profile, std::size_t ticks, int joints, int joint) {
  if (n_sections_ == 0 || ticks < 2 || ticks > capacity_ticks_ || joint < 0 || joint >= joints) {
    return;
  }
  const auto stride = static_cast<std::size_t>(joints);
  const auto j = static_cast<std::size_t>(joint);
  if (profile.size() < ticks * stride) return;
  double* w = scratch_.data();
  for (std::size_t k = 0; k < ticks; ++k) w[k] = profile[k * stride + j];
  run_pass(w, ticks);
  // Backward pass: reverse, filter, reverse back.
  for (std::size_t a = 0, b = ticks - 1; a < b; ++a, --b) {
    const double t = w[a];
    w[a] = w[b];
    w[b] = t;
  }
  run_pass(w, ticks);
  for (std::size_t k = 0; k < ticks; ++k) profile[k * stride + j] = w[ticks - 1 - k];
}

}  // namespace aslpd
