// The paper's Table 1 reproduced by the whole loop (controller, executive,
// in-process HAL, serial-arm plant). The yardstick is the published table;
// the tolerances are the issue's: 10 % per cell at the default rate, and the
// default rate converged (halving the period moves no cell by more than 2 %).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "paper_values.hpp"
#include "serial_study.hpp"

namespace aslpd {
namespace {

struct Cells {
  double v[4][5];
};

std::vector<IterationReport> run(const tools::SerialStudyConfig& cfg) {
  tools::SerialStudy s;
  EXPECT_EQ(s.configure(cfg), "");
  std::vector<IterationReport> out;
  for (int j = 0; j < cfg.iterations; ++j) {
    out.push_back(s.run_iteration(j));
    EXPECT_EQ(out.back().result, Code::kOk) << "iteration " << j;
  }
  return out;
}

Cells table1_cells(const std::vector<IterationReport>& reps) {
  Cells c{};
  for (int col = 0; col < 5; ++col) {
    const auto& m = reps.at(static_cast<std::size_t>(paper::kTable1Iterations[col])).metrics;
    c.v[0][col] = m.max_abs_e_rad[0];
    c.v[1][col] = m.max_abs_e_rad[1];
    c.v[2][col] = m.max_abs_edot_rad_s[0];
    c.v[3][col] = m.max_abs_edot_rad_s[1];
  }
  return c;
}

class Table1 : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tools::SerialStudyConfig cfg{};
    default_rate_ = cfg.rate_hz;
    at_default_ = table1_cells(run(cfg));
    cfg.rate_hz *= 2.0;
    at_double_ = table1_cells(run(cfg));
  }
  static inline Cells at_default_{};
  static inline Cells at_double_{};
  static inline double default_rate_ = 0.0;
};

TEST_F(Table1, EveryCellWithinTenPercentOfThePaper) {
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 5; ++col) {
      const double paper = paper::kTable1[row][col];
      const double ours = at_default_.v[row][col];
      EXPECT_LE(std::fabs(ours / paper - 1.0), 0.10)
          << paper::kTable1Rows[row] << " iteration " << paper::kTable1Iterations[col]
          << ": ours " << ours << " paper " << paper << " at " << default_rate_ << " Hz";
    }
  }
}

TEST_F(Table1, DefaultRateIsConvergedHalvingThePeriodMovesNoCellMoreThanTwoPercent) {
  for (int row = 0; row < 4; ++row) {
    for (int col = 0; col < 5; ++col) {
      const double a = at_default_.v[row][col];
      const double b = at_double_.v[row][col];
      EXPECT_LE(std::fabs(a / b - 1.0), 0.02)
          << paper::kTable1Rows[row] << " iteration " << paper::kTable1Iterations[col] << ": "
          << a << " at " << default_rate_ << " Hz vs " << b << " at " << 2 * default_rate_;
    }
  }
}

TEST(Figure4, FinalErrorsIndependentOfDisturbanceLevel) {
  // Fig. 4: for a = 0, 1, 10, 50, 100 the final two iterations' max errors agree.
  const double levels[] = {0.0, 1.0, 10.0, 50.0, 100.0};
  std::vector<std::vector<IterationReport>> runs;
  for (double a : levels) {
    tools::SerialStudyConfig cfg{};
    cfg.disturbance = a;
    cfg.trace_iterations.clear();
    runs.push_back(run(cfg));
  }
  // The disturbance really matters before learning: iteration 0 differs.
  EXPECT_GT(std::fabs(runs[4][0].metrics.max_abs_e_rad[1] / runs[0][0].metrics.max_abs_e_rad[1] - 1.0),
            0.05);
  for (int j : {7, 8}) {
    for (int i = 0; i < 2; ++i) {
      const auto& ref = runs[0][static_cast<std::size_t>(j)].metrics;
      for (std::size_t r = 1; r < runs.size(); ++r) {
        const auto& m = runs[r][static_cast<std::size_t>(j)].metrics;
        EXPECT_LE(std::fabs(m.max_abs_e_rad[i] / ref.max_abs_e_rad[i] - 1.0), 0.05)
            << "a=" << levels[r] << " iteration " << j << " joint " << i + 1;
        EXPECT_LE(std::fabs(m.max_abs_edot_rad_s[i] / ref.max_abs_edot_rad_s[i] - 1.0), 0.05)
            << "a=" << levels[r] << " iteration " << j << " joint " << i + 1;
      }
    }
  }
}

TEST(SerialStudy, ErrorsFallEveryIterationAndAslPdBeatsPlainPd) {
  tools::SerialStudyConfig cfg{};
  cfg.trace_iterations.clear();
  const auto asl = run(cfg);
  for (std::size_t j = 1; j < asl.size(); ++j) {
    EXPECT_LT(asl[j].metrics.max_abs_e_rad[0], asl[j - 1].metrics.max_abs_e_rad[0]) << j;
  }
  // Same guards and switched gains but no feedforward store: learning matters.
  cfg.feedforward = false;
  const auto pd = run(cfg);
  EXPECT_GT(pd[8].metrics.max_abs_e_rad[0], 5.0 * asl[8].metrics.max_abs_e_rad[0]);
}

}  // namespace
}  // namespace aslpd
