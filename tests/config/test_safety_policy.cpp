// The hardware policies `aslpd run` decides outside the loop (issue 14,
// tools/aslpd/safety_policy.hpp): a resumed profile on a real arm stays below the beta cap,
// and the safe stop's per-drive result becomes the summary line and exit code 5. In memory;
// the Cia402Hal side of it (per-drive state after a real safe stop) is checked in
// tests/cia402/test_cia402_master.cpp.
#include <gtest/gtest.h>

#include <string>

#include "safety_policy.hpp"

namespace {

using namespace aslpd::cli::safety;

TEST(ResumeOnARealArm, RefusedWhenTheNextBetaExceedsTheCapNamingBoth) {
  aslpd::ScheduleConfig paper{};  // beta(j) = 2 j, no cap
  // Nine iterations saved (0..8) under a cap of 16: beta(9) = 18.
  const std::string why = resume_refusal(paper, 16.0, 9);
  EXPECT_NE(why.find("iteration 9"), std::string::npos) << why;
  EXPECT_NE(why.find("beta(9) = 18"), std::string::npos) << why;
  EXPECT_NE(why.find("cap 16"), std::string::npos) << why;
  // At or below the cap: allowed (beta(8) = 16 is the cap itself).
  EXPECT_EQ(resume_refusal(paper, 16.0, 8), "");
  EXPECT_EQ(resume_refusal(paper, 16.0, 1), "");
  // The file's own cap does not hide the law: the capped schedule says 16, the law 18.
  aslpd::ScheduleConfig capped = paper;
  capped.cap = 16.0;
  EXPECT_NE(resume_refusal(capped, 16.0, 9), "");
}

SafeStopOutcome two_drives(bool first, bool second) {
  SafeStopOutcome o{};
  o.drives = 2;
  o.confirmed[0] = first;
  o.confirmed[1] = second;
  o.node_id[0] = 1;
  o.node_id[1] = 2;
  return o;
}

TEST(SafeStopOutcome, TheSummaryNamesEachDriveAndAnUnconfirmedStopIsExit5) {
  const SafeStopOutcome mixed = two_drives(true, false);
  EXPECT_EQ(describe(mixed), "safe stop confirmed by drive 1 (node 1), unconfirmed by drive 2 (node 2)");
  EXPECT_EQ(exit_code_after_stop(3, mixed), 5);
  EXPECT_EQ(exit_code_after_stop(130, mixed), 5);  // before the signal's code too
  const SafeStopOutcome none = two_drives(false, false);
  EXPECT_EQ(describe(none), "safe stop unconfirmed by drive 1 (node 1), drive 2 (node 2)");
  EXPECT_EQ(exit_code_after_stop(3, none), 5);
  const SafeStopOutcome all = two_drives(true, true);
  EXPECT_EQ(describe(all), "safe stop confirmed by drive 1 (node 1), drive 2 (node 2)");
  EXPECT_EQ(exit_code_after_stop(3, all), 3);  // the fault's own code stays
  EXPECT_EQ(exit_code_after_stop(143, all), 143);
}

TEST(SafeStopOutcome, SafeStatesAreTheMastersSafeStates) {
  using aslpd::cia402::PowerState;
  EXPECT_TRUE(safe_power_state(PowerState::kQuickStopActive));
  EXPECT_TRUE(safe_power_state(PowerState::kSwitchOnDisabled));
  EXPECT_TRUE(safe_power_state(PowerState::kFault));
  EXPECT_FALSE(safe_power_state(PowerState::kOperationEnabled));
  EXPECT_FALSE(safe_power_state(PowerState::kSwitchedOn));
  EXPECT_FALSE(safe_power_state(PowerState::kUnknown));
}

}  // namespace
