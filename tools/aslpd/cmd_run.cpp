// `aslpd run CONFIG`: the run a configuration file describes. In-process
// backend only in this build (sim-can and cia402: exit 4). Exit codes in
// docs/config.md: 0 ok, 1 I/O, 2 config, 3 fault, 4 backend not built,
// 128 + signal number after SIGINT/SIGTERM (iteration ended by the safe stop,
// last complete profile saved).
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "aslpd/config/config.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/hal/inprocess_hal.hpp"
#include "aslpd/hal/posix_clock.hpp"
#include "aslpd/profile/profile_writer.hpp"
#include "aslpd/sim/serial_arm.hpp"
#include "commands.hpp"
#if __has_include("fivebar_study.hpp") && __has_include("aslpd/sim/fivebar_path.hpp")
#include <cmath>

#include "aslpd/sim/fivebar_path.hpp"
#include "fivebar_study.hpp"  // tools::FiveBarReference, shared with `reproduce parallel`
#define ASLPD_HAVE_FIVEBAR 1
#endif

namespace aslpd::cli {

namespace {

using config::Config;

// Set by the handler, read by the loop once per tick. Async-signal-safe: the
// handler does nothing else.
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_stop_signal(int signo) { g_signal = signo; }

// The backend as the executive sees it: at the first tick after a signal it
// reports "safe-stopped", so the executive takes its fault path, which asks
// the real backend for its safe stop (hold for the simulated plant) and
// aborts the iteration without swapping the feedforward banks.
class SignalStopHal final : public hal::Hal {
 public:
  explicit SignalStopHal(hal::Hal& inner) : inner_(inner) {}
  int joints() const override { return inner_.joints(); }
  Code configure(double period_s) override { return inner_.configure(period_s); }
  Code activate() override { return inner_.activate(); }
  Code prepare_iteration(const JointVector& q0, const JointVector& qd0) override {
    return g_signal != 0 ? Code::kHalSafeStopped : inner_.prepare_iteration(q0, qd0);
  }
  Code read_state(Tick k, hal::JointState& out) override {
    return g_signal != 0 ? Code::kHalSafeStopped : inner_.read_state(k, out);
  }
  Code write_torque(Tick k, const JointVector& t) override { return inner_.write_torque(k, t); }
  Code request_safe_stop(const FaultDetail& why) override { return inner_.request_safe_stop(why); }
  Code deactivate() override { return inner_.deactivate(); }

 private:
  hal::Hal& inner_;
};


// Per-tick trace of selected iterations into buffers reserved at configure.
class TraceRecorder final : public TickObserver {
 public:
  void configure(const std::vector<int>& iterations, int joints, std::size_t ticks) {
    n_ = static_cast<std::size_t>(joints);
    for (int it : iterations) {
      traces_.push_back({it, std::vector<double>((1 + 5 * n_) * ticks)});
      traces_.back().values.clear();  // keeps (and has touched) the capacity
    }
  }
  void begin(int iteration) {
    active_ = nullptr;
    for (auto& t : traces_) {
      if (t.iteration == iteration) active_ = &t;
    }
    if (active_ != nullptr) active_->values.clear();
  }
  void on_tick(const TickRecord& r) override {
    if (active_ == nullptr || active_->values.size() + 1 + 5 * n_ > active_->values.capacity()) return;
    std::vector<double>& v = active_->values;
    v.push_back(r.t_s);
    const int n = static_cast<int>(n_);
    for (int i = 0; i < n; ++i) v.push_back(r.ref->q_rad(i));
    for (int i = 0; i < n; ++i) v.push_back(r.state->q_rad(i));
    for (int i = 0; i < n; ++i) v.push_back(r.out->e_rad(i));
    for (int i = 0; i < n; ++i) v.push_back(r.out->edot_rad_s(i));
    for (int i = 0; i < n; ++i) v.push_back(r.out->torque_Nm(i));
  }
  bool write(const std::filesystem::path& dir) const {
    bool good = true;
    for (const auto& t : traces_) {
      if (t.values.empty()) continue;
      std::FILE* f = std::fopen((dir / ("trace_iter" + std::to_string(t.iteration) + ".csv")).c_str(), "w");
      if (f == nullptr) return false;
      std::fprintf(f, "t_s");
      for (auto [name, unit] : {std::pair{"q_d", "rad"}, {"q", "rad"}, {"e", "rad"},
                                {"edot", "rad_s"}, {"torque", "Nm"}}) {
        for (std::size_t i = 1; i <= n_; ++i) std::fprintf(f, ",%s%zu_%s", name, i, unit);
      }
      const std::size_t w = 1 + 5 * n_;
      for (std::size_t r = 0; r + w <= t.values.size(); r += w) {
        std::fprintf(f, "\n%.6f", t.values[r]);
        for (std::size_t c = 1; c < w; ++c) std::fprintf(f, ",%.9g", t.values[r + c]);
      }
      std::fputc('\n', f);
      good = std::fclose(f) == 0 && good;
    }
    return good;
  }

 private:
  struct Trace {
    int iteration;
    std::vector<double> values;
  };
  std::size_t n_ = 0;
  std::vector<Trace> traces_;
  Trace* active_ = nullptr;
};

// Same format as `reproduce serial` writes: the example test compares them.
bool write_iterations_csv(const std::filesystem::path& path, const std::vector<IterationReport>& reps) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "iteration,joint,max_abs_e_rad,max_abs_edot_rad_s,rms_e_rad\n");
  for (const IterationReport& r : reps) {
    for (int i = 0; i < r.metrics.joints; ++i) {
      std::fprintf(f, "%d,%d,%.9g,%.9g,%.9g\n", r.iteration, i + 1, r.metrics.max_abs_e_rad[i],
                   r.metrics.max_abs_edot_rad_s[i], r.metrics.rms_e_rad(i));
    }
  }
  return std::fclose(f) == 0;
}

profile::ProfileHeader expected_header(const config::LoadResult& res, std::size_t ticks) {
  const Config& c = res.config;
  profile::ProfileHeader h{};
  h.joints = static_cast<std::uint32_t>(c.joint_count());
  h.samples = ticks;
  h.rate_hz = c.task.rate_hz;
  h.duration_s = static_cast<double>(ticks) / c.task.rate_hz;
  for (std::size_t i = 0; i < c.joints.size(); ++i) {
    h.kp0_Nm_per_rad[i] = c.controller.kp0_Nm_per_rad[i];
    h.kd0_Nm_s_per_rad[i] = c.controller.kd0_Nm_s_per_rad[i];
  }
  h.schedule_kind = static_cast<std::uint32_t>(c.controller.schedule.kind);
  h.schedule_a = c.controller.schedule.a;
  h.schedule_b = c.controller.schedule.b;
  h.schedule_r = c.controller.schedule.r;
  h.schedule_cap = c.controller.schedule.cap;
  h.feedback_delay_ticks = c.backend.actuation_delay_ticks;
  h.backend_kind = static_cast<std::uint32_t>(c.backend.kind);
  h.reference_hash = config::reference_hash(c, res.trajectory);
  h.calibration_hash = config::calibration_hash(c);
  return h;
}

struct Options {
  std::string path;
  std::string out_dir;
  bool quiet = false;
};

void print_summary(const std::vector<IterationReport>& reps, double total_s, const Config& c) {
  if (reps.empty()) return;
  const IterationReport& a = reps.front();
  const IterationReport& b = reps.back();
  std::printf("\nsummary: iterations %d..%d in %.2f s (%s, %s, %g Hz)\n", a.iteration, b.iteration,
              total_s, config::to_string(c.backend.kind), config::to_string(c.task.reference),
              c.task.rate_hz);
  std::printf("%5s | %12s %12s %10s | %14s %14s %10s\n", "joint", "max|e| first", "max|e| last",
              "ratio", "max|e'| first", "max|e'| last", "ratio");
  for (int i = 0; i < a.metrics.joints; ++i) {
    const double e0 = a.metrics.max_abs_e_rad[i];
    const double e1 = b.metrics.max_abs_e_rad[i];
    const double v0 = a.metrics.max_abs_edot_rad_s[i];
    const double v1 = b.metrics.max_abs_edot_rad_s[i];
    std::printf("%5d | %12.5g %12.5g %10.3g | %14.5g %14.5g %10.3g\n", i + 1, e0, e1, e1 / e0, v0,
                v1, v1 / v0);
  }
}

}  // namespace

int run_config(const Options& opt) {
  const config::LoadResult res = config::load_config(opt.path);
  int errors = 0;
  for (const config::Diagnostic& d : res.diagnostics) {
    std::fprintf(stderr, "%s\n", d.format().c_str());
    errors += d.warning ? 0 : 1;
  }
  if (res.io_error) return 1;
  if (errors > 0) {
    std::fprintf(stderr, "aslpd: error: %s has %d error%s: nothing was run\n", opt.path.c_str(),
                 errors, errors == 1 ? "" : "s");
    return 2;
  }
  const Config& c = res.config;
  if (c.backend.kind != config::BackendKind::kInProcess) {
    std::fprintf(stderr,
                 "aslpd: error: backend '%s' is not built in this binary yet (only in-process is); "
                 "nothing was run\n",
                 config::to_string(c.backend.kind));
    return 4;
  }

  // Everything is allocated here, before the first tick.
  std::unique_ptr<sim::Plant> plant;
  std::unique_ptr<Reference> reference;
  SinusoidReference sinusoid;
  config::SampledReference sampled;
  const Reference* ref = nullptr;
  switch (c.task.reference) {
    case config::ReferenceKind::kPaperSerial:
      SinusoidReference::make_paper_serial(sinusoid);
      ref = &sinusoid;
      break;
    case config::ReferenceKind::kTrajectoryFile:
      if (sampled.configure(res.trajectory)) ref = &sampled;
      break;
    case config::ReferenceKind::kFiveBarAbc: break;  // below, with its plant
  }
  if (c.backend.plant == config::PlantModel::kSerialArm) {
    sim::SerialArmParams p{};
    p.disturbance_scale = c.backend.disturbance_scale;
    plant = std::make_unique<sim::SerialArmPlant>(p, c.backend.substeps);
  } else {
#ifdef ASLPD_HAVE_FIVEBAR
    // As `reproduce parallel` wires it (tools/aslpd/fivebar_study.cpp): the
    // path is refused near a singularity, and the plant closes its loop in
    // the assembly the reference has at A.
    sim::FiveBarParams fp{};
    sim::SepticPath path;
    if (c.task.reference == config::ReferenceKind::kFiveBarAbc &&
        sim::make_abc_path(sim::AbcTask{}, path)) {
      auto fb = std::make_unique<tools::FiveBarReference>(fp, path);
      sim::FiveBarPose start{};
      Eigen::Vector2d qd0, qdd0;
      if (const auto refusal = fb->trajectory().check_trajectory(20.0); refusal) {
        std::fprintf(stderr, "aslpd: error: %s\n", tools::describe_refusal(*refusal, 20.0).c_str());
        return 2;
      }
      if (fb->trajectory().sample(0.0, start, qd0, qdd0)) {
        fp.assembly = std::sin(start.passive_rad.y() - start.passive_rad.x()) >= 0.0 ? +1 : -1;
        ref = fb.get();
        reference = std::move(fb);
      }
    }
    plant = std::make_unique<sim::FiveBarPlant>(fp, c.backend.substeps);
#endif
  }
  if (plant == nullptr || ref == nullptr) {
    std::fprintf(stderr, "aslpd: error: %s: plant '%s' with reference '%s' is not available in this build\n",
                 opt.path.c_str(), config::to_string(c.backend.plant), config::to_string(c.task.reference));
    return 2;
  }
  hal::InProcessHal inproc(*plant, c.backend.actuation_delay_ticks);
  SignalStopHal hal(inproc);
  hal::PosixClock clock;
  const auto ticks = static_cast<std::size_t>(std::llround(ref->duration_s() * c.task.rate_hz));
  const int n = c.joint_count();
  std::vector<double> storage(FeedforwardStore::required_doubles(ticks, n, 2), 0.0);
  AslPdController controller;
  TickExecutive executive;
  ExecutiveConfig ec{};
  ec.rate_hz = c.task.rate_hz;
  ec.pacing = c.task.pacing;
  Code code = controller.configure(config::to_controller_config(c), storage, ticks, 2);
  if (ok(code)) code = executive.configure(controller, *ref, hal, &clock, ec);
  if (ok(code)) code = hal.activate();
  if (!ok(code)) {
    std::fprintf(stderr, "aslpd: error: %s: refused by the controller: %s\n", opt.path.c_str(), to_string(code));
    return 2;
  }
  const std::filesystem::path out_dir(opt.out_dir.empty() ? c.logging.out_dir : opt.out_dir);
  std::error_code fs_err;
  std::filesystem::create_directories(out_dir, fs_err);
  if (fs_err) {
    std::fprintf(stderr, "aslpd: error: cannot create %s: %s\n", out_dir.c_str(), fs_err.message().c_str());
    return 1;
  }
  TraceRecorder trace;
  trace.configure(c.logging.trace_iterations, n, ticks);

  // Learned profile: load (ramped in) and save after every complete iteration.
  const bool persist = !c.profile.path.empty();
  profile::ProfileHeader header = expected_header(res, ticks);
  profile::ProfileWriter writer;
  int first = 0;
  if (persist && c.profile.load) {
    profile::LoadOutcome lo = profile::load_profile(c.profile.path, header, c.profile.allow_other_backend);
    if (!opt.quiet || lo.kind == profile::LoadOutcome::Kind::kRefused) {
      std::fprintf(stderr, "aslpd: %s\n", lo.message.c_str());
    }
    for (const std::string& w : lo.warnings) std::fprintf(stderr, "aslpd: warning: %s\n", w.c_str());
    if (lo.kind == profile::LoadOutcome::Kind::kRefused) return 2;
    if (lo.kind == profile::LoadOutcome::Kind::kLoaded) {
      if (!ok(controller.mutable_store().load_previous(lo.samples, ticks))) {
        std::fprintf(stderr, "aslpd: error: the loaded profile does not fit the store\n");
        return 2;
      }
      controller.ramp_in_feedforward(static_cast<std::size_t>(std::llround(c.profile.ramp_in_s * c.task.rate_hz)));
      first = static_cast<int>(lo.header.iteration) + 1;
    }
  }
  if (persist) writer.start(c.profile.path, ticks * static_cast<std::size_t>(n));

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  if (!opt.quiet) {
    std::printf("%s: %s %s, %s at %g Hz, iterations %d..%d\n", opt.path.c_str(),
                config::to_string(c.backend.kind), config::to_string(c.backend.plant),
                config::to_string(c.task.reference), c.task.rate_hz, first, first + c.task.iterations - 1);
    std::printf("%4s %6s", "iter", "beta");
    for (int i = 1; i <= n; ++i) std::printf("  max|e%d| rad", i);
    for (int i = 1; i <= n; ++i) std::printf(" max|e%d'| rad/s", i);
    std::printf(" %9s\n", "time ms");
  }
  std::vector<IterationReport> reports;
  reports.reserve(static_cast<std::size_t>(c.task.iterations));
  int rc = 0;
  const std::int64_t run_t0 = clock.now_ns();
  for (int j = first; j < first + c.task.iterations; ++j) {
    trace.begin(j);
    const std::int64_t t0 = clock.now_ns();
    const IterationReport r = executive.run_iteration(j, &trace);
    const double ms = 1e-6 * static_cast<double>(clock.now_ns() - t0);
    if (!ok(r.result)) {
      if (g_signal != 0) {
        std::fprintf(stderr, "aslpd: %s: iteration %d ended at tick %lld by the backend's safe stop\n",
                     g_signal == SIGINT ? "SIGINT" : "SIGTERM", j, static_cast<long long>(r.fault.tick));
        rc = 128 + g_signal;
      } else {
        std::fprintf(stderr, "aslpd: iteration %d aborted at tick %lld (joint %d, value %g): %s; safe stop requested\n",
                     j, static_cast<long long>(r.fault.tick), r.fault.joint + 1, r.fault.value, to_string(r.result));
        rc = 3;
      }
      break;
    }
    reports.push_back(r);
    if (persist) {
      header.iteration = j;
      writer.submit(header, controller.store().previous_profile());  // copy; never waits on disk
    }
    if (!opt.quiet) {
      std::printf("%4d %6.1f", j, r.beta);
      for (int i = 0; i < n; ++i) std::printf(" %12.5g", r.metrics.max_abs_e_rad[i]);
      for (int i = 0; i < n; ++i) std::printf(" %14.5g", r.metrics.max_abs_edot_rad_s[i]);
      std::printf(" %9.1f\n", ms);
      std::fflush(stdout);
    }
  }
  const double total_s = 1e-9 * static_cast<double>(clock.now_ns() - run_t0);
  hal.deactivate();
  if (persist) {
    writer.stop();  // waits for the disk: the loop is over
    profile::WriterStats st = writer.stats();
    // A hand-over skipped because the writer was busy: save the last one now.
    if (!reports.empty() && st.last_saved_iteration != reports.back().iteration) {
      header.iteration = reports.back().iteration;
      std::vector<unsigned char> scratch;
      std::string err;
      if (!profile::save_profile(c.profile.path, header, controller.store().previous_profile(), scratch, err)) {
        std::fprintf(stderr, "aslpd: error: saving the profile failed: %s\n", err.c_str());
        if (rc == 0) rc = 1;
      }
    }
    if (st.failed > 0) {
      std::fprintf(stderr, "aslpd: error: %lld profile saves failed: %s\n", static_cast<long long>(st.failed), st.last_error.c_str());
      if (rc == 0) rc = 1;
    }
    if (!opt.quiet) {
      std::printf("profile: %s, %lld saved, %lld skipped, save max %.1f ms, hand-over max %.1f us\n",
                  c.profile.path.c_str(), static_cast<long long>(st.saved), static_cast<long long>(st.skipped),
                  1e-6 * static_cast<double>(st.max_save_ns), 1e-3 * static_cast<double>(st.max_submit_ns));
    }
  }
  if (!opt.quiet) print_summary(reports, total_s, c);
  if (!write_iterations_csv(out_dir / "iterations.csv", reports) || !trace.write(out_dir)) {
    std::fprintf(stderr, "aslpd: error: writing results into %s failed\n", out_dir.c_str());
    return rc == 0 ? 1 : rc;
  }
  if (!opt.quiet) std::printf("wrote %s/iterations.csv\n", out_dir.c_str());
  return rc;
}

void register_run(CLI::App& app, Action& action) {
  CLI::App* cmd = app.add_subcommand("run", "run the iterations a configuration file describes");
  auto opt = std::make_shared<Options>();
  cmd->add_option("CONFIG", opt->path, "YAML configuration file (see docs/config.md)")->required();
  cmd->add_option("--out", opt->out_dir, "output directory (default: logging.out_dir)");
  cmd->add_flag("-q,--quiet", opt->quiet, "no progress lines or summary; errors only");
  cmd->footer(
      "Examples:\n  aslpd run examples/paper-serial.yaml\n"
      "  aslpd run examples/paper-serial.yaml --out /tmp/run --quiet\n"
      "Ctrl-C ends the iteration through the backend's safe stop, saves the last complete\n"
      "profile and exits with 128 + the signal number (130 for SIGINT, 143 for SIGTERM).");
  cmd->callback([&action, opt] { action = [opt] { return run_config(*opt); }; });
}

}  // namespace aslpd::cli
