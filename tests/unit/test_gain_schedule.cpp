#include <gtest/gtest.h>

#include <limits>

#include "aslpd/gain_schedule.hpp"

namespace aslpd {
namespace {

TEST(GainSchedule, PaperScheduleIsOneThenTwoJ) {
  GainSchedule s;
  ASSERT_EQ(s.configure({}), Code::kOk);
  EXPECT_DOUBLE_EQ(s.beta(0), 1.0);
  EXPECT_DOUBLE_EQ(s.beta(1), 2.0);
  EXPECT_DOUBLE_EQ(s.beta(4), 8.0);
  EXPECT_DOUBLE_EQ(s.beta(8), 16.0);
}

TEST(GainSchedule, ConstantLinearGeometric) {
  GainSchedule s;
  ScheduleConfig c{};
  c.kind = ScheduleKind::kConstant;
  c.a = 1.0;
  ASSERT_EQ(s.configure(c), Code::kOk);
  EXPECT_DOUBLE_EQ(s.beta(0), 1.0);
  EXPECT_DOUBLE_EQ(s.beta(50), 1.0);

  c.kind = ScheduleKind::kLinear;
  c.a = 1.5;
  c.b = 0.5;
  ASSERT_EQ(s.configure(c), Code::kOk);
  EXPECT_DOUBLE_EQ(s.beta(0), 1.5);
  EXPECT_DOUBLE_EQ(s.beta(3), 3.0);

  c.kind = ScheduleKind::kGeometric;
  c.r = 1.5;
  ASSERT_EQ(s.configure(c), Code::kOk);
  EXPECT_DOUBLE_EQ(s.beta(0), 1.0);
  EXPECT_DOUBLE_EQ(s.beta(2), 2.25);
}

TEST(GainSchedule, CapHoldsBetaAtMaximum) {
  GainSchedule s;
  ScheduleConfig c{};
  c.cap = 12.0;
  ASSERT_EQ(s.configure(c), Code::kOk);
  EXPECT_DOUBLE_EQ(s.beta(5), 10.0);
  EXPECT_DOUBLE_EQ(s.beta(6), 12.0);
  EXPECT_DOUBLE_EQ(s.beta(100), 12.0);
  // Non-decreasing across the cap.
  for (int j = 0; j < 200; ++j) EXPECT_LE(s.beta(j), s.beta(j + 1));
}

TEST(GainSchedule, RejectsBelowOneDecreasingOrNonFinite) {
  GainSchedule s;
  ScheduleConfig c{};
  c.kind = ScheduleKind::kConstant;
  c.a = 0.5;
  EXPECT_EQ(s.configure(c), Code::kConfigScheduleInvalid);
  c.kind = ScheduleKind::kLinear;
  c.a = 2.0;
  c.b = -0.1;
  EXPECT_EQ(s.configure(c), Code::kConfigScheduleInvalid);
  c.a = 0.9;
  c.b = 1.0;
  EXPECT_EQ(s.configure(c), Code::kConfigScheduleInvalid);
  c.kind = ScheduleKind::kGeometric;
  c.r = 0.99;
  EXPECT_EQ(s.configure(c), Code::kConfigScheduleInvalid);
  c.r = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.configure(c), Code::kConfigScheduleInvalid);
  ScheduleConfig capped{};
  capped.cap = 0.5;  // below beta(0) = 1
  EXPECT_EQ(s.configure(capped), Code::kConfigScheduleInvalid);
  capped.cap = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.configure(capped), Code::kConfigScheduleInvalid);
}

}  // namespace
}  // namespace aslpd
