// `reproduce parallel` and `report` as a user meets them: exit codes, one-line
// errors, the files written; for the report, that every figure is a real PNG
// of non-trivial size, that index.html shows them, and that its tables hold
// exactly the cells of the CSVs next to it.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "cli_runner.hpp"
#include "fivebar_study.hpp"

namespace {

namespace fs = std::filesystem;

using aslpd::testing_support::lines;
using aslpd::testing_support::run_cli;
using aslpd::testing_support::slurp;
using Result = aslpd::testing_support::CliResult;

class BadParallelArgument
    : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(BadParallelArgument, OneLineErrorNamingTheArgumentAndExitTwo) {
  const auto [args, name] = GetParam();
  const Result r = run_cli(std::string("reproduce parallel --out ") + ::testing::TempDir() +
                           "par_bad " + args);
  EXPECT_EQ(r.exit_code, 2) << args << " -> " << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(name), std::string::npos) << "error does not name " << name << ": " << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Cli, BadParallelArgument,
    ::testing::Values(std::make_pair("--bogus 3", "--bogus"),
                      std::make_pair("--rate-hz 0", "--rate-hz"),
                      std::make_pair("--rate-hz nan", "--rate-hz"),
                      std::make_pair("--rate-hz inf", "--rate-hz"),
                      std::make_pair("--iterations 0", "--iterations"),
                      std::make_pair("--iterations 2.5", "--iterations"),
                      std::make_pair("--via sideways", "--via"),
                      std::make_pair("--gravity up", "--gravity"),
                      std::make_pair("--mode inside", "--mode"),
                      std::make_pair("--singularity-bound nan", "--singularity-bound"),
                      std::make_pair("--singularity-bound 0.5", "--singularity-bound")));

TEST(Parallel, SingularReferenceRefusedWithTimeAndConfigurationExitTwo) {
  // The path's worst condition number is 5.57 (chain 2 folded at A).
  const Result r = run_cli("reproduce parallel --singularity-bound 5 --out " +
                           ::testing::TempDir() + "par_sing");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("refused at t = 0.0000 s"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("q = ("), std::string::npos) << r.err;
}

TEST(Parallel, WritesIterationsCsvInTheSerialFormatMatchingTheStudyAndTorqueTraces) {
  const std::string dir = ::testing::TempDir() + "par_ok";
  fs::remove_all(dir);
  const Result r = run_cli("reproduce parallel --rate-hz 2000 --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(dir + "/iterations.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "iteration,joint,max_abs_e_rad,max_abs_edot_rad_s,rms_e_rad");

  aslpd::tools::FiveBarStudy study;
  aslpd::tools::FiveBarStudyConfig cfg{};
  cfg.rate_hz = 2000.0;
  ASSERT_EQ(study.configure(cfg), "");
  for (int j = 0; j < cfg.iterations; ++j) {
    const auto rep = study.run_iteration(j);
    for (int i = 0; i < 2; ++i) {
      std::string line;
      ASSERT_TRUE(std::getline(in, line));
      int it = -1, joint = -1;
      double e = 0, ed = 0, rms = 0;
      ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%lf,%lf,%lf", &it, &joint, &e, &ed, &rms), 5);
      EXPECT_EQ(it, j);
      EXPECT_EQ(joint, i + 1);
      EXPECT_NEAR(e, rep.metrics.max_abs_e_rad[i], 1e-8 * e);
      EXPECT_NEAR(ed, rep.metrics.max_abs_edot_rad_s[i], 1e-8 * ed);
      EXPECT_NEAR(rms, rep.metrics.rms_e_rad(i), 1e-8 * rms);
    }
  }
  std::string extra;
  EXPECT_FALSE(std::getline(in, extra)) << "unexpected row: " << extra;
  for (int it : {2, 5, 8}) {  // Fig. 8: 0.5 s at 2 kHz, header + 1000 rows with torques
    const std::string t = slurp(dir + "/trace_iter" + std::to_string(it) + ".csv");
    EXPECT_EQ(lines(t), 1 + 1000) << it;
    EXPECT_NE(t.find("torque1_Nm,torque2_Nm\n"), std::string::npos) << it;
  }
}

TEST(Report, MissingGnuplotIsAClearOneLineErrorNamingThePackage) {
  const std::string dir = ::testing::TempDir() + "report_nognuplot";
  fs::remove_all(dir);
  const Result r = run_cli("report --gnuplot /nonexistent/gnuplot --out " + dir);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("gnuplot-nox"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/index.html")) << "checked before running the studies";
}

class ReportFolder : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // ctest runs each test of this suite in its own process, in parallel:
    // one folder per process, or they would overwrite each other's report.
    dir_ = ::testing::TempDir() + "report_ok_" + std::to_string(getpid());
    fs::remove_all(dir_);
    const std::string cmd = std::string(ASLPD_CLI) + " report --out " + dir_ + " >/dev/null 2>" +
                            dir_ + ".stderr";
    const int status = std::system(cmd.c_str());
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  static inline std::string dir_;
  static inline int exit_code_ = -1;
};

const char* const kFigures[] = {"fig2_serial_position_errors", "fig3_serial_velocity_errors",
                                "fig4_serial_disturbance",     "fig6_fivebar_position_errors",
                                "fig7_fivebar_velocity_errors", "fig8_fivebar_torques",
                                "max_errors_log", "robust_learning_log"};

std::uint32_t be32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

TEST_F(ReportFolder, RunsAndWritesEveryFigureAsARealPngOfNonTrivialSize) {
  ASSERT_EQ(exit_code_, 0) << slurp(dir_ + ".stderr")
                           << " (needs gnuplot: Debian package gnuplot-nox, tools/install-deps.sh)";
  for (const char* f : kFigures) {
    const std::string png = slurp(dir_ + "/" + f + ".png");
    ASSERT_GE(png.size(), 20000U) << f << ": " << png.size() << " bytes";
    // PNG signature, then the IHDR chunk with width and height.
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << f;
    EXPECT_EQ(png.substr(12, 4), "IHDR") << f;
    EXPECT_GE(be32(png, 16), 800U) << f << " width";
    EXPECT_GE(be32(png, 20), 600U) << f << " height";
    EXPECT_NE(png.find("IEND"), std::string::npos) << f << ": truncated";
  }
}

TEST_F(ReportFolder, IndexShowsEveryFigure) {
  ASSERT_EQ(exit_code_, 0);
  const std::string html = slurp(dir_ + "/index.html");
  for (const char* f : kFigures) {
    EXPECT_NE(html.find(std::string("<img src=\"") + f + ".png\""), std::string::npos) << f;
  }
}

// Cells of the first <table data-csv="..."> for that CSV, rows joined by ','.
std::vector<std::string> table_rows(const std::string& html, const std::string& csv) {
  std::vector<std::string> rows;
  const std::size_t start = html.find("<table data-csv=\"" + csv + "\">");
  if (start == std::string::npos) return rows;
  const std::string table = html.substr(start, html.find("</table>", start) - start);
  const std::regex row_re("<tr>(.*?)</tr>");
  const std::regex cell_re("<t[dh]>([^<]*)</t[dh]>");
  for (auto r = std::sregex_iterator(table.begin(), table.end(), row_re);
       r != std::sregex_iterator(); ++r) {
    const std::string row_html = (*r)[1];
    std::string row;
    for (auto c = std::sregex_iterator(row_html.begin(), row_html.end(), cell_re);
         c != std::sregex_iterator(); ++c) {
      if (!row.empty()) row += ',';
      row += (*c)[1].str();
    }
    rows.push_back(row);
  }
  return rows;
}

TEST_F(ReportFolder, TablesInTheIndexEqualTheCsvsCellForCell) {
  ASSERT_EQ(exit_code_, 0);
  const std::string html = slurp(dir_ + "/index.html");
  for (const char* csv : {"serial/iterations.csv", "parallel/iterations.csv"}) {
    std::vector<std::string> csv_rows;
    std::ifstream in(dir_ + "/" + csv);
    for (std::string line; std::getline(in, line);) csv_rows.push_back(line);
    ASSERT_EQ(csv_rows.size(), 1U + 9U * 2U) << csv;  // header + 9 iterations x 2 joints
    EXPECT_EQ(table_rows(html, csv), csv_rows) << csv;
  }
}

}  // namespace
