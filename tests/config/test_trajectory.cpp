// Trajectory files: each refusal names the row's CSV line and the column, a
// non-uniform file is resampled with a warning, and the sampled reference
// reproduces the function the samples came from without allocating.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "aslpd/config/config.hpp"
#include "aslpd/config/trajectory.hpp"

// Counts heap allocations: malloc, which libstdc++'s operator new calls.
extern "C" void* __libc_malloc(std::size_t);
namespace {
std::atomic<long> g_allocs{0};
}
extern "C" void* malloc(std::size_t n) {
  g_allocs.fetch_add(1);
  return __libc_malloc(n);
}


namespace {

using aslpd::config::Diagnostic;
using aslpd::config::TrajectoryData;
using aslpd::config::TrajectoryFileConfig;

constexpr double kDt = 1e-3;
constexpr int kRows = 1001;  // 1 s

// (sin 3t, cos 3t) and exact derivatives; cells[r][c] as text, so a case can
// replace any one of them.
std::vector<std::vector<std::string>> paper_cells(int rows = kRows, double t0 = 0.0) {
  std::vector<std::vector<std::string>> out;
  char buf[40];
  for (int r = 0; r < rows; ++r) {
    const double t = t0 + r * kDt;
    const double v[] = {t, std::sin(3 * t), 3 * std::cos(3 * t), -9 * std::sin(3 * t),
                        std::cos(3 * t), -3 * std::sin(3 * t), -9 * std::cos(3 * t)};
    std::vector<std::string> row;
    for (double x : v) {
      std::snprintf(buf, sizeof buf, "%.17g", x);
      row.emplace_back(buf);
    }
    out.push_back(row);
  }
  return out;
}

const char* kHeader = "t_s,q1_rad,qdot1_rad_s,qddot1_rad_s2,q2_rad,qdot2_rad_s,qddot2_rad_s2";

std::string csv(const std::vector<std::vector<std::string>>& cells, const char* header = kHeader) {
  std::string s = std::string(header) + "\n";
  for (const auto& row : cells) {
    for (std::size_t c = 0; c < row.size(); ++c) s += (c ? "," : "") + row[c];
    s += "\n";
  }
  return s;
}

bool parse(const std::string& text, TrajectoryData& d, std::vector<Diagnostic>& diags,
           double max_jerk = 1000.0, int joints = 2) {
  TrajectoryFileConfig cfg;
  cfg.max_jerk_rad_s3 = max_jerk;
  return aslpd::config::parse_trajectory_csv(text, "traj.csv", cfg, joints, d, diags);
}

std::string dump(const std::vector<Diagnostic>& ds) {
  std::string s;
  for (const auto& d : ds) s += "  " + d.format() + "\n";
  return s;
}

// True if some error names this column at this CSV line and says `what`.
bool has(const std::vector<Diagnostic>& ds, const std::string& key, int line, const char* what) {
  for (const auto& d : ds) {
    if (!d.warning && d.key == key && d.line == line && d.message.find(what) != std::string::npos) {
      return true;
    }
  }
  return false;
}

// Data row index r (0-based) sits on CSV line r + 2 (the header is line 1).
constexpr int line_of(int r) { return r + 2; }

TEST(Trajectory, PaperSinusoidIsAccepted) {
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(parse(csv(paper_cells()), d, diags)) << dump(diags);
  EXPECT_TRUE(diags.empty()) << dump(diags);
  EXPECT_EQ(d.joints, 2);
  EXPECT_EQ(d.rows(), static_cast<std::size_t>(kRows));
  EXPECT_NEAR(d.duration_s(), 1.0, 1e-12);
}

struct RowCase {
  const char* name;
  int row;
  int column;  // 0-based cell
  const char* value;
  const char* key;
  const char* what;
};

class BadRow : public ::testing::TestWithParam<RowCase> {};

TEST_P(BadRow, NamesRowAndColumn) {
  const RowCase& c = GetParam();
  auto cells = paper_cells();
  cells[static_cast<std::size_t>(c.row)][static_cast<std::size_t>(c.column)] = c.value;
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(parse(csv(cells), d, diags));
  EXPECT_TRUE(has(diags, c.key, line_of(c.row), c.what)) << c.name << ":\n" << dump(diags);
}

INSTANTIATE_TEST_SUITE_P(
    Table, BadRow,
    ::testing::Values(
        RowCase{"time_repeats", 10, 0, "0.009", "t_s", "increase strictly"},
        RowCase{"time_goes_back", 500, 0, "0.2", "t_s", "increase strictly"},
        RowCase{"nan_value", 5, 2, "nan", "qdot1_rad_s", "finite number"},
        RowCase{"overflowing_value", 7, 4, "1e400", "q2_rad", "finite number"},
        RowCase{"not_a_number", 8, 6, "abc", "qddot2_rad_s2", "finite number"},
        RowCase{"velocity_off", 50, 2, "7", "qdot1_rad_s", "velocity disagrees"},
        RowCase{"position_step_not_smooth", 200, 4, "3", "qdot2_rad_s", "velocity disagrees"},
        RowCase{"acceleration_off", 100, 6, "40", "qddot2_rad_s2", "acceleration disagrees"}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(Trajectory, JerkAboveTheBoundIsNotSmooth) {
  // |d3/dt3 sin 3t| = 27 cos 3t: above 10 from the first interval on.
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(parse(csv(paper_cells()), d, diags, 10.0));
  EXPECT_TRUE(has(diags, "qddot1_rad_s2", line_of(1), "not smooth")) << dump(diags);
}

TEST(Trajectory, WrongRowLength) {
  auto cells = paper_cells();
  cells[20].pop_back();
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(parse(csv(cells), d, diags));
  EXPECT_TRUE(has(diags, "", line_of(20), "expected 7 values")) << dump(diags);
}

TEST(Trajectory, HeaderNamesAndJointCount) {
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(parse(csv(paper_cells(), "t,q1_rad,qdot1_rad_s,qddot1_rad_s2,q2_rad,qdot2_rad_s,qddot2_rad_s2"),
                     d, diags));
  EXPECT_TRUE(has(diags, "header", 1, "must be named t_s")) << dump(diags);
  diags.clear();
  EXPECT_FALSE(parse(csv(paper_cells()), d, diags, 1000.0, 3));
  EXPECT_TRUE(has(diags, "header", 1, "the configuration 3")) << dump(diags);
}

TEST(Trajectory, TooFewRowsAndLateStart) {
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  EXPECT_FALSE(parse(csv(paper_cells(3)), d, diags));
  EXPECT_TRUE(has(diags, "t_s", line_of(2), "at least 4 rows")) << dump(diags);
  diags.clear();
  EXPECT_FALSE(parse(csv(paper_cells(100, 0.5)), d, diags));
  EXPECT_TRUE(has(diags, "t_s", line_of(0), "start at 0")) << dump(diags);
}

TEST(Trajectory, NonUniformIsResampledWithAWarning) {
  // 1 ms steps for the first 0.3 s, 2 ms after: consistent data, uneven grid.
  std::vector<std::vector<std::string>> cells;
  char buf[40];
  for (double t = 0.0; t <= 1.0 + 1e-12; t += (t < 0.3 - 1e-12 ? 1e-3 : 2e-3)) {
    const double v[] = {t, std::sin(3 * t), 3 * std::cos(3 * t), -9 * std::sin(3 * t),
                        std::cos(3 * t), -3 * std::sin(3 * t), -9 * std::cos(3 * t)};
    std::vector<std::string> row;
    for (double x : v) {
      std::snprintf(buf, sizeof buf, "%.17g", x);
      row.emplace_back(buf);
    }
    cells.push_back(row);
  }
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(parse(csv(cells), d, diags)) << dump(diags);
  ASSERT_EQ(diags.size(), 1u) << dump(diags);
  EXPECT_TRUE(diags[0].warning);
  EXPECT_NE(diags[0].message.find("resampled"), std::string::npos);
  EXPECT_NEAR(d.dt_s, 2e-3, 1e-12);  // the median step
  aslpd::config::SampledReference ref;
  ASSERT_TRUE(ref.configure(d));
  aslpd::ReferenceSample s;
  for (double t = 0.0; t < 0.99; t += 0.0137) {
    ref.sample(t, s);
    EXPECT_NEAR(s.q_rad(0), std::sin(3 * t), 1e-8) << t;
    EXPECT_NEAR(s.qdot_rad_s(1), -3 * std::sin(3 * t), 1e-6) << t;
  }
}

TEST(SampledReference, ReproducesTheSampledFunctionWithoutAllocating) {
  TrajectoryData d;
  std::vector<Diagnostic> diags;
  ASSERT_TRUE(parse(csv(paper_cells()), d, diags)) << dump(diags);
  aslpd::config::SampledReference ref;
  ASSERT_TRUE(ref.configure(d));
  EXPECT_EQ(ref.joints(), 2);
  aslpd::ReferenceSample s;
  ref.sample(0.0, s);
  const long before = g_allocs.load();
  double worst_q = 0.0, worst_v = 0.0, worst_a = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * 0.99 / 4000.0 + 1.234e-4;  // between samples
    ref.sample(t, s);
    worst_q = std::fmax(worst_q, std::fabs(s.q_rad(0) - std::sin(3 * t)));
    worst_v = std::fmax(worst_v, std::fabs(s.qdot_rad_s(0) - 3 * std::cos(3 * t)));
    worst_a = std::fmax(worst_a, std::fabs(s.qddot_rad_s2(1) + 9 * std::cos(3 * t)));
  }
  EXPECT_EQ(g_allocs.load(), before);
  // Cubic Hermite: h^4/384 |q''''| ~ 2e-13 for q and q'; linear q'': h^2/8 |q''''| ~ 1e-5.
  EXPECT_LT(worst_q, 1e-10);
  EXPECT_LT(worst_v, 1e-9);
  EXPECT_LT(worst_a, 2e-5);
  ref.sample(5.0, s);  // past the end: the last sample is held
  EXPECT_NEAR(s.q_rad(0), std::sin(3.0), 1e-12);
}

TEST(TrajectoryConfig, ErrorsOfTheFileReachTheConfigDiagnostics) {
  const std::string dir = ::testing::TempDir();
  auto cells = paper_cells();
  cells[42][2] = "7";
  std::ofstream(dir + "bad_traj.csv") << csv(cells);
  const std::string cfg =
      "format_version: 1\nbackend: {kind: in-process}\njoints: [{name: a}, {name: b}]\n"
      "controller: {kp0_Nm_per_rad: [20, 10], kd0_Nm_s_per_rad: [20, 10], schedule: {kind: paper}}\n"
      "task:\n  reference: {kind: trajectory-file, file: bad_traj.csv}\n  rate_hz: 1000\n  iterations: 3\n";
  const auto r = aslpd::config::load_config_text(cfg, "cfg.yaml", dir);
  EXPECT_FALSE(r.ok());
  bool config_side = false;
  for (const auto& d : r.diagnostics) config_side |= d.key == "task.reference.file" && d.line == 6;
  EXPECT_TRUE(config_side) << dump(r.diagnostics);
  EXPECT_TRUE(has(r.diagnostics, "qdot1_rad_s", line_of(42), "velocity disagrees")) << dump(r.diagnostics);

  std::ofstream(dir + "good_traj.csv") << csv(paper_cells());
  std::string good = cfg;
  good.replace(good.find("bad_traj"), 8, "good_traj");
  const auto ok = aslpd::config::load_config_text(good, "cfg.yaml", dir);
  EXPECT_TRUE(ok.ok()) << dump(ok.diagnostics);
  EXPECT_EQ(ok.trajectory.rows(), static_cast<std::size_t>(kRows));
  EXPECT_DOUBLE_EQ(aslpd::config::task_duration_s(ok), 1.0);
}

}  // namespace
