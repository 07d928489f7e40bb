#include "wake_loop.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include "aslpd/executive.hpp"
#include "aslpd/hal/posix_clock.hpp"
#include "aslpd/reference.hpp"
#include "aslpd/telemetry.hpp"
#include "serial_study.hpp"

namespace aslpd::timing {
namespace {

// The idle loop's HAL: answers at once with a state on the reference (zero
// error), so the guards pass and nothing else runs.
class NullHal final : public hal::Hal {
 public:
  int joints() const override { return 1; }
  Code configure(double) override { return Code::kOk; }
  Code activate() override { return Code::kOk; }
  Code prepare_iteration(const JointVector&, const JointVector&) override { return Code::kOk; }
  Code read_state(Tick k, hal::JointState& out) override {
    out.q_rad.setZero(1);
    out.qdot_rad_s.setZero(1);
    out.sample_tick = k;
    return Code::kOk;
  }
  Code write_torque(Tick, const JointVector&) override { return Code::kOk; }
  Code request_safe_stop(const FaultDetail&) override { return Code::kOk; }
  Code deactivate() override { return Code::kOk; }
};

// Everything one loop needs, built (and allocated) before the loop starts.
struct Rig {
  SinusoidReference reference;
  std::unique_ptr<tools::SerialStudy> study;  // kFull
  NullHal null_hal;                           // kIdle
  AslPdController idle_ctl;
  std::vector<double> idle_store;
  hal::PosixClock clock;
  TickExecutive exec;
  int iterations = 1;
};

std::string build(const LoopOptions& o, Rig& rig) {
  // The paper's task is 5 s; a longer run is split into equal iterations
  // of at most 5 s (every iteration starts from q_d(0), assumption A2).
  rig.iterations = std::max(1, static_cast<int>(std::ceil(o.duration_s / 5.0 - 1e-9)));
  const double tf_s = o.duration_s / rig.iterations;
  ExecutiveConfig ec{};
  ec.rate_hz = o.rate_hz;
  ec.pacing = Pacing::kPaced;
  if (o.kind == LoopKind::kFull) {
    // q_d = (sin 3t, cos 3t): the paper's reference, on [0, tf_s].
    const SinusoidReference::Joint j[2] = {{1.0, 3.0, 0.0, 0.0}, {1.0, 3.0, M_PI / 2, 0.0}};
    rig.reference.configure(j, 2, tf_s);
    rig.study = std::make_unique<tools::SerialStudy>();
    tools::SerialStudyConfig cfg{};
    cfg.rate_hz = o.rate_hz;
    cfg.iterations = rig.iterations;
    cfg.trace_iterations.clear();
    if (std::string e = rig.study->configure(cfg); !e.empty()) return "serial study: " + e;
    if (const Code c = rig.exec.configure(rig.study->controller(), rig.reference, rig.study->hal(),
                                          &rig.clock, ec);
        !ok(c)) {
      return std::string("executive: ") + to_string(c);
    }
    return "";
  }
  const SinusoidReference::Joint j[1] = {{0.0, 0.0, 0.0, 0.0}};
  rig.reference.configure(j, 1, tf_s);
  ControllerConfig c{};
  c.joints = 1;
  c.kp0.setConstant(1, 20.0);
  c.kd0.setConstant(1, 10.0);
  c.period_s = 1.0 / o.rate_hz;
  c.feedforward_enabled = false;
  const auto ticks = static_cast<std::size_t>(std::llround(tf_s * o.rate_hz));
  rig.idle_store.assign(FeedforwardStore::required_doubles(ticks, 1, 2), 0.0);
  if (const Code e = rig.idle_ctl.configure(c, rig.idle_store, ticks); !ok(e)) {
    return std::string("idle controller: ") + to_string(e);
  }
  if (const Code e = rig.exec.configure(rig.idle_ctl, rig.reference, rig.null_hal, &rig.clock, ec);
      !ok(e)) {
    return std::string("executive: ") + to_string(e);
  }
  return "";
}

void drain_to(telemetry::SpscRing<CycleTiming>& ring, std::FILE* f, std::uint64_t& written) {
  CycleTiming t{};
  while (ring.try_pop(t)) {
    if (f != nullptr) {
      std::fprintf(f, "%lld,%lld,%lld,%lld,%lld,%d\n", static_cast<long long>(t.k),
                   static_cast<long long>(t.deadline_ns), static_cast<long long>(t.wake_late_ns),
                   static_cast<long long>(t.compute_ns), static_cast<long long>(t.cycle_ns),
                   t.overrun ? 1 : 0);
    }
    ++written;
  }
}

}  // namespace

WakeRun run_loop(const LoopOptions& o, int repeat, std::vector<std::string>* rt_lines) {
  WakeRun run{};
  run.source = o.kind == LoopKind::kFull ? "full" : "idle";
  run.repeat = repeat;
  Rig rig;
  if (std::string e = build(o, rig); !e.empty()) {
    run.error = e;
    return run;
  }
  const auto bins = static_cast<std::size_t>(o.hist_max_us);
  std::vector<std::uint64_t> wake(bins), compute(bins), cycle(bins);
  std::vector<CycleTiming> ring(o.ring_capacity);
  telemetry::TelemetryRecorder rec;
  // 1 us wake bins as cyclictest's; 100 ns work bins (up to 1 ms at 10 000 bins).
  if (const Code c = rec.configure({wake, compute, cycle, ring}, 1000, 100); !ok(c)) {
    run.error = std::string("telemetry: ") + to_string(c);
    return run;
  }
  rig.exec.set_cycle_observer(&rec);

  std::FILE* csv = o.records_csv.empty() ? nullptr : std::fopen(o.records_csv.c_str(), "w");
  if (csv != nullptr) std::fprintf(csv, "k,deadline_ns,wake_late_ns,compute_ns,cycle_ns,overrun\n");
  run.records_path = csv != nullptr ? o.records_csv : "";

  std::atomic<bool> done{false};
  hal::RtReport rt_report{};
  std::string loop_error;
  std::int64_t elapsed_ns = 0;
  std::thread loop([&] {
    // Policy and affinity are per thread: the set-up runs here, on the loop.
    hal::RtSetup rt;
    rt_report = rt.apply(o.rt);
    if (!rt_report.refused) {
      hal::pretouch_span(std::span<std::uint64_t>(wake));
      hal::pretouch_span(std::span<std::uint64_t>(compute));
      hal::pretouch_span(std::span<std::uint64_t>(cycle));
      hal::pretouch_span(std::span<CycleTiming>(ring));
      run.faults_before = hal::thread_page_faults();
      const std::int64_t t0 = rig.clock.now_ns();
      for (int j = 0; j < rig.iterations; ++j) {
        const IterationReport r = rig.exec.run_iteration(j);
        if (!ok(r.result)) {
          loop_error = std::string("iteration ") + std::to_string(j) + ": " + to_string(r.result);
          break;
        }
      }
      elapsed_ns = rig.clock.now_ns() - t0;
      run.faults_after = hal::thread_page_faults();
    }
    done.store(true, std::memory_order_release);
  });
  // The drain: never real-time, may be slow; the ring absorbs it.
  while (!done.load(std::memory_order_acquire)) {
    drain_to(rec.ring(), csv, run.records_written);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  loop.join();
  drain_to(rec.ring(), csv, run.records_written);
  if (csv != nullptr) std::fclose(csv);

  if (rt_lines != nullptr) {
    rt_lines->clear();
    for (int s = 0; s < static_cast<int>(hal::RtStep::kCount); ++s) {
      const hal::RtStepReport& r = rt_report.steps[s];
      if (r.outcome == hal::RtOutcome::kNotRequested) continue;
      rt_lines->push_back(std::string(hal::to_string(static_cast<hal::RtStep>(s))) + ": " +
                          hal::to_string(r.outcome) +
                          (r.detail[0] ? std::string(" (") + r.detail + ")" : ""));
    }
  }
  if (rt_report.refused) {
    run.error = "strict real-time set-up refused";
    return run;
  }
  run.error = loop_error;
  run.wake = summarize(rec.wake_latency());
  run.compute = summarize(rec.compute());
  run.cycle = summarize(rec.cycle());
  run.overruns = rec.overruns();
  run.ring_dropped = rec.ring().dropped();
  run.wake_bins = wake;
  if (elapsed_ns > 0)
    run.duty =
        rec.cycle().mean_ns() * static_cast<double>(rec.cycles()) / static_cast<double>(elapsed_ns);
  return run;
}

bool fifo_permitted(int priority, std::string& detail) {
  bool permitted = false;
  std::thread probe([&] {
    hal::RtSetup rt;
    hal::RtRequest rq{};
    rq.fifo_priority = priority;
    const hal::RtReport r = rt.apply(rq);
    permitted = r.applied(hal::RtStep::kFifo);
    detail = r.step(hal::RtStep::kFifo).detail;
  });
  probe.join();
  return permitted;
}

}  // namespace aslpd::timing
