// `aslpd reproduce parallel`: the paper's five-bar study (Section 4.2, Figs.
// 6-8) over the in-process plant, printed next to the paper's values.
// The alternatives of docs/fivebar.md (via B, gravity, working mode) are
// options, so the comparison there can be rerun by anyone.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "cli_validators.hpp"
#include "commands.hpp"
#include "fivebar_study.hpp"
#include "json_lines.hpp"
#include "paper_values.hpp"

namespace aslpd::cli {

namespace {

using aslpd::IterationReport;
using aslpd::tools::FiveBarStudy;
using aslpd::tools::FiveBarStudyConfig;

struct ParallelOptions {
  FiveBarStudyConfig cfg{};
  std::string out_dir = "out/parallel";
  std::string mode = "out";  // working mode, see kModes
  bool json = false;         // --json: JSON lines on stdout (json_lines.hpp)
};

// Working modes by name: (elbow1, elbow2) of docs/fivebar.md.
const std::map<std::string, std::pair<int, int>> kModes = {
    {"out", {+1, -1}}, {"down", {-1, -1}}, {"back", {+1, +1}}, {"crossed", {-1, +1}}};

double paper_or_nan(int iteration, int row) {
  for (int c = 0; c < 3; ++c) {
    if (aslpd::paper::kFiveBarIterations[c] == iteration) return aslpd::paper::kFiveBar[row][c];
  }
  return std::nan("");
}

double cell(const IterationReport& r, int row) {
  switch (row) {
    case 0: return r.metrics.max_abs_e_rad[0];
    case 1: return r.metrics.max_abs_e_rad[1];
    case 2: return r.metrics.max_abs_edot_rad_s[0];
    default: return r.metrics.max_abs_edot_rad_s[1];
  }
}

// Per iteration: ours, and the paper's figure where Section 4.2 states one.
void print_table(const std::vector<IterationReport>& reports) {
  std::printf("%4s %6s", "iter", "beta");
  for (int row = 0; row < 4; ++row) {
    std::printf(" | %-15s %9s %8s", aslpd::paper::kFiveBarRows[row], "paper", "dev");
  }
  std::printf("\n");
  for (const IterationReport& r : reports) {
    std::printf("%4d %6.1f", r.iteration, r.beta);
    for (int row = 0; row < 4; ++row) {
      const double ours = cell(r, row);
      const double paper = paper_or_nan(r.iteration, row);
      if (std::isnan(paper)) {
        std::printf(" | %-15.5g %9s %8s", ours, "-", "");
      } else {
        std::printf(" | %-15.5g %9.4g %+7.0f%%", ours, paper, 100.0 * (ours / paper - 1.0));
      }
    }
    std::printf("\n");
  }
  std::printf("dev = ours / paper - 1 (paper: Section 4.2 text, iterations 0, 4, 8)\n");
}

void print_torque_similarity(const FiveBarStudy& study) {
  const auto* t8 = study.trace(8);
  if (t8 == nullptr) return;
  std::printf("torque profiles vs iteration 8 (Fig. 8, RMS over the task):\n");
  for (int j = 2; j < 8; ++j) {
    const auto* t = study.trace(j);
    if (t == nullptr) continue;
    std::printf("  iter %d: %.4f / %.4f N m (torque RMS %.3f / %.3f N m)\n", j,
                aslpd::tools::torque_rms_difference_Nm(*t, *t8, 0),
                aslpd::tools::torque_rms_difference_Nm(*t, *t8, 1),
                aslpd::tools::torque_rms_Nm(*t8, 0), aslpd::tools::torque_rms_Nm(*t8, 1));
  }
}

int run_parallel(const ParallelOptions& opt, JsonLines& json) {
  FiveBarStudyConfig cfg = opt.cfg;
  cfg.elbow1 = kModes.at(opt.mode).first;
  cfg.elbow2 = kModes.at(opt.mode).second;
  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "aslpd: error: cannot create --out %s: %s\n", opt.out_dir.c_str(),
                 ec.message().c_str());
    json.cause("cannot create --out " + opt.out_dir + ": " + ec.message());
    return 1;
  }
  FiveBarStudy study;
  if (const std::string err = study.configure(cfg); !err.empty()) {
    std::fprintf(stderr, "aslpd: error: %s\n", err.c_str());
    json.cause(err);
    return 2;
  }
  const auto w = study.worst_conditioning();
  std::printf(
      "five-bar, in-process plant: %.0f Hz, via B: %s, gravity: %s, working mode: %s, "
      "%d iterations (0..%d)\nworst condition numbers along the reference: chain 1 %.2f, "
      "chain 2 %.2f, parallel %.2f (bound %.3g)\n",
      cfg.rate_hz, cfg.via == aslpd::sim::ViaMode::pass_through ? "pass through"
      : cfg.via == aslpd::sim::ViaMode::stop_at_b  ? "stop"
                                                    : "pass at mean velocity",
      cfg.gravity == aslpd::sim::FiveBarGravity::in_plane ? "in plane" : "normal to plane",
      opt.mode.c_str(), cfg.iterations, cfg.iterations - 1, w.serial1, w.serial2, w.parallel,
      cfg.singularity_bound);
  const auto& rd = cfg.reading;
  std::printf("path: %s; Table 2 read with I about the %s, r from the %s, links %s, %s\n",
              cfg.profile == aslpd::sim::PathProfile::septic ? "septic" : "quintic",
              rd.inertia == aslpd::sim::InertiaReference::centre_of_mass ? "centre of mass"
                                                                          : "joint axis",
              rd.com_origin == aslpd::sim::ComOrigin::chain_base ? "chain's base end"
                                                                  : "loop-order end",
              rd.numbering == aslpd::sim::LinkNumbering::around_loop ? "around the loop"
                                                                      : "1 and 2 actuated",
              rd.base == aslpd::sim::BasePlacement::chain1_at_origin ? "O1 at the origin"
                                                                      : "O2 at the origin");
  std::vector<IterationReport> reports;
  reports.reserve(static_cast<std::size_t>(cfg.iterations));
  int rc = 0;
  for (int j = 0; j < cfg.iterations; ++j) {
    const auto t0 = std::chrono::steady_clock::now();
    const IterationReport r = study.run_iteration(j);
    const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - t0;
    if (!aslpd::ok(r.result)) {
      char text[256];
      std::snprintf(text, sizeof text,
                    "iteration %d aborted at tick %lld (joint %d, value %g): %s; safe stop "
                    "requested",
                    j, static_cast<long long>(r.fault.tick), r.fault.joint + 1, r.fault.value,
                    aslpd::to_string(r.result));
      std::fprintf(stderr, "aslpd: %s\n", text);
      json.cause(text);
      rc = 3;  // fault during a run
      break;
    }
    reports.push_back(r);
    json.iteration(r, wall.count());
  }
  print_table(reports);
  print_torque_similarity(study);
  const std::filesystem::path dir(opt.out_dir);
  bool io_ok = aslpd::tools::write_iterations_csv((dir / "iterations.csv").string(), reports);
  for (const auto& t : study.traces()) {
    if (t.rows.empty()) continue;
    io_ok = aslpd::tools::write_trace_csv(
                (dir / ("trace_iter" + std::to_string(t.iteration) + ".csv")).string(), t) &&
            io_ok;
  }
  if (!io_ok) {
    std::fprintf(stderr, "aslpd: error: writing results into %s failed\n", opt.out_dir.c_str());
    json.cause("writing results into " + opt.out_dir + " failed");
    return 1;
  }
  std::printf("wrote %s/iterations.csv and per-tick traces (torques of Fig. 8 in "
              "trace_iter{2,5,8}.csv)\n",
              opt.out_dir.c_str());
  return rc;
}

}  // namespace

void register_reproduce_parallel(CLI::App& reproduce, Action& action) {
  CLI::App* par = reproduce.add_subcommand("parallel", "five-bar parallel robot, Figs. 6-8 (Section 4.2)");
  auto opt = std::make_shared<ParallelOptions>();
  par->add_option("--iterations", opt->cfg.iterations, "iterations to run, numbered 0..N-1")
      ->check(CLI::Range(1, 100000));
  par->add_option("--rate-hz", opt->cfg.rate_hz, "tick rate, Hz")
      ->check(kFinitePositive)
      ->check(CLI::Range(1.0, 100000.0));
  par->add_option("--substeps", opt->cfg.substeps, "RK4 sub-steps per tick")
      ->check(CLI::Range(1, 64));
  const std::map<std::string, aslpd::sim::ViaMode> vias = {
      {"pass", aslpd::sim::ViaMode::pass_through},
      {"stop", aslpd::sim::ViaMode::stop_at_b},
      {"mean", aslpd::sim::ViaMode::pass_at_mean_velocity}};
  par->add_option("--via", opt->cfg.via, "at B: pass (the single A->C motion), stop (at rest) or mean (passed at (C - A)/tf, quintic only)")
      ->transform(CLI::CheckedTransformer(vias, CLI::ignore_case));
  const std::map<std::string, aslpd::sim::FiveBarGravity> gravities = {
      {"in-plane", aslpd::sim::FiveBarGravity::in_plane},
      {"normal", aslpd::sim::FiveBarGravity::normal_to_plane}};
  par->add_option("--gravity", opt->cfg.gravity, "in-plane (vertical robot) or normal (horizontal)")
      ->transform(CLI::CheckedTransformer(gravities, CLI::ignore_case));
  const std::map<std::string, aslpd::sim::PathProfile> profiles = {
      {"septic", aslpd::sim::PathProfile::septic}, {"quintic", aslpd::sim::PathProfile::quintic}};
  par->add_option("--profile", opt->cfg.profile,
                  "rest-to-rest polynomial: septic (rest to 3rd order) or quintic (p, v, a)")
      ->transform(CLI::CheckedTransformer(profiles, CLI::ignore_case));
  const std::map<std::string, aslpd::sim::InertiaReference> inertias = {
      {"com", aslpd::sim::InertiaReference::centre_of_mass},
      {"joint", aslpd::sim::InertiaReference::joint_axis}};
  par->add_option("--inertia", opt->cfg.reading.inertia,
                  "Table 2 I_i about the centre of mass (com) or the joint axis (joint)")
      ->transform(CLI::CheckedTransformer(inertias, CLI::ignore_case));
  const std::map<std::string, aslpd::sim::ComOrigin> origins = {
      {"chain", aslpd::sim::ComOrigin::chain_base}, {"loop", aslpd::sim::ComOrigin::loop_order}};
  par->add_option("--com-from", opt->cfg.reading.com_origin,
                  "Table 2 r_i from the joint nearer the chain's base (chain) or in loop order (loop)")
      ->transform(CLI::CheckedTransformer(origins, CLI::ignore_case));
  const std::map<std::string, aslpd::sim::LinkNumbering> numberings = {
      {"loop", aslpd::sim::LinkNumbering::around_loop},
      {"cranks12", aslpd::sim::LinkNumbering::cranks_1_2}};
  par->add_option("--numbering", opt->cfg.reading.numbering,
                  "links numbered around the loop (1, 4 actuated) or cranks12 (1, 2 actuated)")
      ->transform(CLI::CheckedTransformer(numberings, CLI::ignore_case));
  const std::map<std::string, aslpd::sim::BasePlacement> bases = {
      {"chain1", aslpd::sim::BasePlacement::chain1_at_origin},
      {"chain2", aslpd::sim::BasePlacement::chain2_at_origin}};
  par->add_option("--base", opt->cfg.reading.base,
                  "which chain's base joint is at the origin (the other at (l5, 0))")
      ->transform(CLI::CheckedTransformer(bases, CLI::ignore_case));
  par->add_option("--mode", opt->mode, "working mode: out (elbows out), down, back, crossed")
      ->check(CLI::IsMember(kModes));
  par->add_option("--singularity-bound", opt->cfg.singularity_bound,
                  "largest condition number the reference may reach")
      ->check(kFinitePositive)
      ->check(CLI::Range(1.0001, 1e12));
  par->add_option("--out", opt->out_dir, "output directory");
  par->add_flag("--json", opt->json,
                "JSON lines on stdout: one object per iteration and a final summary "
                "(docs/config.md); tables off");
  par->callback([&action, opt] {
    action = [opt] { return run_with_json(opt->json, [&](JsonLines& j) { return run_parallel(*opt, j); }); };
  });
}

}  // namespace aslpd::cli
