#include "sync_wire.hpp"

#include <chrono>
#include <thread>
#include <vector>

#include "aslpd/hal/posix_clock.hpp"
#include "aslpd/socketcan/sync_wire_tap.hpp"
#include "batching_bus.hpp"
#include "cia402_rig.hpp"

namespace aslpd::timing {
namespace {

// Each paced cycle's deadline and wake latency, into buffers sized before the run.
class WakeRecorder final : public CycleObserver {
 public:
  explicit WakeRecorder(std::size_t ticks) : late_ns_(ticks, 0), deadline_ns_(ticks, 0) {}
  void on_cycle(const CycleTiming& t) override {
    const auto k = static_cast<std::size_t>(t.k);
    if (k < late_ns_.size()) {
      late_ns_[k] = t.wake_late_ns;
      deadline_ns_[k] = t.deadline_ns;
      if (k + 1 > n_) n_ = k + 1;
    }
  }
  std::size_t n() const { return n_; }
  std::int64_t t0_ns() const { return deadline_ns_.empty() ? 0 : deadline_ns_[0]; }
  std::vector<std::int64_t> late() const { return {late_ns_.begin(), late_ns_.begin() + static_cast<long>(n_)}; }

 private:
  std::vector<std::int64_t> late_ns_, deadline_ns_;
  std::size_t n_ = 0;
};

}  // namespace

SyncWireRun run_sync_wire(const CanOptions& o, int drives, double rate_hz, bool batched, int repeat) {
  SyncWireRun run{};
  run.drives = drives;
  run.rate_hz = rate_hz;
  run.batched = batched;
  run.repeat = repeat;
  const auto ticks = static_cast<std::size_t>(o.cycles);
  // The ring holds the run's SYNCs plus bring-up's (a few) and slack.
  std::vector<socketcan::SyncStamp> ring(ticks + 1024);
  socketcan::SyncWireTap tap(ring);
  socketcan::OpenText text{};
  if (tap.start(o.iface.c_str(), &text) != socketcan::Status::kOk) {
    run.error = std::string("tap: ") + text.c_str();
    return run;
  }
  DrivesThread plant;
  if (std::string e = plant.start(o.iface.c_str(), drives, batched); !e.empty()) {
    run.error = e;
    return run;
  }
  const cia402::Cia402Config cfg = timing_cia402_config(drives);
  socketcan::SocketCanBus bus;
  if (bus.open(o.iface.c_str(), cia402::socket_options(cia402::SocketSide::kMaster), &text) !=
      socketcan::Status::kOk) {
    run.error = std::string("open ") + o.iface + ": " + text.c_str();
    return run;
  }
  BatchingBus batching(bus);
  auto hal = std::make_unique<cia402::Cia402Hal>(
      batched ? static_cast<hal::CanBus&>(batching) : static_cast<hal::CanBus&>(bus), cfg);
  LoopRig rig;
  if (std::string e = rig.build(drives, rate_hz, ticks); !e.empty()) {
    run.error = e;
    return run;
  }
  hal::PosixClock clock;
  ExecutiveConfig ec{};
  ec.rate_hz = rate_hz;
  ec.pacing = Pacing::kPaced;
  if (const Code c = rig.exec.configure(rig.controller, rig.reference, *hal, &clock, ec); !ok(c)) {
    run.error = std::string("configure: ") + to_string(c) + ": " + fault_text(*hal);
    return run;
  }
  if (const Code c = hal->activate(); !ok(c)) {
    run.error = "bring-up: " + fault_text(*hal);
    return run;
  }
  WakeRecorder wake(ticks);
  rig.exec.set_cycle_observer(&wake);
  const std::uint64_t dropped_before = bus.rx_dropped();
  const IterationReport r = rig.exec.run_iteration(0);
  run.rx_dropped = bus.rx_dropped() - dropped_before;
  (void)hal->deactivate();
  const std::string drives_err = plant.stop();
  // The tap's thread stamps the last SYNCs a little after they went: let it catch up.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  tap.stop();
  if (!ok(r.result)) {
    run.error = "tick " + std::to_string(r.ticks_run) + ": " + fault_text(*hal);
    return run;
  }
  if (!drives_err.empty()) {
    run.error = drives_err;
    return run;
  }
  std::vector<socketcan::SyncStamp> all(ring.size());
  all.resize(tap.drain(all));
  // SYNC k of the run is the k-th stamp from the first deadline on; bring-up's SYNCs
  // (prepare_iteration sends one) come at least a period before it.
  const std::int64_t t0 = wake.t0_ns();
  const auto period_ns = static_cast<std::int64_t>(1e9 / rate_hz + 0.5);
  std::vector<socketcan::SyncStamp> syncs;
  for (const auto& s : all) {
    if (s.wire_ns >= t0 - period_ns / 2 && syncs.size() < wake.n()) syncs.push_back(s);
  }
  run.ticks = wake.n();
  run.syncs = syncs.size();
  run.tap_dropped = tap.ring_dropped() + tap.kernel_dropped();
  std::vector<std::uint64_t> bins(100'000);  // 1 us up to 100 ms (the VM stalls for tens of ms)
  const socketcan::WireLatency w = socketcan::wire_latency(syncs, t0, period_ns, bins, 1000);
  run.negative = w.negative;
  run.wire = LatencyTriple{w.p50_ns, w.p99_ns, w.max_ns};
  const CycleStats ws = cycle_stats(wake.late());
  run.wake = LatencyTriple{ws.p50_ns, ws.p99_ns, ws.max_ns};
  run.overruns = static_cast<std::uint64_t>(r.overruns);
  if (run.syncs != run.ticks) {
    run.error = "the tap saw " + std::to_string(run.syncs) + " SYNCs for " +
                std::to_string(run.ticks) + " ticks";
  }
  return run;
}

}  // namespace aslpd::timing
