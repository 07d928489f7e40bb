// `aslpd run CONFIG`: the run a configuration file describes, on any backend
// (in-process, the virtual plant over CAN, CiA 402 drives; built by BackendHolder as
// `reproduce serial` builds them). Exit codes in docs/config.md: 0 ok, 1 I/O,
// 2 config, 3 fault, 4 bus, drives or virtual plant not available,
// 5 a safe stop on cia402 that not every drive confirmed (before 3 and 128 + n),
// 6 real drives and a real-time step denied under realtime.strict (production_loop.hpp),
// 128 + signal number after SIGINT/SIGTERM (iteration ended by the safe stop,
// last complete profile saved).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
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
#include "aslpd/return_move.hpp"
#include "aslpd/run_up_reference.hpp"
#include "aslpd/sim/serial_arm.hpp"
#include "commands.hpp"
#include "config_backend.hpp"
#include "json_lines.hpp"
#include "production_loop.hpp"
#include "run_support.hpp"
#include "safety_policy.hpp"
#include "serial_arm_gravity.hpp"
#include "serial_study.hpp"  // tools::SerialArmInertia, the nominal model of the gain bound
#if __has_include("fivebar_study.hpp") && __has_include("aslpd/sim/fivebar_path.hpp")
#include <cmath>

#include "aslpd/sim/fivebar_path.hpp"
#include "fivebar_study.hpp"  // tools::FiveBarReference, shared with `reproduce parallel`
#define ASLPD_HAVE_FIVEBAR 1
#endif

namespace aslpd::cli {

namespace {

using config::Config;
using run_support::expected_header;
using run_support::TraceRecorder;
using run_support::write_iterations_csv;

// Set by the handler, read by the loop once per tick. Async-signal-safe: the
// handler does nothing else.
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_stop_signal(int signo) {
  g_signal = signo;
}

// The backend as the executive sees it: at the first tick after a signal it
// reports "safe-stopped", so the executive takes its fault path, which asks
// the real backend for its safe stop (hold for the simulated plant) and
// aborts the iteration without swapping the feedforward banks. A signal can
// land anywhere: before an iteration's first prepare_iteration (between two
// iterations: that one never starts), in the return move (its own prepare,
// then ticks), or in the task; phase() says which, for the message.
class SignalStopHal final : public hal::Hal {
 public:
  enum class Phase { kBeforeStart, kReturnMove, kTask };
  SignalStopHal(hal::Hal& inner, bool return_move) : inner_(inner), return_move_(return_move) {}
  // Called before each run_iteration: no prepare_iteration accepted yet.
  void begin_iteration() { prepared_ = 0; }
  Phase phase() const {
    if (prepared_ == 0) return Phase::kBeforeStart;
    return return_move_ && prepared_ == 1 ? Phase::kReturnMove : Phase::kTask;
  }
  int joints() const override { return inner_.joints(); }
  Code configure(double period_s) override { return inner_.configure(period_s); }
  Code activate() override { return inner_.activate(); }
  Code prepare_iteration(const JointVector& q0, const JointVector& qd0) override {
    if (g_signal != 0) return Code::kHalSafeStopped;
    const Code c = inner_.prepare_iteration(q0, qd0);
    if (ok(c)) ++prepared_;
    return c;
  }
  Code read_state(Tick k, hal::JointState& out) override {
    return g_signal != 0 ? Code::kHalSafeStopped : inner_.read_state(k, out);
  }
  Code write_torque(Tick k, const JointVector& t) override { return inner_.write_torque(k, t); }
  Code request_safe_stop(const FaultDetail& why) override { return inner_.request_safe_stop(why); }
  Code deactivate() override { return inner_.deactivate(); }
  // The backend's hold between iterations and its SYNC grid: the executive's, passed on.
  Code hold() override { return inner_.hold(); }
  std::int64_t next_cycle_ns(std::int64_t now_ns) override { return inner_.next_cycle_ns(now_ns); }

 private:
  hal::Hal& inner_;
  bool return_move_;
  int prepared_ = 0;
};

struct Options {
  std::string path;
  std::string out_dir;
  bool quiet = false;
  bool json = false;
  bool clear_faults = false;  // reset drives found in Fault at bring-up (a note each)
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

// An error that ends the run: on stderr, and as the cause in the JSON summary.
int fail(JsonLines& json, int rc, const std::string& message) {
  std::fprintf(stderr, "aslpd: error: %s\n", message.c_str());
  json.cause(message);
  return rc;
}

// The run itself; its exit code goes into the JSON summary (run_config).
int run_body(const Options& opt, JsonLines& json) {
  const config::LoadResult res = config::load_config(opt.path);
  int errors = 0;
  for (const config::Diagnostic& d : res.diagnostics) {
    std::fprintf(stderr, "%s\n", d.format_cli().c_str());
    if (!d.warning && errors++ == 0) json.cause(d.format());
  }
  if (res.io_error) return 1;
  if (errors > 0) {
    std::fprintf(stderr, "aslpd: error: %s has %d error%s: nothing was run\n", opt.path.c_str(),
                 errors, errors == 1 ? "" : "s");
    return 2;
  }
  const Config& c = res.config;
  const bool quiet = opt.quiet || opt.json;
  const bool simulated_here = c.backend.kind == config::BackendKind::kInProcess;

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
    case config::ReferenceKind::kFiveBarAbc:
      break;  // below, with its plant
  }
  if (c.backend.kind == config::BackendKind::kCia402) {
    // The drives are the plant.
  } else if (c.backend.plant == config::PlantModel::kSerialArm) {
    sim::SerialArmParams p{};
    p.disturbance_scale = c.backend.disturbance_scale;
    if (simulated_here) plant = std::make_unique<sim::SerialArmPlant>(p, c.backend.substeps);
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
        return fail(json, 2, tools::describe_refusal(*refusal, 20.0));
      }
      if (fb->trajectory().sample(0.0, start, qd0, qdd0)) {
        fp.assembly = std::sin(start.passive_rad.y() - start.passive_rad.x()) >= 0.0 ? +1 : -1;
        ref = fb.get();
        reference = std::move(fb);
      }
    }
    if (!simulated_here && fp.assembly != sim::FiveBarParams{}.assembly) {
      return fail(json, 2,
                  opt.path +
                      ": the virtual plant closes the five-bar in its default "
                      "assembly, the path needs the other one (use the in-process backend)");
    }
    if (simulated_here) plant = std::make_unique<sim::FiveBarPlant>(fp, c.backend.substeps);
#endif
  }
  // Run-up from rest and run-out to rest around the reference (task.run_up_s, run_out_s):
  // one task, learned as a whole, as `reproduce serial --run-up/--run-out` builds it.
  RunUpReference extended;
  if (ref != nullptr && (c.task.run_up_s != 0.0 || c.task.run_out_s != 0.0)) {
    if (!ok(extended.configure(*ref, c.task.run_up_s, c.task.run_out_s))) {
      return fail(json, 2, opt.path + ": task.run_up_s / task.run_out_s refused by the reference");
    }
    ref = &extended;
  }
  if ((simulated_here && plant == nullptr) || ref == nullptr) {
    return fail(json, 2,
                opt.path + ": plant '" + config::to_string(c.backend.plant) + "' with reference '" +
                    config::to_string(c.task.reference) + "' is not available in this build");
  }
  // On drives: the loop's model of the arm's gravity, the one task.gravity_model names
  // (issue 14), for the holding-torque preload before enable and the safe stop's holding
  // torque; none: no model, zero torque. With a return move in-process the same model holds
  // the plant where it starts (the drives' preload, rehearsed) and compensates the move, as
  // in `reproduce serial`. One pointer for all three, so they cannot disagree.
  tools::SerialArmGravity serial_gravity;
  tools::ZeroGravity zero_gravity(c.joint_count());
  tools::BackendSpec spec = backend_spec(c);
  if (opt.clear_faults) spec.cia402.clear_faults = true;  // --clear-faults: as the file's key
  const bool return_move = spec.real_arm;
  if (c.backend.kind == config::BackendKind::kCia402 || return_move) {
    spec.gravity = c.task.gravity_model == config::GravityModelKind::kSerialArmPaper
                       ? static_cast<const hal::GravityModel*>(&serial_gravity)
                       : &zero_gravity;
  }
  // Real drives (production_loop.hpp): paced only, strict real-time, max_overruns 0.
  const production::InterfaceClass iface =
      c.backend.kind == config::BackendKind::kCia402
          ? production::classify_can_interface(c.backend.bus.interface)
          : production::InterfaceClass{};
  const bool real_drives = production::real_drives(c.backend.kind, iface);
  if (const std::string why = production::pacing_refusal(
          c.task.pacing, real_drives, iface, c.backend.bus.interface, "task.pacing: paced");
      !why.empty()) {
    return fail(json, 2, opt.path + ": " + why);
  }
  tools::BackendHolder backend;
  if (const std::string err = backend.open(spec, plant.get()); !err.empty()) {
    return fail(json, backend.bus_unavailable() ? 4 : 2, err);
  }
  SignalStopHal hal(backend.hal(), return_move);
  hal::PosixClock clock;
  const auto ticks = static_cast<std::size_t>(std::llround(ref->duration_s() * c.task.rate_hz));
  const int n = c.joint_count();

  // The controller: the file's gains and schedule, and the robust variant if asked for.
  ControllerConfig cc = config::to_controller_config(c);
  const config::RobustConfig& rb = c.controller.robust;
  GainBound bound{};
  if (rb.enabled && rb.gain_bound != config::GainBoundMode::kOff) {
    // The serial arm's nominal inertia (the loader refuses the bound for other plants).
    GainBoundConfig gb{};
    gb.period_s = cc.period_s;
    gb.delay_ticks = backend.delay_ticks();
    gb.safety_factor = rb.bound_safety;
    const tools::SerialArmInertia nominal(sim::SerialArmParams{});
    if (const Code k = compute_gain_bound(gb, cc.kd0, *ref, nominal, bound); !ok(k)) {
      return fail(json, 2, std::string("gain bound: ") + to_string(k));
    }
    // The cap does not depend on how many iterations run; the refusal below does.
    cc.schedule.cap = std::fmin(cc.schedule.cap, bound.beta_max);
  }
  if (rb.enabled && backend.delay_ticks() > 0) {
    // Ticks 0..d: no command of the iteration reaches their errors (docs/robust-learning.md).
    cc.learn_from_tick = backend.delay_ticks() + 1;
  }

  // Learned profile: loaded (ramped in) before anything moves; saved after every
  // complete iteration.
  const bool persist = !c.profile.path.empty();
  profile::ProfileHeader header = expected_header(res, ticks);
  header.feedback_delay_ticks = backend.delay_ticks();
  header.schedule_cap = cc.schedule.cap;
  profile::LoadOutcome loaded;
  int first = 0;
  if (persist && c.profile.load) {
    loaded = profile::load_profile(c.profile.path, header, c.profile.allow_other_backend);
    if (!quiet || loaded.kind == profile::LoadOutcome::Kind::kRefused) {
      std::fprintf(stderr, "aslpd: %s\n", loaded.message.c_str());
    }
    for (const std::string& w : loaded.warnings)
      std::fprintf(stderr, "aslpd: warning: %s\n", w.c_str());
    if (loaded.kind == profile::LoadOutcome::Kind::kRefused) {
      json.cause(loaded.message);
      return 2;
    }
    if (loaded.kind == profile::LoadOutcome::Kind::kLoaded)
      first = static_cast<int>(loaded.header.iteration) + 1;
  }
  // A real arm resumes learning only below the cap (issue 14); virtual backends keep the
  // paper's law, saturating at the cap as before.
  if (c.real_arm_backend() && first > 0) {
    if (const std::string why = safety::resume_refusal(c.controller.schedule, cc.schedule.cap, first);
        !why.empty()) {
      return fail(json, 2, c.profile.path + ": " + why);
    }
  }
  bool capped = false;
  if (rb.enabled && rb.gain_bound != config::GainBoundMode::kOff) {
    const GainBoundPolicy policy = rb.gain_bound == config::GainBoundMode::kRefuse
                                       ? GainBoundPolicy::kRefuse
                                       : GainBoundPolicy::kCap;
    ScheduleConfig wanted = c.controller.schedule;
    if (!ok(apply_gain_bound(wanted, bound.beta_max, first + c.task.iterations, policy, capped))) {
      char text[512];
      std::snprintf(text, sizeof text,
                    "%s: controller.robust.gain_bound: refuse: the schedule exceeds the gain "
                    "bound beta < %.4g within iterations 0..%d",
                    opt.path.c_str(), bound.beta_max, first + c.task.iterations - 1);
      return fail(json, 2, text);
    }
  }

  std::vector<double> storage(FeedforwardStore::required_doubles(ticks, n, 2), 0.0);
  AslPdController controller;
  TickExecutive executive;
  const ExecutiveConfig ec = production::executive_config(c.task, real_drives);
  if (const Code k = controller.configure(cc, storage, ticks, 2); !ok(k)) {
    return fail(json, 2, opt.path + ": refused by the controller: " + to_string(k));
  }
  if (const Code k = executive.configure(controller, *ref, hal, &clock, ec); !ok(k)) {
    const std::string why = backend.describe_configure_failure(k);
    return fail(json, backend.bus_unavailable() ? 4 : 2, opt.path + ": " + why);
  }
  // Under realtime.strict on real drives, a step that will be denied refuses the run before
  // any drive is enabled: the same request applied once and released at once (a probe), then
  // applied for real last, below (after the profile writer's thread has started).
  if (c.realtime.given && c.realtime.strict && real_drives) {
    hal::RtSetup probe;
    if (const std::string refused =
            production::apply_realtime(probe, production::rt_request(c.realtime, real_drives), nullptr);
        !refused.empty()) {
      return fail(json, production::kExitRealtimeRefused, opt.path + ": " + refused);
    }
  }
  if (const Code k = hal.activate(); !ok(k)) {
    const std::string why = backend.describe_activate_failure(k);
    // As `reproduce serial`: a drive that never booted is not there (4); one that refused
    // its configuration or its power state machine is a configuration problem (2).
    return fail(json, backend.bus_unavailable() ? 4 : 2, opt.path + ": " + why);
  }
  backend.print_notes(stderr);  // each once, after bring-up (no text is built in the HAL)
  // Between iterations on a real arm: back to the task's start, settled (the executive calls
  // it before every iteration; nothing moves here).
  ReturnMove mover;
  if (return_move) {
    if (const std::string err = tools::configure_return_move(return_move_spec(c), n, c.task.rate_hz,
                                                             spec.gravity, mover, executive);
        !err.empty()) {
      hal.deactivate();
      return fail(json, 2, opt.path + ": task.between_iterations: " + err);
    }
  }
  LearningSupervisor supervisor;
  std::vector<double> supervisor_scratch;
  if (rb.enabled) {
    LearningConfig lc{};
    lc.q_filter_enabled = rb.q_filter;
    lc.q_filter.cutoff_hz = rb.q_filter_cutoff_hz;
    lc.q_filter.order = rb.q_filter_order;
    supervisor_scratch.assign(LearningSupervisor::required_scratch(lc, ticks, n, c.task.rate_hz),
                              0.0);
    if (const Code k = supervisor.configure(lc, n, c.task.rate_hz, ticks, supervisor_scratch);
        !ok(k)) {
      hal.deactivate();
      return fail(json, 2, std::string("controller.robust: ") + to_string(k));
    }
    supervisor.apply_freeze(controller);
    executive.set_supervisor(&supervisor);
  }
  if (loaded.kind == profile::LoadOutcome::Kind::kLoaded) {
    if (!ok(controller.mutable_store().load_previous(loaded.samples, ticks))) {
      hal.deactivate();
      return fail(json, 2, "the loaded profile does not fit the store");
    }
    controller.ramp_in_feedforward(
        static_cast<std::size_t>(std::llround(c.profile.ramp_in_s * c.task.rate_hz)));
  }
  const std::filesystem::path out_dir(opt.out_dir.empty() ? c.logging.out_dir : opt.out_dir);
  std::error_code fs_err;
  std::filesystem::create_directories(out_dir, fs_err);
  if (fs_err) {
    hal.deactivate();
    return fail(json, 1, "cannot create " + out_dir.string() + ": " + fs_err.message());
  }
  TraceRecorder trace;
  trace.configure(c.logging.trace_iterations, n, ticks);
  profile::ProfileWriter writer;
  if (persist) writer.start(c.profile.path, ticks * static_cast<std::size_t>(n));

  // The loop thread's real-time set-up, last (mlockall locks what is allocated by now; the
  // profile writer's thread, started above, keeps the normal policy and CPU set).
  hal::RtSetup rt;
  if (c.realtime.given) {
    if (const std::string refused = production::apply_realtime(
            rt, production::rt_request(c.realtime, real_drives), quiet ? stderr : stdout);
        !refused.empty()) {
      hal.deactivate();
      return fail(json, production::kExitRealtimeRefused, opt.path + ": " + refused);
    }
  }

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  if (!quiet) {
    std::printf("%s: %s %s, %s at %g Hz, iterations %d..%d\n", opt.path.c_str(),
                config::to_string(c.backend.kind),
                c.backend.kind == config::BackendKind::kCia402
                    ? ("drives on " + c.backend.bus.interface).c_str()
                    : config::to_string(c.backend.plant),
                config::to_string(c.task.reference), c.task.rate_hz, first,
                first + c.task.iterations - 1);
    if (c.task.run_up_s != 0.0 || c.task.run_out_s != 0.0) {
      std::printf("task: run-up %g s + reference + run-out %g s = %g s, learned as one\n",
                  c.task.run_up_s, c.task.run_out_s, ref->duration_s());
    }
    std::printf("between iterations: %s\n", return_move
                                                ? "return move to the start, then settle (no reset)"
                                            : c.backend.kind == config::BackendKind::kCia402
                                                ? "reset of the virtual drives (0x2F00)"
                                                : "reset of the simulated plant");
    if (rb.enabled && rb.gain_bound == config::GainBoundMode::kOff) {
      std::printf("robust: no gain bound, %s\n", rb.q_filter ? "Q-filter on" : "no Q-filter");
    } else if (rb.enabled) {
      std::printf("gain bound: beta < %.1f (stability limit %.1f x safety %.2f)%s\n",
                  bound.beta_max, bound.beta_limit, rb.bound_safety,
                  capped ? "; schedule CAPPED there (warning)" : "; schedule stays below it");
    }
    if (rb.enabled && rb.q_filter) {
      std::printf(
          "Q-filter: zero-phase Butterworth order %d, cut-off %.1f Hz, between iterations\n",
          rb.q_filter_order, rb.q_filter_cutoff_hz);
    }
    std::printf("%4s %6s", "iter", "beta");
    for (int i = 1; i <= n; ++i) std::printf("  max|e%d| rad", i);
    for (int i = 1; i <= n; ++i) std::printf(" max|e%d'| rad/s", i);
    std::printf(" %9s", "time ms");
    production::print_timing_header(ec, stdout);
    std::printf("\n");
  }
  std::vector<IterationReport> reports;
  reports.reserve(static_cast<std::size_t>(c.task.iterations));
  int rc = 0;
  std::string end_cause;  // what ended the run early (fault or signal), for exit 5's cause
  const std::int64_t run_t0 = clock.now_ns();
  // An iteration not committed (overruns > max_overruns) is run again under its number: the
  // same beta on the same profile j - 1 (the law's T^j = beta(j) PD + T^(j-1)); the run
  // still ends after task.iterations iterations run.
  for (int run = 0, j = first; run < c.task.iterations; ++run) {
    trace.begin(j);
    hal.begin_iteration();
    const std::int64_t t0 = clock.now_ns();
    const IterationReport r = executive.run_iteration(j, &trace);
    const double ms = 1e-6 * static_cast<double>(clock.now_ns() - t0);
    if (!ok(r.result)) {
      char text[512];
      if (g_signal != 0) {
        // The last complete iteration (j - 1) is the one saved, whichever phase it was.
        const char* sig = g_signal == SIGINT ? "SIGINT" : "SIGTERM";
        const auto tick = static_cast<long long>(r.fault.tick);
        switch (hal.phase()) {
          case SignalStopHal::Phase::kBeforeStart:
            std::snprintf(text, sizeof text,
                          "%s: between iterations, iteration %d not started; the backend's safe "
                          "stop requested",
                          sig, j);
            break;
          case SignalStopHal::Phase::kReturnMove:
            std::snprintf(text, sizeof text,
                          "%s: return move before iteration %d ended at move tick %lld by the "
                          "backend's safe stop",
                          sig, j, tick);
            break;
          case SignalStopHal::Phase::kTask:
            std::snprintf(text, sizeof text,
                          "%s: iteration %d ended at tick %lld by the backend's safe stop", sig, j,
                          tick);
            break;
        }
        rc = 128 + g_signal;
      } else {
        const std::string drive = backend.fault_text();
        std::snprintf(
            text, sizeof text,
            "iteration %d aborted at tick %lld (joint %d, value %g): %s; safe stop requested%s%s",
            j, static_cast<long long>(r.fault.tick), r.fault.joint + 1, r.fault.value,
            to_string(r.result), drive.empty() ? "" : "; ", drive.c_str());
        rc = 3;
      }
      std::fprintf(stderr, "aslpd: %s\n", text);
      json.cause(text);
      end_cause = text;
      break;
    }
    reports.push_back(r);
    json.iteration(r, 1e-3 * ms);

    if (!quiet && r.return_move.ran) {
      // As `reproduce serial --return-move` prints it (before the iteration's row).
      std::printf(
          "     return move: %lld ticks (%.3f s; move %.3f s), start |q-q0| %.3g rad, "
          "|q'| %.3g rad/s%s\n",
          static_cast<long long>(r.return_move.ticks),
          static_cast<double>(r.return_move.ticks) / c.task.rate_hz, r.return_move.move_s,
          r.return_move.start_error_rad, r.return_move.start_velocity_rad_s,
          r.return_move.saturated_ticks > 0 ? " (torque saturated)" : "");
    }
    if (persist && r.committed) {  // nothing is saved as learned from an uncommitted one
      header.iteration = j;
      writer.submit(header, controller.store().previous_profile());  // copy; never waits on disk
    }
    if (!quiet) {
      std::printf("%4d %6.1f", j, r.beta);
      for (int i = 0; i < n; ++i) std::printf(" %12.5g", r.metrics.max_abs_e_rad[i]);
      for (int i = 0; i < n; ++i) std::printf(" %14.5g", r.metrics.max_abs_edot_rad_s[i]);
      std::printf(" %9.1f", ms);
      production::print_timing_row(ec, r, stdout);
      std::printf("\n");
      // Statusword bit 11 (issue 14): ticks in which a drive clipped the torque; a line per
      // drive only when nonzero, so a run without clipping prints what it always did.
      if (const cia402::Cia402Hal* cia = backend.cia402_hal(); cia != nullptr) {
        for (int d = 0; d < cia->joints(); ++d) {
          if (cia->limit_ticks(d) == 0) continue;
          std::printf("     drive %d (node %u): internal limit active (statusword bit 11) in %lld "
                      "ticks of iteration %d\n",
                      d + 1, static_cast<unsigned>(cia->config().drive[d].node_id),
                      static_cast<long long>(cia->limit_ticks(d)), j);
        }
      }
      std::fflush(stdout);
    }
    if (!r.committed) {
      const std::string why = production::uncommitted_message(r, ec.max_overruns);
      if (quiet) std::fprintf(stderr, "aslpd: %s\n", why.c_str());
      else std::printf("     %s\n", why.c_str());
    }
    if (r.committed) ++j;
  }
  const double total_s = 1e-9 * static_cast<double>(clock.now_ns() - run_t0);
  // The safe stop's result, read before deactivate() moves the drives on: which drives
  // confirmed their safe state; one that did not may leave the arm unheld (exit 5).
  std::string stop_text;
  if (cia402::Cia402Hal* cia = backend.cia402_hal(); cia != nullptr && cia->safe_stopped()) {
    const safety::SafeStopOutcome stop = safety::safe_stop_outcome(*cia);
    stop_text = safety::describe(stop);
    std::fprintf(stderr, "aslpd: %s\n", stop_text.c_str());
    const int code = safety::exit_code_after_stop(rc, stop);
    if (code != rc) {
      json.clear_cause();  // the unconfirmed stop first: it is what the operator must check
      json.cause(stop_text + (end_cause.empty() ? "" : " (after: " + end_cause + ")"));
      rc = code;
    }
  }
  if (!ok(hal.deactivate()) && c.backend.kind == config::BackendKind::kCia402) {
    std::fprintf(stderr, "aslpd: warning: orderly shutdown of the drives not confirmed\n");
  }
  if (!quiet) backend.print_counters(stdout, c.task.rate_hz);
  if (persist) {
    writer.stop();  // waits for the disk: the loop is over
    profile::WriterStats st = writer.stats();
    // A hand-over skipped because the writer was busy: save the last one now (the last
    // committed: the store holds its profile; an uncommitted one after it changed nothing).
    const int last_committed = production::last_committed_iteration(reports);
    if (last_committed >= 0 && st.last_saved_iteration != last_committed) {
      header.iteration = last_committed;
      std::vector<unsigned char> scratch;
      std::string err;
      if (!profile::save_profile(c.profile.path, header, controller.store().previous_profile(),
                                 scratch, err)) {
        const int code = fail(json, 1, "saving the profile failed: " + err);
        if (rc == 0) rc = code;
      }
    }
    if (st.failed > 0) {
      const int code =
          fail(json, 1, std::to_string(st.failed) + " profile saves failed: " + st.last_error);
      if (rc == 0) rc = code;
    }
    if (!quiet) {
      std::printf(
          "profile: %s, %lld saved, %lld skipped, save max %.1f ms, hand-over max %.1f us\n",
          c.profile.path.c_str(), static_cast<long long>(st.saved),
          static_cast<long long>(st.skipped), 1e-6 * static_cast<double>(st.max_save_ns),
          1e-3 * static_cast<double>(st.max_submit_ns));
    }
  }
  if (!quiet) print_summary(reports, total_s, c);
  if (!quiet) production::print_timing_summary(ec, reports, stdout);
  if (!quiet && !stop_text.empty()) std::printf("%s\n", stop_text.c_str());
  if (!write_iterations_csv(out_dir / "iterations.csv", reports) || !trace.write(out_dir)) {
    const int code = fail(json, 1, "writing results into " + out_dir.string() + " failed");
    return rc == 0 ? code : rc;
  }
  if (!quiet) std::printf("wrote %s/iterations.csv\n", out_dir.c_str());
  return rc;
}

}  // namespace

int run_config(const Options& opt) {
  return run_with_json(opt.json, [&](JsonLines& json) { return run_body(opt, json); });
}

void register_run(CLI::App& app, Action& action) {
  CLI::App* cmd = app.add_subcommand("run", "run the iterations a configuration file describes");
  auto opt = std::make_shared<Options>();
  cmd->add_option("CONFIG", opt->path, "YAML configuration file (see docs/config.md)")->required();
  cmd->add_option("--out", opt->out_dir, "output directory (default: logging.out_dir)");
  cmd->add_flag("-q,--quiet", opt->quiet, "no progress lines or summary; errors only");
  cmd->add_flag("--clear-faults", opt->clear_faults,
                "cia402: reset a drive found in Fault at bring-up (printed as a note) instead "
                "of refusing (backend.clear_faults: true)");
  cmd->add_flag("--json", opt->json,
                "JSON lines on stdout: one object per iteration and a final summary "
                "(docs/config.md); human output off");
  cmd->footer(
      "Examples:\n  aslpd run examples/paper-serial.yaml\n"
      "  aslpd run examples/paper-serial.yaml --out /tmp/run --quiet\n"
      "  aslpd run examples/paper-serial-cia402.yaml   # next to `aslpd plant --protocol cia402 "
      "--nodes 1,2`\n"
      "  aslpd run examples/paper-serial-cia402-real-arm.yaml   # a real arm: run-up, return "
      "move,\n      brakes, never 0x2F00 (task.between_iterations, docs/config.md)\n"
      "  aslpd run examples/paper-serial.yaml --json | jq -c 'select(.type == \"iteration\")'\n"
      "Ctrl-C ends the iteration through the backend's safe stop (hold for a simulated plant,\n"
      "quick stop on drives), saves the last complete profile and exits with 128 + the signal\n"
      "number (130 for SIGINT, 143 for SIGTERM). On cia402 the summary says which drives\n"
      "confirmed the safe stop; one that did not gives exit 5.");
  cmd->callback([&action, opt] { action = [opt] { return run_config(*opt); }; });
}

}  // namespace aslpd::cli
