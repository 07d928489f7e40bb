// Zero-phase low-pass ("Q-filter") for a stored feedforward profile, applied
// between iterations: u <- Q u. Why: across iterations the error evolves as
// e^j = S_j e^{j-1}; some band always has |S_j| > 1 (Bode's sensitivity
// integral) and grows every iteration, and encoder noise accumulates in the
// stored torque. A low-pass on the learned profile stops both, at the price
// of an error floor above its cut-off (the robustness/accuracy trade-off).
//
// Butterworth of even order N (N/2 biquads, bilinear transform with
// pre-warping), run forward then backward: zero phase, magnitude squared
// (so -6 dB at the cut-off, effective order 2N).
// Edges: each pass starts in the filter's steady state for its first sample,
// i.e. the profile is extended beyond t = 0 and t_f by its end values, so a
// profile that starts or ends at a non-zero torque (gravity!) is not pulled
// towards zero. Why not filtfilt's odd reflection (2 x_0 - x_k): measured on
// the serial arm at 1 kHz with a one-tick delay, reflection extrapolates the
// start transient and pushes it back into the profile every iteration
// (max |e2'| grew 0.014 -> 0.05 rad/s from iteration 100 to 600), while the
// steady-state start stays flat (0.003 rad/s from iteration 100 to 600).
//
// Memory: scratch of capacity_ticks doubles, handed in at configure. Cost of
// apply(): 2 passes x N/2 biquads x ticks per joint, no allocation (about 10
// flops per sample and section).
#pragma once

#include <cstddef>
#include <span>

#include "aslpd/hal/fault.hpp"
#include "aslpd/types.hpp"

namespace aslpd {

struct QFilterConfig {
  double cutoff_hz = 20.0;
  int order = 2;  // even, 2..8
};

class QFilter {
 public:
  static constexpr int kMaxSections = 4;

  static std::size_t required_scratch(std::size_t capacity_ticks) { return capacity_ticks; }

  // Errors: kConfigLimitInvalid (order odd / out of range, cut-off not in
  // (0, rate/2)), kConfigCapacity (scratch too small).
  Code configure(const QFilterConfig& cfg, double rate_hz, std::span<double> scratch,
                 std::size_t capacity_ticks);

  // Filters joint `joint` of a tick-major profile (stride = joints) in place.
  void apply(std::span<double> profile, std::size_t ticks, int joints, int joint);

 private:
  struct Biquad {
    double b0, b1, b2, a1, a2;
  };
  void run_pass(double* x, std::size_t n) const;

  Biquad sections_[kMaxSections]{};
  int n_sections_ = 0;
  std::size_t capacity_ticks_ = 0;
  std::span<double> scratch_{};
};

}  // namespace aslpd
