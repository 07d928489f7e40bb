#include <gtest/gtest.h>

#include <cmath>

#include "aslpd/reference.hpp"

namespace aslpd {
namespace {

TEST(SinusoidReference, PaperSerialIsSin3tCos3t) {
  SinusoidReference r;
  SinusoidReference::make_paper_serial(r);
  ASSERT_EQ(r.joints(), 2);
  EXPECT_DOUBLE_EQ(r.duration_s(), 5.0);
  ReferenceSample s;
  for (double t : {0.0, 0.4, 1.7, 5.0}) {
    r.sample(t, s);
    EXPECT_NEAR(s.q_rad(0), std::sin(3 * t), 1e-12);
    EXPECT_NEAR(s.q_rad(1), std::cos(3 * t), 1e-12);
    EXPECT_NEAR(s.qdot_rad_s(0), 3 * std::cos(3 * t), 1e-12);
    EXPECT_NEAR(s.qdot_rad_s(1), -3 * std::sin(3 * t), 1e-12);
    EXPECT_NEAR(s.qddot_rad_s2(0), -9 * std::sin(3 * t), 1e-12);
    EXPECT_NEAR(s.qddot_rad_s2(1), -9 * std::cos(3 * t), 1e-12);
  }
}

TEST(SinusoidReference, DerivativesAgreeWithFiniteDifferences) {
  const SinusoidReference::Joint j[3] = {{0.5, 2.0, 0.3, 0.1}, {1.2, 0.7, -1.0, 0.0},
                                         {0.1, 9.0, 0.0, -0.4}};
  SinusoidReference r;
  r.configure(j, 3, 2.0);
  ASSERT_EQ(r.joints(), 3);
  ReferenceSample a, b, c;
  const double h = 1e-5, t = 0.83;
  r.sample(t - h, a);
  r.sample(t, b);
  r.sample(t + h, c);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(b.qdot_rad_s(i), (c.q_rad(i) - a.q_rad(i)) / (2 * h), 1e-6);
    EXPECT_NEAR(b.qddot_rad_s2(i), (c.qdot_rad_s(i) - a.qdot_rad_s(i)) / (2 * h), 1e-5);
  }
}

TEST(SinusoidReference, InvalidConfigurationLeavesNoJoints) {
  const SinusoidReference::Joint j[1] = {{1, 1, 0, 0}};
  SinusoidReference r;
  r.configure(j, 1, 0.0);
  EXPECT_EQ(r.joints(), 0);
  r.configure(j, kMaxJoints + 1, 1.0);
  EXPECT_EQ(r.joints(), 0);
}

}  // namespace
}  // namespace aslpd
