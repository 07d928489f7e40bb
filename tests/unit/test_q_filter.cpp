#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "aslpd/q_filter.hpp"

namespace aslpd {
namespace {

constexpr double kRate = 1000.0;

// Two joints interleaved; joint 0 gets f(t), joint 1 gets g(t).
template <typename F, typename G>
std::vector<double> profile(std::size_t n, F f, G g) {
  std::vector<double> p(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) / kRate;
    p[2 * k] = f(t);
    p[2 * k + 1] = g(t);
  }
  return p;
}

struct Rig {
  std::vector<double> scratch;
  QFilter f;
  Rig(double cutoff_hz, int order, std::size_t cap) : scratch(QFilter::required_scratch(cap)) {
    EXPECT_EQ(f.configure({cutoff_hz, order}, kRate, scratch, cap), Code::kOk);
  }
};

TEST(QFilter, ConstantProfileIsUntouchedIncludingEdges) {
  // Gravity torque is a non-zero constant: the edges must not sag to zero.
  Rig r(20.0, 2, 1000);
  auto p = profile(1000, [](double) { return 42.0; }, [](double) { return -3.0; });
  r.f.apply(p, 1000, 2, 0);
  r.f.apply(p, 1000, 2, 1);
  for (std::size_t k = 0; k < 1000; ++k) {
    EXPECT_NEAR(p[2 * k], 42.0, 1e-9) << k;
    EXPECT_NEAR(p[2 * k + 1], -3.0, 1e-9) << k;
  }
}

TEST(QFilter, PassesLowFrequencyWithZeroPhaseAndStopsHighFrequency) {
  // 1 Hz passes (|H|^2 ~ 1, no delay); 200 Hz (10x cut-off) is gone; the
  // forward-backward squared magnitude at the cut-off is 1/2 (-6 dB).
  const double pi = std::numbers::pi;
  auto low = [&](double t) { return std::sin(2 * pi * 1.0 * t); };
  auto high = [&](double t) { return std::sin(2 * pi * 200.0 * t); };
  Rig r(20.0, 2, 5000);
  auto p = profile(5000, low, high);
  r.f.apply(p, 5000, 2, 0);
  r.f.apply(p, 5000, 2, 1);
  double err_low = 0.0, max_high = 0.0;
  for (std::size_t k = 1000; k < 4000; ++k) {  // away from the edges
    const double t = static_cast<double>(k) / kRate;
    err_low = std::fmax(err_low, std::fabs(p[2 * k] - low(t)));
    max_high = std::fmax(max_high, std::fabs(p[2 * k + 1]));
  }
  EXPECT_LT(err_low, 1e-3);   // a phase lag of one tick alone would be 6e-3
  EXPECT_LT(max_high, 1e-3);  // analytic |H(200 Hz)|^2 for order 2 at 20 Hz: ~1e-4

  Rig c(20.0, 2, 5000);
  auto q = profile(5000, [&](double t) { return std::sin(2 * pi * 20.0 * t); },
                   [](double) { return 0.0; });
  c.f.apply(q, 5000, 2, 0);
  double amp = 0.0;
  for (std::size_t k = 1000; k < 4000; ++k) amp = std::fmax(amp, std::fabs(q[2 * k]));
  EXPECT_NEAR(amp, 0.5, 0.01);
}

TEST(QFilter, HigherOrderIsSteeper) {
  const double pi = std::numbers::pi;
  auto sig = [&](double t) { return std::sin(2 * pi * 40.0 * t); };  // 2x cut-off
  double amp[2] = {0, 0};
  int i = 0;
  for (int order : {2, 4}) {
    Rig r(20.0, order, 4000);
    auto p = profile(4000, sig, [](double) { return 0.0; });
    r.f.apply(p, 4000, 2, 0);
    for (std::size_t k = 1000; k < 3000; ++k) amp[i] = std::fmax(amp[i], std::fabs(p[2 * k]));
    ++i;
  }
  EXPECT_LT(amp[1], 0.5 * amp[0]);
}

TEST(QFilter, RejectsBadSettings) {
  std::vector<double> s(100);
  QFilter f;
  EXPECT_EQ(f.configure({20.0, 3}, kRate, s, 100), Code::kConfigLimitInvalid);
  EXPECT_EQ(f.configure({20.0, 10}, kRate, s, 100), Code::kConfigLimitInvalid);
  EXPECT_EQ(f.configure({600.0, 2}, kRate, s, 100), Code::kConfigLimitInvalid);  // > Nyquist
  EXPECT_EQ(f.configure({0.0, 2}, kRate, s, 100), Code::kConfigLimitInvalid);
  EXPECT_EQ(f.configure({20.0, 2}, kRate, s, 101), Code::kConfigCapacity);
}

}  // namespace
}  // namespace aslpd
