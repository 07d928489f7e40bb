// `aslpd report`: runs both studies and writes one folder a person can open:
// the paper's Figs. 2, 3, 4 (serial arm), 6, 7, 8 (five-bar), a log-axis plot
// of the max errors per iteration for both robots, and index.html with the
// tables next to the images. Figures are rendered by gnuplot (Debian package
// gnuplot-nox), driven from here: we write the data and one .gp script per
// figure, then run gnuplot on each. No drawing code of our own.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "fivebar_study.hpp"
#include "paper_values.hpp"
#include "serial_study.hpp"

namespace aslpd::cli {

namespace {

namespace fs = std::filesystem;
using aslpd::IterationReport;

struct ReportOptions {
  std::string out_dir = "out/report";
  std::string gnuplot = "gnuplot";
};

// Single-quoted for /bin/sh: the only character to escape is the quote itself.
std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

bool gnuplot_available(const std::string& exe) {
  return std::system((sh_quote(exe) + " --version >/dev/null 2>&1").c_str()) == 0;
}

struct StudyRuns {
  std::vector<IterationReport> serial;
  std::vector<std::vector<IterationReport>> fig4;  // per disturbance level
  std::vector<IterationReport> fivebar;
  // Beyond iteration 8 at 1 kHz with a one-tick delay: the paper's law and the
  // robust variant (issue 6, docs/robust-learning.md).
  std::vector<IterationReport> delayed_paper_law;
  std::vector<IterationReport> delayed_robust;
};

constexpr int kDelayedIterations = 30;

constexpr double kFig4Levels[5] = {0.0, 1.0, 10.0, 50.0, 100.0};

template <typename Study>
bool run_all(Study& s, int iterations, std::vector<IterationReport>& out, const char* what) {
  for (int j = 0; j < iterations; ++j) {
    const IterationReport r = s.run_iteration(j);
    if (!aslpd::ok(r.result)) {
      std::fprintf(stderr, "aslpd: %s iteration %d aborted at tick %lld: %s; safe stop requested\n",
                   what, j, static_cast<long long>(r.fault.tick), aslpd::to_string(r.result));
      return false;
    }
    out.push_back(r);
  }
  return true;
}

// One row per iteration: iteration e1 e2 edot1 edot2 (gnuplot-friendly).
bool write_max_dat(const fs::path& path, const std::vector<IterationReport>& reps) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "# iteration max_e1_rad max_e2_rad max_edot1_rad_s max_edot2_rad_s\n");
  for (const auto& r : reps) {
    std::fprintf(f, "%d %.9g %.9g %.9g %.9g\n", r.iteration, r.metrics.max_abs_e_rad[0],
                 r.metrics.max_abs_e_rad[1], r.metrics.max_abs_edot_rad_s[0],
                 r.metrics.max_abs_edot_rad_s[1]);
  }
  return std::fclose(f) == 0;
}

template <std::size_t N>
bool write_paper_dat(const fs::path& path, const int (&its)[N], const double (&v)[4][N]) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "# paper: iteration max_e1_rad max_e2_rad max_edot1_rad_s max_edot2_rad_s\n");
  for (std::size_t c = 0; c < N; ++c) {
    std::fprintf(f, "%d %g %g %g %g\n", its[c], v[0][c], v[1][c], v[2][c], v[3][c]);
  }
  return std::fclose(f) == 0;
}

const char* kGpHeader =
    "set terminal pngcairo size 1100,800 font 'Sans,11' noenhanced\n"
    "set datafile separator ','\nset key top right box opaque\nset grid\n";

// Three stacked panels of two columns of a trace (Figs. 2, 3, 6, 7).
std::string gp_traces(const std::string& png, const std::string& title, const std::string& dir,
                      const int (&its)[3], int col, const std::string& label1,
                      const std::string& label2, const std::string& ylabel) {
  std::string s = kGpHeader;
  s += "set output '" + png + "'\nset multiplot layout 3,1 title '" + title + "'\n";
  s += "set xlabel 't (s)'\nset ylabel '" + ylabel + "'\n";
  for (int it : its) {
    const std::string file = dir + "/trace_iter" + std::to_string(it) + ".csv";
    s += "set title 'iteration " + std::to_string(it) + "'\n";
    s += "plot '" + file + "' skip 1 using 1:" + std::to_string(col) + " with lines lw 2 title '" +
         label1 + "', '' skip 1 using 1:" + std::to_string(col + 1) + " with lines lw 2 title '" +
         label2 + "'\n";
  }
  return s + "unset multiplot\n";
}

std::string gp_fig4() {
  std::string s = kGpHeader;
  s += "set datafile separator whitespace\nset output 'fig4_serial_disturbance.png'\n";
  s += "set multiplot layout 2,2 title 'Fig. 4: serial arm, max error per iteration for "
       "disturbance levels a'\nset logscale y\nset format y '%.0e'\nset xlabel 'iteration'\n";
  // Inside gnuplot's single-quoted strings a quote is written twice.
  const char* names[4] = {"max |e1| (rad)", "max |e2| (rad)", "max |e1''| (rad/s)",
                          "max |e2''| (rad/s)"};
  for (int k = 0; k < 4; ++k) {
    s += std::string("set ylabel '") + names[k] + "'\nset title '" + names[k] + "'\nplot ";
    for (int a = 0; a < 5; ++a) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s'data/fig4_a%g.dat' using 1:%d with linespoints lw 2 title 'a = %g'",
                    a == 0 ? "" : ", ", kFig4Levels[a], k + 2, kFig4Levels[a]);
      s += buf;
    }
    s += "\n";
  }
  return s + "unset multiplot\n";
}

std::string gp_fig8() {
  std::string s = kGpHeader;
  s += "set output 'fig8_fivebar_torques.png'\nset multiplot layout 2,1 title 'Fig. 8: five-bar "
       "actuator torques at iterations 2, 5, 8'\nset xlabel 't (s)'\n";
  for (int i = 0; i < 2; ++i) {
    const std::string col = std::to_string(14 + i);
    s += "set title 'actuator " + std::to_string(i + 1) + "'\nset ylabel 'torque T" +
         std::to_string(i + 1) + " (N m)'\nplot ";
    for (int it : {2, 5, 8}) {
      s += (it == 2 ? "" : ", ") + std::string("'parallel/trace_iter") + std::to_string(it) +
           ".csv' skip 1 using 1:" + col + " with lines lw 2 title 'iteration " +
           std::to_string(it) + "'";
    }
    s += "\n";
  }
  return s + "unset multiplot\n";
}

std::string gp_max_log() {
  std::string s = kGpHeader;
  s += "set datafile separator whitespace\nset output 'max_errors_log.png'\n";
  s += "set multiplot layout 1,2 title 'Max error per iteration (lines: ours, points: paper)'\n";
  s += "set logscale y\nset format y '%.0e'\nset xlabel 'iteration'\n"
       "set ylabel 'max |e| (rad), max |e''| (rad/s)'\n";
  const char* robots[2][3] = {{"serial arm (Section 4.1, a = 1)", "data/serial_max.dat",
                               "data/paper_serial.dat"},
                              {"five-bar (Section 4.2)", "data/fivebar_max.dat",
                               "data/paper_fivebar.dat"}};
  const char* names[4] = {"|e1| rad", "|e2| rad", "|e1''| rad/s", "|e2''| rad/s"};
  for (const auto& r : robots) {
    s += std::string("set title '") + r[0] + "'\nplot ";
    for (int k = 0; k < 4; ++k) {
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "%s'%s' using 1:%d with lines lw 2 lc %d title 'max %s', '%s' using 1:%d with "
                    "points pt 7 ps 1.5 lc %d title 'paper %s'",
                    k == 0 ? "" : ", ", r[1], k + 2, k + 1, names[k], r[2], k + 2, k + 1, names[k]);
      s += buf;
    }
    s += "\n";
  }
  return s + "unset multiplot\n";
}

// Max error and peak torque per iteration, paper's law vs robust, log axis.
std::string gp_robust() {
  std::string s = kGpHeader;
  s += "set datafile separator whitespace\nset output 'robust_learning_log.png'\n";
  s += "set multiplot layout 1,2 title 'Serial arm, 1 kHz, one-tick delay: paper law vs robust "
       "(beta capped at the gain bound, Q-filter)'\n";
  s += "set logscale y\nset format y '%.0e'\nset xlabel 'iteration'\n";
  s += "set title 'max position error'\nset ylabel 'max |e| (rad)'\nplot "
       "'data/delayed_paper_law.dat' using 1:2 with linespoints lw 2 lc 1 title 'paper law |e1|', "
       "'data/delayed_paper_law.dat' using 1:3 with linespoints lw 2 lc 2 title 'paper law |e2|', "
       "'data/delayed_robust.dat' using 1:2 with linespoints lw 2 lc 3 title 'robust |e1|', "
       "'data/delayed_robust.dat' using 1:3 with linespoints lw 2 lc 4 title 'robust |e2|'\n";
  s += "set title 'peak torque, joint 2'\nset ylabel 'max |T2| (N m)'\nplot "
       "'data/delayed_paper_law_torque.dat' using 1:2 with linespoints lw 2 lc 1 title 'paper law', "
       "'data/delayed_robust_torque.dat' using 1:2 with linespoints lw 2 lc 3 title 'robust'\n";
  return s + "unset multiplot\n";
}

bool write_torque_dat(const fs::path& path, const std::vector<IterationReport>& reps) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "# iteration max_abs_torque2_Nm\n");
  for (const auto& r : reps) std::fprintf(f, "%d %.9g\n", r.iteration, r.metrics.max_abs_torque_Nm[1]);
  return std::fclose(f) == 0;
}

// Runs until the end or the first aborted iteration (the paper's law may trip
// a guard when it diverges: that is a result here, not a failure of the report).
void run_until_abort(tools::SerialStudy& s, int iterations, std::vector<IterationReport>& out) {
  for (int j = 0; j < iterations; ++j) {
    const IterationReport r = s.run_iteration(j);
    if (!aslpd::ok(r.result)) return;
    out.push_back(r);
  }
}

bool write_text(const fs::path& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fputs(text.c_str(), f);
  return std::fclose(f) == 0;
}

// The iterations table with the exact cells of iterations.csv (same format).
std::string html_iterations(const std::string& csv, const std::vector<IterationReport>& reps) {
  std::string s = "<table data-csv=\"" + csv +
                  "\">\n<tr><th>iteration</th><th>joint</th><th>max_abs_e_rad</th>"
                  "<th>max_abs_edot_rad_s</th><th>rms_e_rad</th></tr>\n";
  for (const auto& r : reps) {
    for (int i = 0; i < r.metrics.joints; ++i) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "<tr><td>%d</td><td>%d</td><td>%.9g</td><td>%.9g</td><td>%.9g</td></tr>\n",
                    r.iteration, i + 1, r.metrics.max_abs_e_rad[i], r.metrics.max_abs_edot_rad_s[i],
                    r.metrics.rms_e_rad(i));
      s += buf;
    }
  }
  return s + "</table>\n";
}

double cell(const IterationReport& r, int row) {
  return row < 2 ? r.metrics.max_abs_e_rad[row] : r.metrics.max_abs_edot_rad_s[row - 2];
}

// Ours next to the paper's figures (columns = the paper's iterations).
template <std::size_t N>
std::string html_vs_paper(const std::vector<IterationReport>& reps, const int (&its)[N],
                          const double (&paper)[4][N], const char* const (&rows)[4]) {
  std::string s = "<table>\n<tr><th></th>";
  for (int it : its) s += "<th>iter " + std::to_string(it) + " paper</th><th>ours</th>";
  s += "</tr>\n";
  for (int row = 0; row < 4; ++row) {
    s += std::string("<tr><th>") + rows[row] + "</th>";
    for (std::size_t c = 0; c < N; ++c) {
      char buf[160];
      const auto it = static_cast<std::size_t>(its[c]);
      std::snprintf(buf, sizeof buf, "<td>%.4g</td><td>%.4g (%+.0f %%)</td>", paper[row][c],
                    cell(reps.at(it), row), 100.0 * (cell(reps.at(it), row) / paper[row][c] - 1.0));
      s += buf;
    }
    s += "</tr>\n";
  }
  return s + "</table>\n";
}

std::string html_index(const StudyRuns& runs, const tools::FiveBarStudy& fb,
                       const tools::SerialStudyConfig& scfg) {
  std::string s =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>ASL-PD reproduction</title>"
      "<style>body{font-family:sans-serif;max-width:1150px;margin:auto}table{border-collapse:"
      "collapse;margin:8px 0}td,th{border:1px solid #aaa;padding:2px 6px;text-align:right}"
      "img{max-width:100%}</style></head><body>\n<h1>ASL-PD: the paper's studies, reproduced</h1>\n";
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "<p>Generated by <code>aslpd report</code>. Serial arm: %.0f Hz, a = %g. Five-bar: "
                "%.0f Hz, quintic segments at rest at A, B and C, gravity in plane, elbows-out "
                "working mode "
                "(docs/fivebar.md). Data: <code>serial/</code>, <code>parallel/</code>, "
                "<code>data/</code>; gnuplot scripts: <code>*.gp</code>.</p>\n",
                scfg.rate_hz, scfg.disturbance, fb.config().rate_hz);
  s += buf;
  s += "<h2>Both robots: max error per iteration</h2>\n<img src=\"max_errors_log.png\" alt=\"max "
       "errors, log axis\">\n";
  std::snprintf(buf, sizeof buf,
                "<h2>Beyond iteration 8: 1 kHz with a one-tick delay</h2>\n<p>%d iterations of the "
                "paper's law (%zu completed) and of the robust variant (beta capped at the "
                "computed gain bound, zero-phase Q-filter between iterations; %zu completed). "
                "Data: <code>serial/delayed_paper_law.csv</code>, "
                "<code>serial/delayed_robust.csv</code>; see docs/robust-learning.md.</p>\n"
                "<img src=\"robust_learning_log.png\" alt=\"paper law vs robust\">\n",
                kDelayedIterations, runs.delayed_paper_law.size(), runs.delayed_robust.size());
  s += buf;
  s += "<h2>Serial arm (Section 4.1)</h2>\n<h3>Table 1: paper vs ours</h3>\n";
  s += html_vs_paper(runs.serial, paper::kTable1Iterations, paper::kTable1, paper::kTable1Rows);
  s += "<h3>Per iteration (serial/iterations.csv)</h3>\n";
  s += html_iterations("serial/iterations.csv", runs.serial);
  s += "<img src=\"fig2_serial_position_errors.png\" alt=\"Fig. 2\">\n"
       "<img src=\"fig3_serial_velocity_errors.png\" alt=\"Fig. 3\">\n"
       "<img src=\"fig4_serial_disturbance.png\" alt=\"Fig. 4\">\n";
  s += "<h2>Five-bar parallel robot (Section 4.2)</h2>\n<h3>Paper (text of Section 4.2) vs "
       "ours</h3>\n";
  s += html_vs_paper(runs.fivebar, paper::kFiveBarIterations, paper::kFiveBar,
                     paper::kFiveBarRows);
  s += "<h3>Per iteration (parallel/iterations.csv)</h3>\n";
  s += html_iterations("parallel/iterations.csv", runs.fivebar);
  s += "<img src=\"fig6_fivebar_position_errors.png\" alt=\"Fig. 6\">\n"
       "<img src=\"fig7_fivebar_velocity_errors.png\" alt=\"Fig. 7\">\n"
       "<img src=\"fig8_fivebar_torques.png\" alt=\"Fig. 8\">\n";
  s += "<h3>Fig. 8: torque profiles vs iteration 8 (RMS difference over the task)</h3>\n<table>"
       "<tr><th>iteration</th><th>actuator 1 (N m)</th><th>actuator 2 (N m)</th></tr>\n";
  const tools::Trace* t8 = fb.trace(8);
  for (int j = 2; j < 8 && t8 != nullptr; ++j) {
    if (const tools::Trace* t = fb.trace(j); t != nullptr) {
      std::snprintf(buf, sizeof buf, "<tr><td>%d</td><td>%.4f</td><td>%.4f</td></tr>\n", j,
                    tools::torque_rms_difference_Nm(*t, *t8, 0),
                    tools::torque_rms_difference_Nm(*t, *t8, 1));
      s += buf;
    }
  }
  if (t8 != nullptr) {
    std::snprintf(buf, sizeof buf, "<tr><th>RMS of iteration 8</th><td>%.3f</td><td>%.3f</td></tr>\n",
                  tools::torque_rms_Nm(*t8, 0), tools::torque_rms_Nm(*t8, 1));
    s += buf;
  }
  return s + "</table>\n</body></html>\n";
}

int run_report(const ReportOptions& opt) {
  // Check the renderer first: a missing package should not cost a full run.
  if (!gnuplot_available(opt.gnuplot)) {
    std::fprintf(stderr,
                 "aslpd: error: gnuplot ('%s') not found; install the Debian package gnuplot-nox "
                 "(apt-get install gnuplot-nox)\n",
                 opt.gnuplot.c_str());
    return 2;
  }
  const fs::path dir(opt.out_dir);
  std::error_code ec;
  for (const char* sub : {"serial", "parallel", "data"}) fs::create_directories(dir / sub, ec);
  if (ec) {
    std::fprintf(stderr, "aslpd: error: cannot create --out %s: %s\n", opt.out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  fs::remove(dir / "gnuplot.log", ec);  // fresh log per run
  StudyRuns runs;
  bool io_ok = true;
  tools::SerialStudyConfig scfg{};  // a = 1, traces of iterations 0, 6, 8 (Figs. 2, 3)
  tools::SerialStudy serial;
  std::string err = serial.configure(scfg);
  if (err.empty() && !run_all(serial, scfg.iterations, runs.serial, "serial")) return 3;
  for (const auto& t : serial.traces()) {
    io_ok = tools::write_trace_csv((dir / "serial" / ("trace_iter" + std::to_string(t.iteration) +
                                                      ".csv")).string(), t) && io_ok;
  }
  for (double a : kFig4Levels) {
    tools::SerialStudyConfig c = scfg;
    c.disturbance = a;
    c.trace_iterations.clear();
    tools::SerialStudy s;
    runs.fig4.emplace_back();
    if (err.empty()) err = s.configure(c);
    if (err.empty() && !run_all(s, c.iterations, runs.fig4.back(), "serial (Fig. 4)")) return 3;
    char name[64];
    std::snprintf(name, sizeof name, "fig4_a%g", a);
    io_ok = write_max_dat(dir / "data" / (std::string(name) + ".dat"), runs.fig4.back()) && io_ok;
    io_ok = tools::write_iterations_csv((dir / "serial" / (std::string(name) + ".csv")).string(),
                                        runs.fig4.back()) && io_ok;
  }
  for (const bool robust : {false, true}) {
    tools::SerialStudyConfig c = scfg;
    c.rate_hz = 1000.0;
    c.actuation_delay_ticks = 1;
    c.iterations = kDelayedIterations;
    c.robust = robust;
    c.trace_iterations.clear();
    tools::SerialStudy s;
    if (err.empty()) err = s.configure(c);
    auto& reps = robust ? runs.delayed_robust : runs.delayed_paper_law;
    if (err.empty()) run_until_abort(s, c.iterations, reps);
    const std::string name = robust ? "delayed_robust" : "delayed_paper_law";
    io_ok = write_max_dat(dir / "data" / (name + ".dat"), reps) &&
            write_torque_dat(dir / "data" / (name + "_torque.dat"), reps) &&
            tools::write_iterations_csv((dir / "serial" / (name + ".csv")).string(), reps) && io_ok;
  }
  tools::FiveBarStudy fb;
  if (err.empty()) err = fb.configure(tools::FiveBarStudyConfig{});
  if (!err.empty()) {
    std::fprintf(stderr, "aslpd: error: %s\n", err.c_str());
    return 2;
  }
  if (!run_all(fb, fb.config().iterations, runs.fivebar, "five-bar")) return 3;
  for (const auto& t : fb.traces()) {
    io_ok = tools::write_trace_csv((dir / "parallel" / ("trace_iter" + std::to_string(t.iteration) +
                                                        ".csv")).string(), t) && io_ok;
  }
  io_ok = tools::write_iterations_csv((dir / "serial" / "iterations.csv").string(), runs.serial) &&
          tools::write_iterations_csv((dir / "parallel" / "iterations.csv").string(),
                                      runs.fivebar) &&
          write_max_dat(dir / "data" / "serial_max.dat", runs.serial) &&
          write_max_dat(dir / "data" / "fivebar_max.dat", runs.fivebar) &&
          write_paper_dat(dir / "data" / "paper_serial.dat", paper::kTable1Iterations,
                          paper::kTable1) &&
          write_paper_dat(dir / "data" / "paper_fivebar.dat", paper::kFiveBarIterations,
                          paper::kFiveBar) &&
          io_ok;

  const int serial_its[3] = {0, 6, 8};
  const int fivebar_its[3] = {0, 4, 8};
  const std::pair<std::string, std::string> figures[] = {
      {"fig2_serial_position_errors",
       gp_traces("fig2_serial_position_errors.png", "Fig. 2: serial arm, position errors",
                 "serial", serial_its, 10, "e1", "e2", "position error (rad)")},
      {"fig3_serial_velocity_errors",
       gp_traces("fig3_serial_velocity_errors.png", "Fig. 3: serial arm, velocity errors",
                 "serial", serial_its, 12, "de1/dt", "de2/dt", "velocity error (rad/s)")},
      {"fig4_serial_disturbance", gp_fig4()},
      {"fig6_fivebar_position_errors",
       gp_traces("fig6_fivebar_position_errors.png",
                 "Fig. 6: five-bar, actuator position errors", "parallel", fivebar_its, 10,
                 "e1", "e2", "position error (rad)")},
      {"fig7_fivebar_velocity_errors",
       gp_traces("fig7_fivebar_velocity_errors.png",
                 "Fig. 7: five-bar, actuator velocity errors", "parallel", fivebar_its, 12,
                 "de1/dt", "de2/dt", "velocity error (rad/s)")},
      {"fig8_fivebar_torques", gp_fig8()},
      {"max_errors_log", gp_max_log()},
      {"robust_learning_log", gp_robust()},
  };
  for (const auto& [name, script] : figures) {
    io_ok = write_text(dir / (name + ".gp"), script) && io_ok;
  }
  io_ok = write_text(dir / "index.html", html_index(runs, fb, scfg)) && io_ok;
  if (!io_ok) {
    std::fprintf(stderr, "aslpd: error: writing results into %s failed\n", opt.out_dir.c_str());
    return 1;
  }
  for (const auto& [name, script] : figures) {
    const std::string cmd = "cd " + sh_quote(opt.out_dir) + " && " + sh_quote(opt.gnuplot) + " " +
                            sh_quote(name + ".gp") + " 2>>gnuplot.log";
    if (std::system(cmd.c_str()) != 0 || !fs::exists(dir / (name + ".png"))) {
      std::fprintf(stderr, "aslpd: error: gnuplot failed on %s/%s.gp (see %s/gnuplot.log)\n",
                   opt.out_dir.c_str(), name.c_str(), opt.out_dir.c_str());
      return 1;
    }
  }
  std::printf("wrote %s/index.html, 8 figures (PNG), their data and gnuplot scripts\n",
              opt.out_dir.c_str());
  return 0;
}

}  // namespace

void register_report(CLI::App& app, Action& action) {
  CLI::App* report = app.add_subcommand(
      "report", "run both studies and write the paper's figures and tables (needs gnuplot)");
  auto opt = std::make_shared<ReportOptions>();
  report->add_option("--out", opt->out_dir, "output folder (index.html, figures, data)");
  report->add_option("--gnuplot", opt->gnuplot, "gnuplot executable (Debian: gnuplot-nox)");
  report->callback([&action, opt] { action = [opt] { return run_report(*opt); }; });
}

}  // namespace aslpd::cli
