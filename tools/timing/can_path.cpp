#include "can_path.hpp"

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
#include "serial_study.hpp"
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

// The controller and reference of the loop for `joints` joints: the paper's
// serial-arm law and q_d = (sin 3t, cos 3t) per pair of joints (one arm per pair).
struct LoopRig {
  SinusoidReference reference;
  std::vector<double> store;
  AslPdController controller;
  TickExecutive exec;

  std::string build(int joints, double rate_hz, std::size_t ticks) {
    const SinusoidReference::Joint pair[2] = {{1.0, 3.0, 0.0, 0.0},
                                              {1.0, 3.0, std::numbers::pi / 2.0, 0.0}};
    SinusoidReference::Joint j[kMaxJoints]{};
    for (int i = 0; i < joints; ++i) j[i] = pair[i % 2];
    reference.configure(j, joints, static_cast<double>(ticks) / rate_hz);
    const ControllerConfig two = tools::paper_serial_controller(1.0 / rate_hz, true);
    ControllerConfig c = two;
    c.joints = joints;
    c.kp0.resize(joints);
    c.kd0.resize(joints);
    for (int i = 0; i < joints; ++i) {
      c.kp0(i) = two.kp0(i % 2);
      c.kd0(i) = two.kd0(i % 2);
      c.limits[i] = two.limits[i % 2];
    }
    store.assign(FeedforwardStore::required_doubles(ticks, joints, 2), 0.0);
    if (const Code e = controller.configure(c, store, ticks); !ok(e))
      return std::string("controller: ") + to_string(e);
    return "";
  }
};

// The virtual drives' side: ceil(n/2) serial arms of two nodes each, on one
// socket opened as the drives open theirs (SocketCanBus, all frames), served
// from a thread like `aslpd plant --protocol cia402` serves them.
class DrivesThread {
 public:
  std::string start(const char* iface, int drives) {
    socketcan::OpenText text{};
    if (bus_.open(iface, cia402::socket_options(cia402::SocketSide::kAll), &text) != socketcan::Status::kOk) {
      return std::string("open ") + iface + ": " + text.c_str();
    }
    for (int first = 0; first < drives; first += sim::kMaxVirtualDrives) {
      sim::VirtualDrivesConfig vc{};
      vc.count = std::min(sim::kMaxVirtualDrives, drives - first);
      for (int i = 0; i < vc.count; ++i)
        vc.drive[i].node_id = static_cast<std::uint8_t>(first + i + 1);
      sets_.push_back(std::make_unique<sim::VirtualDrives>(vc));
    }
    thread_ = std::thread([this] { serve(); });
    return "";
  }
  // Returns "" or why the drives' side failed.
  std::string stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    return failed_.load() ? "the virtual drives' socket failed" : "";
  }
  ~DrivesThread() { (void)stop(); }

 private:
  bool send_all(const sim::CanFrame* f, int n) {
    for (int i = 0; i < n; ++i) {
      if (bus_.send(f[i], bus_.now_ns() + 100'000'000) != hal::BusResult::kOk) return false;
    }
    return true;
  }
  void serve() {
    sim::CanFrame out[sim::VirtualDrives::kMaxOut];
    for (auto& s : sets_) {
      if (!send_all(out, s->boot(bus_.now_ns(), out))) failed_.store(true);
    }
    hal::CanFrame in{};
    while (!stop_.load(std::memory_order_relaxed) && !failed_.load()) {
      const hal::BusResult r = bus_.receive(in, bus_.now_ns() + 2'000'000);
      const std::int64_t now = bus_.now_ns();
      for (auto& s : sets_) {
        if (r == hal::BusResult::kOk && !send_all(out, s->handle(in, now, out)))
          failed_.store(true);
        if (!send_all(out, s->poll(now, out))) failed_.store(true);
      }
      if (r != hal::BusResult::kOk && r != hal::BusResult::kTimeout) failed_.store(true);
    }
  }

  socketcan::SocketCanBus bus_;
  std::vector<std::unique_ptr<sim::VirtualDrives>> sets_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> failed_{false};
  std::thread thread_;
};

std::string fault_text(const cia402::Cia402Hal& hal) {
  char t[256];
  return cia402::format_fault(hal.fault(), t, sizeof t);
}

// One run of ours over CiA 402: bring-up (not timed), then cycles + 1 ticks.
std::string cia402_ours(const CanOptions& o, int drives, double rate_hz, CycleStats& out) {
  DrivesThread plant;
  if (std::string e = plant.start(o.iface.c_str(), drives); !e.empty()) return e;
  const cia402::Cia402Config cfg = timing_cia402_config(drives);
  socketcan::SocketCanBus bus;
  socketcan::OpenText text{};
  if (bus.open(o.iface.c_str(), cia402::socket_options(cia402::SocketSide::kMaster), &text) !=
      socketcan::Status::kOk) {
    return std::string("open ") + o.iface + ": " + text.c_str();
  }
  auto hal = std::make_unique<cia402::Cia402Hal>(bus, cfg);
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
  const IterationReport r = rig.exec.run_iteration(0, &stamps);
  (void)hal->deactivate();
  const std::string drives_err = plant.stop();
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
  for (const int n : o.drive_counts) {
    const cia402::Cia402Config cfg = timing_cia402_config(n);
    CanCase c{};
    c.name = "cia402";
    c.drives = n;
    c.plant_rate_hz = cia402_plant_rate_hz(cfg, o.rate_hz);
    c.has_bus = true;
    c.bus = cia402_bus_figures(cfg, o.rate_hz);
    c.frames = "per cycle: " + std::to_string(n) + " x RPDO1 (4 B) + SYNC (0 B) out, " +
               std::to_string(n) + " x TPDO1 (8 B) in" +
               (cfg.statusword_cyclic ? " + TPDO2 (2 B)" : "") + "; heartbeats every " +
               std::to_string(std::lround(cfg.master_heartbeat_period_s * 1e3)) +
               " ms (ours only); floor: the same cyclic frames, echo thread";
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
        const std::string e = c.name == "lockstep"
                                  ? lockstep_ours(o, run.ours)
                                  : cia402_ours(o, c.drives, c.plant_rate_hz, run.ours);
        if (!e.empty() && run.error.empty()) run.error = "ours: " + e;
      };
      const auto floor = [&] {
        const std::string e = c.name == "lockstep"
                                  ? bench::sim_lockstep_floor(o.iface.c_str(), 2, floor_ns)
                                  : bench::cia402_floor(o.iface.c_str(), c.drives, floor_ns);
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
  }
}

}  // namespace aslpd::timing
