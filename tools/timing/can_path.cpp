#include "can_path.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <thread>

#include "aslpd/cia402/socket_options.hpp"
#include "aslpd/executive.hpp"
#include "aslpd/hal/sim_can_hal.hpp"
#include "aslpd/hal/sim_socket.hpp"
#include "aslpd/reference.hpp"
#include "aslpd/sim/sim_protocol.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "batching_bus.hpp"
#include "cia402_rig.hpp"
#include "serial_study.hpp"
#include "sync_wire.hpp"
#include "vcan_floor.hpp"

namespace aslpd::timing {
namespace {

// Stamps every tick (after its torque went out) into a buffer sized before the run.
class Stamper final : public TickObserver {
 public:
  explicit Stamper(std::size_t ticks) : stamps_(ticks, 0) {}
  void on_tick(const TickRecord& r) override {
    if (static_cast<std::size_t>(r.k) < stamps_.size())
      stamps_[static_cast<std::size_t>(r.k)] = bench::monotonic_ns();
  }
  // Tick-to-tick intervals of the ticks run.
  std::vector<std::int64_t> cycles(Tick ticks_run) const {
    std::vector<std::int64_t> c;
    for (std::size_t k = 1; k < static_cast<std::size_t>(ticks_run) && k < stamps_.size(); ++k) {
      c.push_back(stamps_[k] - stamps_[k - 1]);
    }
    return c;
  }

 private:
  std::vector<std::int64_t> stamps_;
};

// One run of ours over CiA 402: bring-up (not timed), then cycles + 1 ticks.
std::string cia402_ours(const CanOptions& o, int drives, double rate_hz, bool batched,
                        CycleStats& out, double& peer_cpu_ns) {
  DrivesThread plant;
  if (std::string e = plant.start(o.iface.c_str(), drives, batched); !e.empty()) return e;
  const cia402::Cia402Config cfg = timing_cia402_config(drives);
  socketcan::SocketCanBus bus;
  socketcan::OpenText text{};
  if (bus.open(o.iface.c_str(), cia402::socket_options(cia402::SocketSide::kMaster), &text) !=
      socketcan::Status::kOk) {
    return std::string("open ") + o.iface + ": " + text.c_str();
  }
  BatchingBus batching(bus);
  auto hal = std::make_unique<cia402::Cia402Hal>(
      batched ? static_cast<hal::CanBus&>(batching) : static_cast<hal::CanBus&>(bus), cfg);
  const auto ticks = static_cast<std::size_t>(o.cycles) + 1;
  LoopRig rig;
  if (std::string e = rig.build(drives, rate_hz, ticks); !e.empty()) return e;
  ExecutiveConfig ec{};
  ec.rate_hz = rate_hz;
  if (const Code c = rig.exec.configure(rig.controller, rig.reference, *hal, nullptr, ec); !ok(c)) {
    return std::string("configure: ") + to_string(c) + ": " + fault_text(*hal);
  }
  if (const Code c = hal->activate(); !ok(c)) return "bring-up: " + fault_text(*hal);
  Stamper stamps(ticks);
  plant.mark_start();
  const IterationReport r = rig.exec.run_iteration(0, &stamps);
  plant.mark_end();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // it reads its clock on its next wake
  (void)hal->deactivate();
  const std::string drives_err = plant.stop();
  peer_cpu_ns = static_cast<double>(plant.timed_cpu_ns()) / static_cast<double>(o.cycles);
  if (!ok(r.result))
    return std::string("tick ") + std::to_string(r.ticks_run) + ": " + fault_text(*hal);
  if (!drives_err.empty()) return drives_err;
  out = cycle_stats(stamps.cycles(r.ticks_run));
  return "";
}

// One run of ours over the sim protocol with `aslpd plant` as its own process.
std::string lockstep_ours(const CanOptions& o, CycleStats& out) {
  const pid_t plant = bench::spawn_plant(o.aslpd_cli, o.iface.c_str(), {});
  if (plant < 0) return "cannot start " + o.aslpd_cli + " plant";
  std::string err;
  {
    socketcan::SocketCanBus io;
    socketcan::OpenText text{};
    if (io.open(o.iface.c_str(), hal::sim_socket_options(hal::SimSide::kController), &text) !=
        socketcan::Status::kOk) {
      bench::stop_child(plant);
      return std::string("open ") + o.iface + ": " + text.c_str();
    }
    hal::SimCanConfig sc{};
    sc.joints = 2;
    sc.robot = simproto::Robot::kSerialArm;
    sc.reply_timeout_s = 0.5;
    hal::SimCanHal hal(io, sc);
    const auto ticks = static_cast<std::size_t>(o.cycles) + 1;
    LoopRig rig;
    err = rig.build(2, o.rate_hz, ticks);
    ExecutiveConfig ec{};
    ec.rate_hz = o.rate_hz;
    // The plant process needs a moment to bind: SELECT until it answers.
    Code c = Code::kHalTimeout;
    for (int attempt = 0; err.empty() && attempt < 40 && !ok(c); ++attempt) {
      c = rig.exec.configure(rig.controller, rig.reference, hal, nullptr, ec);
      if (!ok(c) && c != Code::kHalTimeout) break;
    }
    if (err.empty() && !ok(c)) err = std::string("virtual plant: ") + to_string(c);
    if (err.empty() && !ok(hal.activate())) err = "activate failed";
    if (err.empty()) {
      Stamper stamps(ticks);
      const IterationReport r = rig.exec.run_iteration(0, &stamps);
      if (ok(r.result)) {
        out = cycle_stats(stamps.cycles(r.ticks_run));
      } else {
        err = std::string("tick ") + std::to_string(r.ticks_run) + ": " + to_string(r.result);
      }
      (void)hal.deactivate();
    }
  }
  bench::stop_child(plant);
  return err;
}

}  // namespace

void run_can_path(const CanOptions& o, CanSection& out) {
  out = CanSection{};
  out.iface = o.iface;
  out.ran_in = o.ran_in;
  out.cycles = o.cycles;
  out.repeats = o.repeats;
  {
    CanCase c{};
    c.name = "lockstep";
    c.drives = 2;
    c.plant_rate_hz = o.rate_hz;
    c.frames = "per tick: TORQUE (" + std::to_string(simproto::torque_len(2)) +
               " B FD) out, STATE (" + std::to_string(simproto::state_len(2)) +
               " B FD) in; floor: the same frames, echo process";
    out.cases.push_back(c);
  }
  for (int batch = 0; batch < 2; ++batch)
  for (const int n : o.drive_counts) {
    const cia402::Cia402Config cfg = timing_cia402_config(n);
    CanCase c{};
    c.name = batch == 1 ? "cia402-batch" : "cia402";
    c.drives = n;
    c.plant_rate_hz = cia402_plant_rate_hz(cfg, o.rate_hz);
    c.has_bus = true;
    c.bus = cia402_bus_figures(cfg, o.rate_hz);
    c.frames = "per cycle: " + std::to_string(n) + " x RPDO1 (4 B) + SYNC (0 B) out, " +
               std::to_string(n) + " x TPDO1 (8 B) in" +
               (cfg.statusword_cyclic ? " + TPDO2 (2 B)" : "") + "; heartbeats every " +
               std::to_string(std::lround(cfg.master_heartbeat_period_s * 1e3)) +
               " ms (ours only); floor: the same cyclic frames, echo thread" +
               (batch == 1 ? "; batched: RPDOs + SYNC in one sendmmsg, replies by recvmmsg, "
                             "master (ours: BatchingBus around Cia402Hal), drives and echo alike"
                           : "; one syscall per frame");
    out.cases.push_back(c);
  }
  if (!o.skip_why.empty()) {
    out.why = o.skip_why;
    return;
  }
  {
    socketcan::SocketCanBus probe;
    socketcan::OpenText text{};
    if (probe.open(o.iface.c_str(), cia402::socket_options(cia402::SocketSide::kMaster), &text) !=
        socketcan::Status::kOk) {
      // The socket's text says what to do, but may be cut at its buffer: keep the reason.
      std::string reason = text.c_str();
      if (const auto cut = reason.find("; "); cut != std::string::npos) reason.resize(cut);
      out.why =
          "not available: no " + o.iface + " (" + reason + "; tools/timing.sh runs it in the VM)";
      return;
    }
  }
  out.available = true;
  std::vector<std::int64_t> floor_ns(static_cast<std::size_t>(o.cycles));
  for (int r = 0; r < o.repeats; ++r) {
    for (CanCase& c : out.cases) {
      std::fprintf(stderr, "can: %s %d, repeat %d/%d\n", c.name.c_str(), c.drives, r + 1,
                   o.repeats);
      CanRun run{};
      run.repeat = r;
      const auto ours = [&] {
        const std::string e =
            c.name == "lockstep"
                ? lockstep_ours(o, run.ours)
                : cia402_ours(o, c.drives, c.plant_rate_hz, c.name == "cia402-batch", run.ours,
                              run.ours_peer_cpu_ns);
        if (!e.empty() && run.error.empty()) run.error = "ours: " + e;
      };
      std::int64_t echo_cpu_ns = 0;
      const auto floor = [&] {
        const std::string e = c.name == "lockstep"
                                  ? bench::sim_lockstep_floor(o.iface.c_str(), 2, floor_ns)
                                  : bench::cia402_floor(o.iface.c_str(), c.drives, floor_ns,
                                                        c.name == "cia402-batch", &echo_cpu_ns);
        if (c.name != "lockstep")
          run.floor_peer_cpu_ns = static_cast<double>(echo_cpu_ns) / static_cast<double>(o.cycles);
        if (!e.empty() && run.error.empty()) run.error = "floor: " + e;
        if (e.empty()) run.floor = cycle_stats(floor_ns);
      };
      // Order rotated per repeat: drift in machine load is not always charged to one side.
      if (r % 2 == 0) {
        ours();
        floor();
      } else {
        floor();
        ours();
      }
      c.runs.push_back(run);
    }
    // Paced: the SYNC on the wire next to the wake latency of the same run.
    for (const CanCase& c : out.cases) {
      if (c.name == "lockstep") continue;
      const double paced_hz = std::min(c.plant_rate_hz, o.sync_wire_rate_hz);
      std::fprintf(stderr, "can: sync wire, %s %d, paced at %.0f Hz, repeat %d/%d\n",
                   c.name.c_str(), c.drives, paced_hz, r + 1, o.repeats);
      out.sync_wire.push_back(run_sync_wire(o, c.drives, paced_hz, c.name == "cia402-batch", r));
    }
  }
}

}  // namespace aslpd::timing
