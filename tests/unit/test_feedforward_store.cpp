#include <gtest/gtest.h>

#include <vector>

#include "aslpd/feedforward_store.hpp"

namespace aslpd {
namespace {

JointVector vec2(double a, double b) {
  JointVector v(2);
  v << a, b;
  return v;
}

// Writes iteration `tag`: tick k gets (tag*1000 + k, -(tag*1000 + k)).
void write_iteration(FeedforwardStore& s, int tag, std::size_t ticks) {
  ASSERT_EQ(s.begin_iteration(ticks), Code::kOk);
  for (std::size_t k = 0; k < ticks; ++k) {
    const double v = tag * 1000.0 + static_cast<double>(k);
    ASSERT_EQ(s.write(static_cast<Tick>(k), vec2(v, -v)), Code::kOk);
  }
}

TEST(FeedforwardStore, ReadsZeroBeforeFirstCommit) {
  std::vector<double> mem(FeedforwardStore::required_doubles(4, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 4, 2), Code::kOk);
  JointVector out;
  s.read(0, out);
  ASSERT_EQ(out.size(), 2);
  EXPECT_EQ(out(0), 0.0);
  write_iteration(s, 1, 4);
  s.read(2, out);  // still nothing committed: T^{-1} = 0
  EXPECT_EQ(out(0), 0.0);
}

TEST(FeedforwardStore, CommitSwapsBanksAndWrapsAround) {
  std::vector<double> mem(FeedforwardStore::required_doubles(5, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 5, 2), Code::kOk);
  JointVector out;
  // Six iterations through two banks: every bank is reused three times and the
  // read bank must always hold the iteration just committed.
  for (int it = 1; it <= 6; ++it) {
    write_iteration(s, it, 5);
    if (it > 1) {
      // While writing iteration it, reads still see iteration it-1.
      s.read(3, out);
      EXPECT_EQ(out(0), (it - 1) * 1000.0 + 3.0);
    }
    ASSERT_EQ(s.commit(), Code::kOk);
    for (Tick k = 0; k < 5; ++k) {
      s.read(k, out);
      EXPECT_EQ(out(0), it * 1000.0 + static_cast<double>(k));
      EXPECT_EQ(out(1), -(it * 1000.0 + static_cast<double>(k)));
    }
  }
  EXPECT_EQ(s.committed_iterations(), 6);
}

TEST(FeedforwardStore, ThreeBanksKeepTwoPreviousIterationsIntact) {
  std::vector<double> mem(FeedforwardStore::required_doubles(3, 2, 3));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 3, 2, 3), Code::kOk);
  write_iteration(s, 1, 3);
  ASSERT_EQ(s.commit(), Code::kOk);
  write_iteration(s, 2, 3);
  ASSERT_EQ(s.commit(), Code::kOk);
  // Writing iteration 3 goes to the third bank: iteration 1's data survives.
  write_iteration(s, 3, 3);
  EXPECT_EQ(mem[0], 1000.0);  // bank 0, tick 0, joint 0
  ASSERT_EQ(s.commit(), Code::kOk);
  write_iteration(s, 4, 3);  // now bank 0 is reused
  EXPECT_EQ(mem[0], 4000.0);
}

TEST(FeedforwardStore, AbortDoesNotSwap) {
  std::vector<double> mem(FeedforwardStore::required_doubles(4, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 4, 2), Code::kOk);
  write_iteration(s, 1, 4);
  ASSERT_EQ(s.commit(), Code::kOk);
  ASSERT_EQ(s.begin_iteration(4), Code::kOk);
  ASSERT_EQ(s.write(0, vec2(-7, -7)), Code::kOk);
  ASSERT_EQ(s.write(1, vec2(-7, -7)), Code::kOk);
  s.abort();
  EXPECT_EQ(s.commit(), Code::kConfigState);  // nothing to commit after abort
  JointVector out;
  s.read(1, out);
  EXPECT_EQ(out(0), 1001.0);
  EXPECT_EQ(s.committed_iterations(), 1);
}

TEST(FeedforwardStore, IncompleteIterationCannotCommit) {
  std::vector<double> mem(FeedforwardStore::required_doubles(4, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 4, 2), Code::kOk);
  ASSERT_EQ(s.begin_iteration(4), Code::kOk);
  ASSERT_EQ(s.write(0, vec2(1, 1)), Code::kOk);
  EXPECT_EQ(s.commit(), Code::kConfigState);
  EXPECT_FALSE(s.has_previous());
}

TEST(FeedforwardStore, CapacityErrors) {
  std::vector<double> mem(FeedforwardStore::required_doubles(4, 2, 2));
  FeedforwardStore s;
  EXPECT_EQ(s.configure(mem, 5, 2), Code::kConfigCapacity);  // storage too small
  EXPECT_EQ(s.configure(mem, 0, 2), Code::kConfigCapacity);
  EXPECT_EQ(s.configure(mem, 4, 2, 1), Code::kConfigCapacity);  // one bank cannot learn
  EXPECT_EQ(s.configure(mem, 4, 0), Code::kConfigJointCount);
  EXPECT_EQ(s.configure(mem, 4, kMaxJoints + 1), Code::kConfigJointCount);
  ASSERT_EQ(s.configure(mem, 4, 2), Code::kOk);
  EXPECT_EQ(s.begin_iteration(5), Code::kConfigCapacity);
  ASSERT_EQ(s.begin_iteration(4), Code::kOk);
  for (Tick k = 0; k < 4; ++k) ASSERT_EQ(s.write(k, vec2(1, 1)), Code::kOk);
  EXPECT_EQ(s.write(4, vec2(1, 1)), Code::kStoreOverflow);
  EXPECT_EQ(s.write(-1, vec2(1, 1)), Code::kStoreOverflow);
}

TEST(FeedforwardStore, OutOfOrderWriteRefused) {
  std::vector<double> mem(FeedforwardStore::required_doubles(4, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 4, 2), Code::kOk);
  ASSERT_EQ(s.begin_iteration(4), Code::kOk);
  EXPECT_EQ(s.write(1, vec2(1, 1)), Code::kConfigState);
}

TEST(FeedforwardStore, ShorterIterationReadsZeroPastItsEnd) {
  std::vector<double> mem(FeedforwardStore::required_doubles(6, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 6, 2), Code::kOk);
  write_iteration(s, 1, 3);
  ASSERT_EQ(s.commit(), Code::kOk);
  JointVector out;
  s.read(2, out);
  EXPECT_EQ(out(0), 1002.0);
  s.read(4, out);
  EXPECT_EQ(out(0), 0.0);
}

}  // namespace
}  // namespace aslpd

namespace aslpd {
namespace {

TEST(FeedforwardStore, ExportAndLoadPreviousProfile) {
  std::vector<double> mem(FeedforwardStore::required_doubles(4, 2, 2));
  FeedforwardStore s;
  ASSERT_EQ(s.configure(mem, 4, 2), Code::kOk);
  EXPECT_TRUE(s.previous_profile().empty());
  const std::vector<double> saved = {1, -1, 2, -2, 3, -3};  // 3 ticks x 2 joints
  EXPECT_EQ(s.load_previous(saved, 4), Code::kConfigCapacity);  // size mismatch
  ASSERT_EQ(s.load_previous(saved, 3), Code::kOk);
  JointVector out;
  s.read(2, out);
  EXPECT_EQ(out(0), 3.0);
  EXPECT_EQ(out(1), -3.0);
  const auto p = s.previous_profile();
  ASSERT_EQ(p.size(), 6u);
  EXPECT_EQ(p[3], -2.0);
  ASSERT_EQ(s.begin_iteration(3), Code::kOk);
  EXPECT_EQ(s.load_previous(saved, 3), Code::kConfigState);  // not while writing
}

}  // namespace
}  // namespace aslpd
