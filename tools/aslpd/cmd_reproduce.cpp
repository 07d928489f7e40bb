// `aslpd reproduce serial`: the paper's Table 1 (Section 4.1) over the
// in-process plant, printed next to the paper's values.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "aslpd/profile/profile.hpp"
#include "cli_validators.hpp"
#include "commands.hpp"
#include "json_lines.hpp"
#include "aslpd/hal/posix_clock.hpp"
#include "paper_values.hpp"
#include "production_loop.hpp"
#include "serial_study.hpp"

namespace aslpd::cli {

namespace {

using aslpd::IterationReport;
using aslpd::tools::SerialStudy;
using aslpd::tools::SerialStudyConfig;

double cell(const IterationReport& r, int row) {
  switch (row) {
    case 0: return r.metrics.max_abs_e_rad[0];
    case 1: return r.metrics.max_abs_e_rad[1];
    case 2: return r.metrics.max_abs_edot_rad_s[0];
    default: return r.metrics.max_abs_edot_rad_s[1];
  }
}

void print_table1(const std::vector<IterationReport>& reports) {
  std::printf("\nTable 1 (paper) vs ours; deviation = ours / paper - 1\n");
  std::printf("%-16s", "");
  for (int it : aslpd::paper::kTable1Iterations) std::printf("| iter %-26d", it);
  std::printf("\n%-16s", "");
  for (int c = 0; c < 5; ++c) std::printf("| %-9s %-9s %-10s", "paper", "ours", "dev");
  std::printf("\n");
  double worst = 0.0;
  for (int row = 0; row < 4; ++row) {
    std::printf("%-16s", aslpd::paper::kTable1Rows[row]);
    for (int c = 0; c < 5; ++c) {
      const int it = aslpd::paper::kTable1Iterations[c];
      const double paper = aslpd::paper::kTable1[row][c];
      if (it >= static_cast<int>(reports.size())) {
        std::printf("| %-9.4g %-9s %-10s", paper, "-", "-");
        continue;
      }
      const double ours = cell(reports[static_cast<std::size_t>(it)], row);
      const double dev = ours / paper - 1.0;
      worst = std::fmax(worst, std::fabs(dev));
      std::printf("| %-9.4g %-9.4g %+-9.1f%%", paper, ours, 100.0 * dev);
    }
    std::printf("\n");
  }
  std::printf("worst |deviation| over the cells run: %.1f %%\n", 100.0 * worst);
}

bool write_torque_csv(const std::filesystem::path& path,
                      const std::vector<IterationReport>& reports) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "iteration,joint,beta,max_abs_torque_Nm,rms_dtorque_Nm,rolled_back\n");
  for (const IterationReport& r : reports) {
    for (int i = 0; i < r.metrics.joints; ++i) {
      std::fprintf(f, "%d,%d,%.9g,%.9g,%.9g,%d\n", r.iteration, i + 1, r.beta,
                   r.metrics.max_abs_torque_Nm[i], r.metrics.rms_dtorque_Nm(i),
                   r.learning.rolled_back ? 1 : 0);
    }
  }
  return std::fclose(f) == 0;
}

// The header of the serial study's learned profile (docs/config.md, format version 1).
aslpd::profile::ProfileHeader serial_profile_header(SerialStudy& study, const SerialStudyConfig& cfg) {
  aslpd::profile::ProfileHeader h{};
  const auto ticks = study.controller().store().previous_profile().size() / 2;
  h.joints = 2;
  h.samples = ticks;
  h.rate_hz = cfg.rate_hz;
  h.duration_s = static_cast<double>(ticks) / cfg.rate_hz;
  const aslpd::ControllerConfig cc = aslpd::tools::paper_serial_controller(1.0 / cfg.rate_hz, cfg.feedforward);
  for (int i = 0; i < 2; ++i) {
    h.kp0_Nm_per_rad[i] = cc.kp0(i);
    h.kd0_Nm_s_per_rad[i] = cc.kd0(i);
  }
  h.schedule_kind = static_cast<std::uint32_t>(cc.schedule.kind);
  h.schedule_cap = study.beta_cap();
  h.feedback_delay_ticks = study.config().actuation_delay_ticks;
  h.backend_kind = static_cast<std::uint32_t>(cfg.backend);  // same order as config::BackendKind
  return h;
}

// One study into one folder. Returns the exit code. `profile_path` (may be empty): the
// learned profile of every complete iteration is saved there (atomically, PATH.prev keeps
// the one before) before the next iteration starts, so a fault, a kill or a power cut
// leaves the last complete iteration on disk.
// `variant` names the run in JSON lines ("paper-law" or "robust").
// The production loop's options (issue 20): --paced, --max-overruns, and the loop thread's
// real-time set-up (--rt-priority, --rt-cpu, --lock-memory, --dma-latency-us, --strict-rt),
// as `run` takes them from task.pacing, task.max_overruns and `realtime:`.
struct LoopOptions {
  bool paced = false;
  std::int64_t max_overruns = -2;  // -2: not given (0 on real drives, else no limit)
  aslpd::config::RealtimeConfig realtime{};
};

int run_serial_variant(const SerialStudyConfig& cfg_in, const std::string& out_dir,
                       const char* label, JsonLines& json, const char* variant,
                       const std::string& profile_path = {}, const LoopOptions& loop = {}) {
  namespace production = aslpd::production;
  // Real drives: cia402 over a real interface (not the in-memory bus of the tests).
  const bool on_bus = cfg_in.backend == aslpd::tools::Backend::kCia402 && cfg_in.cia402_bus == nullptr;
  const production::InterfaceClass iface =
      on_bus ? production::classify_can_interface(cfg_in.iface) : production::InterfaceClass{};
  const bool real = production::real_drives(
      on_bus ? aslpd::config::BackendKind::kCia402 : aslpd::config::BackendKind::kInProcess, iface);
  SerialStudyConfig cfg = cfg_in;
  aslpd::hal::PosixClock clock;
  cfg.pacing = loop.paced ? aslpd::Pacing::kPaced : aslpd::Pacing::kFreeRunning;
  cfg.clock = &clock;
  cfg.max_overruns = loop.max_overruns >= -1 ? loop.max_overruns : (real ? 0 : -1);
  if (const std::string why =
          production::pacing_refusal(cfg.pacing, real, iface, cfg.iface, "--paced");
      !why.empty()) {
    std::fprintf(stderr, "aslpd: error: %s\n", why.c_str());
    json.cause(why);
    return 2;
  }
  aslpd::ExecutiveConfig timing{};
  timing.pacing = cfg.pacing;
  timing.max_overruns = cfg.max_overruns;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "aslpd: error: cannot create --out %s: %s\n", out_dir.c_str(),
                 ec.message().c_str());
    json.cause("cannot create --out " + out_dir + ": " + ec.message());
    return 1;
  }
  SerialStudy study;
  if (const std::string err = study.configure(cfg); !err.empty()) {
    std::fprintf(stderr, "aslpd: error: %s\n", err.c_str());
    json.cause(err);
    return study.bus_unavailable() ? 4 : 2;
  }
  study.backend().print_notes(stderr);  // cia402: what bring-up noted, each once
  std::printf("\n== %s: serial arm, %s: %.0f Hz, a = %g, delay %d tick(s), "
              "%d iterations (0..%d)\n",
              label,
              cfg.backend == aslpd::tools::Backend::kSimCan
                  ? ("virtual plant over " + cfg.iface).c_str()
              : cfg.backend == aslpd::tools::Backend::kCia402
                  ? ("CiA 402 drives over " + cfg.iface).c_str()
                  : "in-process plant",
              cfg.rate_hz, cfg.disturbance, study.config().actuation_delay_ticks, cfg.iterations,
              cfg.iterations - 1);
  const auto& b = study.gain_bound();
  std::printf("gain bound: beta < %.1f (stability limit %.1f x safety %.2f; max lambda(D^-1 Kd0) "
              "= %.1f 1/s at t = %.3f s)%s\n",
              b.beta_max, b.beta_limit, cfg.bound_safety, b.lambda_max_per_s, b.worst_t_s,
              cfg.robust ? (study.beta_capped() ? "; schedule CAPPED there (warning)"
                                                : "; schedule stays below it")
                         : "; not applied (paper's law)");
  if (cfg.robust && cfg.q_filter) {
    std::printf("Q-filter: zero-phase Butterworth order %d, cut-off %.1f Hz, between iterations\n",
                cfg.learning.q_filter.order, cfg.learning.q_filter.cutoff_hz);
  }
  // The loop thread's real-time set-up, after every allocation (the study's configure).
  aslpd::hal::RtSetup rt;
  if (loop.realtime.given) {
    if (const std::string refused = production::apply_realtime(
            rt, production::rt_request(loop.realtime, real), stdout);
        !refused.empty()) {
      std::fprintf(stderr, "aslpd: error: %s\n", refused.c_str());
      json.cause(refused);
      if (auto* cia = study.cia402_hal(); cia != nullptr) (void)cia->deactivate();
      return production::kExitRealtimeRefused;
    }
  }
  std::printf("%4s %6s %12s %12s %14s %14s %12s %12s %11s %11s %11s", "iter", "beta",
              "max|e1| rad", "max|e2| rad", "max|e1'| rad/s", "max|e2'| rad/s", "rms e1 rad",
              "rms e2 rad", "max|T2| Nm", "rms dT2 Nm", "event");
  production::print_timing_header(timing, stdout);
  std::printf("\n");
  std::vector<IterationReport> reports;
  reports.reserve(static_cast<std::size_t>(cfg.iterations));
  int rc = 0;
  // An uncommitted iteration (overruns > max_overruns) is run again under its number, as in
  // `run`; cfg.iterations iterations run in all.
  for (int run = 0, j = 0; run < cfg.iterations; ++run) {
    const auto t0 = std::chrono::steady_clock::now();
    const IterationReport r = study.run_iteration(j);
    const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - t0;
    if (!aslpd::ok(r.result)) {
      char text[256];
      std::snprintf(text, sizeof text,
                    "%s: iteration %d aborted at tick %lld (joint %d, value %g): %s; safe stop "
                    "requested",
                    label, j, static_cast<long long>(r.fault.tick), r.fault.joint + 1,
                    r.fault.value, aslpd::to_string(r.result));
      std::fprintf(stderr, "aslpd: %s\n", text);
      json.cause(study.cia402_hal() != nullptr ? text + std::string("; ") +
                                                     study.backend().fault_text()
                                               : std::string(text));
      if (study.cia402_hal() != nullptr) {
        std::fprintf(stderr, "aslpd: %s: %s; the feedforward of iteration %d is kept\n", label,
                     study.backend().fault_text().c_str(), j - 1);
      }
      rc = 3;  // fault during a run
      break;
    }
    reports.push_back(r);
    json.iteration(r, wall.count(), variant);
    if (r.return_move.ran) {
      std::printf("     return move: %lld ticks (%.3f s; move %.3f s), start |q-q0| %.3g rad, "
                  "|q'| %.3g rad/s%s\n",
                  static_cast<long long>(r.return_move.ticks),
                  static_cast<double>(r.return_move.ticks) / cfg.rate_hz, r.return_move.move_s,
                  r.return_move.start_error_rad, r.return_move.start_velocity_rad_s,
                  r.return_move.saturated_ticks > 0 ? " (torque saturated)" : "");
    }
    if (!profile_path.empty() && r.committed) {
      aslpd::profile::ProfileHeader h = serial_profile_header(study, cfg);
      h.iteration = j;
      std::vector<unsigned char> scratch;
      std::string err;
      if (!aslpd::profile::save_profile(profile_path, h, study.controller().store().previous_profile(),
                                        scratch, err)) {
        std::fprintf(stderr, "aslpd: error: saving the profile to %s failed: %s\n",
                     profile_path.c_str(), err.c_str());
        rc = 1;
        break;
      }
    }
    const auto& m = r.metrics;
    const char* event = r.learning.rolled_back      ? "rollback"
                        : r.learning.learning_stopped ? "stop"
                                                      : "";
    std::printf("%4d %6.1f %12.5g %12.5g %14.5g %14.5g %12.5g %12.5g %11.4g %11.4g %11s", j,
                r.beta, m.max_abs_e_rad[0], m.max_abs_e_rad[1], m.max_abs_edot_rad_s[0],
                m.max_abs_edot_rad_s[1], m.rms_e_rad(0), m.rms_e_rad(1), m.max_abs_torque_Nm[1],
                m.rms_dtorque_Nm(1), event);
    production::print_timing_row(timing, r, stdout);
    std::printf("\n");
    if (!r.committed) {
      std::printf("     %s\n", production::uncommitted_message(r, cfg.max_overruns).c_str());
    } else {
      ++j;
    }
  }
  production::print_timing_summary(timing, reports, stdout);
  {
    // Table 1's columns are iterations learned from: the committed ones.
    std::vector<IterationReport> learned;
    for (const IterationReport& r : reports) {
      if (r.committed) learned.push_back(r);
    }
    print_table1(learned);
  }
  study.backend().print_counters(stdout, cfg.rate_hz);
  if (auto* cia = study.cia402_hal(); cia != nullptr && !aslpd::ok(cia->deactivate())) {
    std::fprintf(stderr, "aslpd: warning: orderly shutdown of the drives not confirmed\n");
  }
  const std::filesystem::path dir(out_dir);
  bool io_ok = aslpd::tools::write_iterations_csv((dir / "iterations.csv").string(), reports);
  io_ok = write_torque_csv(dir / "torque.csv", reports) && io_ok;
  for (const auto& t : study.traces()) {
    if (t.rows.empty()) continue;
    io_ok = aslpd::tools::write_trace_csv(
        (dir / ("trace_iter" + std::to_string(t.iteration) + ".csv")).string(), t) && io_ok;
  }
  if (!io_ok) {
    std::fprintf(stderr, "aslpd: error: writing results into %s failed\n", out_dir.c_str());
    json.cause("writing results into " + out_dir + " failed");
    return 1;
  }
  std::printf("wrote %s/iterations.csv, torque.csv and per-tick traces\n", out_dir.c_str());
  return rc;
}

// --compare: the paper's law and the robust variant side by side, each in its
// own folder. The exit code is the robust variant's (the paper's law is
// expected to diverge in the hard scenarios; that is the point of comparing).
int run_serial(const SerialStudyConfig& cfg, const std::string& out_dir, bool compare,
               JsonLines& json, const std::string& profile_path, const LoopOptions& loop) {
  if (!compare) {
    return run_serial_variant(cfg, out_dir, cfg.robust ? "robust" : "paper's law", json,
                              cfg.robust ? "robust" : "paper-law", profile_path, loop);
  }
  SerialStudyConfig paper = cfg;
  paper.robust = false;
  SerialStudyConfig robust = cfg;
  robust.robust = true;
  const int rc_paper =
      run_serial_variant(paper, out_dir + "/paper-law", "paper's law", json, "paper-law", {}, loop);
  if (rc_paper == 1 || rc_paper == 2 || rc_paper == aslpd::production::kExitRealtimeRefused)
    return rc_paper;
  json.clear_cause();  // the exit code is the robust variant's, and so is the cause
  return run_serial_variant(robust, out_dir + "/robust", "robust", json, "robust", {}, loop);
}

}  // namespace

void register_reproduce(CLI::App& app, Action& action) {
  CLI::App* reproduce = app.add_subcommand("reproduce", "reproduce the paper's studies");
  reproduce->require_subcommand(1);
  CLI::App* serial = reproduce->add_subcommand("serial", "serial arm, Table 1 (Section 4.1)");
  auto cfg = std::make_shared<SerialStudyConfig>();
  cfg->cia402 = aslpd::tools::paper_cia402_config();
  auto cia_res = std::make_shared<bool>(false);
  auto out_dir = std::make_shared<std::string>("out/serial");
  serial->add_option("--iterations", cfg->iterations, "iterations to run, numbered 0..N-1")
      ->check(CLI::Range(1, 100000));
  serial->add_option("--rate-hz", cfg->rate_hz, "tick rate, Hz")
      ->check(kFinitePositive)
      ->check(CLI::Range(1.0, 100000.0));
  serial->add_option("--disturbance", cfg->disturbance, "disturbance scale a (Fig. 4)")
      ->check(kFinite);
  serial->add_option("--substeps", cfg->substeps, "RK4 sub-steps per tick")
      ->check(CLI::Range(1, 64));
  serial->add_option("--out", *out_dir, "output directory");
  serial->add_option("--backend", cfg->backend, "in-process or sim-can (virtual plant over CAN)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, aslpd::tools::Backend>{
              {"in-process", aslpd::tools::Backend::kInProcess},
              {"sim-can", aslpd::tools::Backend::kSimCan},
              {"cia402", aslpd::tools::Backend::kCia402}},
          CLI::ignore_case));
  serial->add_option("--iface", cfg->iface, "CAN interface of the virtual plant (sim-can)");
  serial->add_option("--reply-timeout-s", cfg->reply_timeout_s,
                     "sim-can: the plant must answer each tick within this")
      ->check(CLI::Range(0.001, 60.0));
  serial->add_option("--delay-ticks", cfg->actuation_delay_ticks,
                     "actuation delay, ticks (1: synchronous CANopen)")
      ->check(CLI::Range(0, aslpd::hal::InProcessHal::kMaxDelayTicks));
  serial->add_option("--noise-q-rad", cfg->sensor.sigma_q_rad, "position noise sigma, rad")
      ->check(kFinite)->check(CLI::Range(0.0, 1.0));
  serial->add_option("--noise-qdot-rad-s", cfg->sensor.sigma_qdot_rad_s,
                     "velocity noise sigma, rad/s")
      ->check(kFinite)->check(CLI::Range(0.0, 100.0));
  serial->add_option("--encoder-counts", cfg->sensor.encoder_counts_per_rev,
                     "encoder counts per revolution (0: none)")
      ->check(kFinite)->check(CLI::Range(0.0, 1e9));
  serial->add_option("--torque-lsb-Nm", cfg->sensor.torque_lsb_Nm, "torque quantum, N m (0: none)")
      ->check(kFinite)->check(CLI::Range(0.0, 100.0));
  serial->add_option("--velocity-lsb-rad-s", cfg->sensor.velocity_lsb_rad_s,
                     "velocity quantum, rad/s (0: none)")
      ->check(kFinite)->check(CLI::Range(0.0, 100.0));
  serial->add_flag("--cia402-resolution", *cia_res,
                   "in-process: the delay and resolutions of the cia402 drives (1 tick; 0.2 N m, "
                   "2^20 increments, increments/s)");
  serial->add_option("--seed", cfg->sensor.seed, "noise seed");
  serial->add_flag("--robust", cfg->robust,
                   "cap beta at the computed gain bound and Q-filter the learned profile");
  serial->add_option("--q-filter-hz", cfg->learning.q_filter.cutoff_hz, "Q-filter cut-off, Hz")
      ->check(kFinitePositive);
  serial->add_option("--q-filter-order", cfg->learning.q_filter.order,
                     "Q-filter Butterworth order (2, 4, 6, 8)")
      ->check(CLI::IsMember({2, 4, 6, 8}));
  serial->add_option("--bound-safety", cfg->bound_safety,
                     "fraction of the stability limit beta may reach")
      ->check(CLI::Range(0.01, 1.0));
  serial->add_option("--beta-cap", cfg->beta_cap, "explicit cap on beta (either mode)")
      ->check(CLI::Range(1.0, 1e6));
  // A real arm between iterations (issue 5): run-up/run-out and the return move.
  serial->add_option("--run-up", cfg->run_up_s,
                     "seconds of run-up from rest into the sinusoid (0: none)")
      ->check(CLI::Range(0.0, 60.0));
  serial->add_option("--run-out", cfg->run_out_s,
                     "seconds of run-out from the sinusoid to rest (0: none)")
      ->check(CLI::Range(0.0, 60.0));
  serial->add_flag("--return-move", cfg->return_move,
                   "no plant reset: drive the arm back to the start and settle before every "
                   "iteration (needs --run-up)");
  auto no_gravity = std::make_shared<bool>(false);
  serial->add_flag("--return-no-gravity", *no_gravity,
                   "return move with the learned holding torque instead of the gravity model");
  serial->add_option("--return-tolerance-rad", cfg->return_position_tolerance_rad,
                     "return move: settled within this of the start, rad")
      ->check(kFinitePositive);
  serial->add_option("--return-velocity-tolerance", cfg->return_velocity_tolerance_rad_s,
                     "return move: settled below this speed, rad/s")
      ->check(kFinitePositive);
  serial->add_option("--return-max-velocity", cfg->return_max_velocity_rad_s,
                     "return move: velocity bound of its reference, rad/s")
      ->check(kFinitePositive);
  serial->add_option("--return-timeout-s", cfg->return_timeout_s,
                     "return move: fault if not settled within this, s")
      ->check(kFinitePositive);
  auto no_filter = std::make_shared<bool>(false);
  serial->add_flag("--no-q-filter", *no_filter, "robust variant without the Q-filter (cap only)");
  auto profile_path = std::make_shared<std::string>();
  serial->add_option("--profile", *profile_path,
                     "save the learned profile of every complete iteration to this file (not with "
                     "--compare)");
  auto compare = std::make_shared<bool>(false);
  serial->add_flag("--compare", *compare,
                   "run the paper's law and the robust variant into OUT/paper-law and OUT/robust");
  auto loop = std::make_shared<LoopOptions>();
  serial->add_flag("--paced", loop->paced,
                   "pace the loop on absolute deadlines (CLOCK_MONOTONIC) at --rate-hz; the only "
                   "mode on real drives (cia402 on an interface that is not vcan*)");
  serial->add_option("--max-overruns", loop->max_overruns,
                     "paced: an iteration with more overruns is not committed (-1: no limit; "
                     "default 0 on real drives, else -1)")
      ->check(CLI::Range(std::int64_t{-1}, std::int64_t{1'000'000'000}));
  serial->add_option("--rt-priority", loop->realtime.priority,
                     "SCHED_FIFO priority of the loop thread (1..99; 0: none)")
      ->check(CLI::Range(0, 99));
  serial->add_option("--rt-cpu", loop->realtime.cpu, "pin the loop thread to this CPU (-1: none)")
      ->check(CLI::Range(-1, 63));
  serial->add_flag("--lock-memory", loop->realtime.lock_memory,
                   "mlockall(MCL_CURRENT | MCL_FUTURE) before the first tick");
  serial->add_option("--dma-latency-us", loop->realtime.dma_latency_us,
                     "hold /dev/cpu_dma_latency at this (us; -1: leave it)")
      ->check(CLI::Range(-1, 1'000'000));
  serial->add_flag("--strict-rt", loop->realtime.strict,
                   "on real drives: a real-time step denied refuses the run (exit 6)");
  auto json = std::make_shared<bool>(false);
  serial->add_flag("--json", *json,
                   "JSON lines on stdout: one object per iteration (with its variant) and a "
                   "final summary (docs/config.md); tables off");
  serial->callback([&action, cfg, out_dir, compare, no_filter, cia_res, profile_path, json,
                    no_gravity, loop] {
    const aslpd::config::RealtimeConfig& r = loop->realtime;
    loop->realtime.given = r.priority != 0 || r.cpu >= 0 || r.lock_memory ||
                           r.dma_latency_us >= 0 || r.strict;
    cfg->q_filter = !*no_filter;
    cfg->return_gravity = !*no_gravity;
    if (*cia_res) {
      cfg->actuation_delay_ticks = 1;
      cfg->sensor = aslpd::tools::cia402_equivalent_sensor(cfg->cia402);
    }
    action = [cfg, out_dir, compare, profile_path, json, loop] {
      if (loop->max_overruns >= -1 && !loop->paced) {
        std::fprintf(stderr, "aslpd: error: --max-overruns applies to --paced only\n");
        return 2;
      }
      if (*compare && !profile_path->empty()) {
        std::fprintf(stderr, "aslpd: error: --profile takes one variant, not --compare\n");
        return 2;
      }
      return run_with_json(*json, [&](JsonLines& j) {
        return run_serial(*cfg, *out_dir, *compare, j, *profile_path, *loop);
      });
    };
  });
  register_reproduce_parallel(*reproduce, action);
}

}  // namespace aslpd::cli
