// `aslpd plant`: the virtual plant process. Serves the sim protocol
// (docs/sim-protocol.md), or with `--protocol cia402` emulates CiA 402 drives
// (docs/cia402.md), on a CAN interface until SIGINT/SIGTERM, stepping the
// selected sim/ model exactly one period per torque command (lockstep), and
// logs what it rejected. With `--clock wall` the virtual drives' arm lives in real time
// instead (sim/virtual_drives, "Wall-clock mode"): a late cycle, a dead master or a falling
// arm shows, and the falls are printed at exit. Exit: 0 after a signal, 4 when the interface cannot
// be opened, 1 on an I/O error (sim protocol). The virtual drives outlive their bus
// going away (`ip link set vcan0 down`), as real drives do: frames they cannot send
// are dropped and counted, and their wall-clock watchdogs keep running.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <memory>
#include <map>
#include <string>
#include <vector>

#include "aslpd/hal/sim_socket.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "aslpd/socketcan/socket.hpp"
#include "aslpd/socketcan/socket_can_bus.hpp"
#include "aslpd/sim/plant_server.hpp"
#include "commands.hpp"

namespace aslpd::cli {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

struct PlantArgs {
  std::string iface = "vcan0";
  std::string robot;  // empty: whatever the controller selects
  double disturbance = 0.0;
  bool pin_disturbance = false;
  bool quiet = false;
  // --protocol cia402: virtual drives, one per joint of the serial arm.
  std::string protocol = "sim";
  std::vector<int> nodes{1, 2};
  std::uint32_t rated_torque_mNm = 200000;
  std::uint32_t encoder_increments = 1048576;
  double velocity_units_per_rev_s = 1048576.0;
  std::string fault = "none";
  int fault_node = 0;
  std::uint64_t fault_step = 0;
  int fault_sdo_index = 0;
  int fault_emcy = 0x2310;
  double fault_sdo_delay_ms = 800.0;
  std::int32_t fault_jump_increments = 1 << 19;
  std::string personality = "standard";
  int personality_node = 0;  // 0: every node
  std::string clock = "sync";   // cia402: what advances the arm (sync: one period per SYNC)
  double wall_step_us = 100.0;  // cia402 --clock wall: the internal step
  double brake_engage_s = 0.05; // cia402 --clock wall: the brake grips this long after its command
};

// "standard, minimal-pdos, ..." for the CLI's messages.
std::string personality_names() {
  std::string s;
  for (sim::Personality p : sim::kPersonalities) {
    if (!s.empty()) s += ", ";
    s += sim::to_string(p);
  }
  return s;
}

// --clock wall: the instant a frame reached the bus side (its kernel receive stamp,
// CLOCK_REALTIME, moved onto CLOCK_MONOTONIC), not when this process got round to reading it:
// a real drive latches a SYNC in hardware, so a plant process the scheduler left waiting must
// not sample the arm later than the SYNC (the TPDO still leaves late, as it would).
// Clamped to [now - 1 s, now]; no stamp: now.
std::int64_t g_max_arrival_age_ns = 0;  // reported at exit: how late frames were read
std::int64_t arrival_ns(const hal::CanFrame& f, std::int64_t now_mono_ns) {
  if (f.rx_time_ns <= 0) return now_mono_ns;
  struct timespec rt {};
  clock_gettime(CLOCK_REALTIME, &rt);
  const std::int64_t now_real_ns = static_cast<std::int64_t>(rt.tv_sec) * 1'000'000'000 + rt.tv_nsec;
  std::int64_t age_ns = now_real_ns - f.rx_time_ns;
  if (age_ns < 0) age_ns = 0;
  if (age_ns > 1'000'000'000) age_ns = 1'000'000'000;
  if (age_ns > g_max_arrival_age_ns) g_max_arrival_age_ns = age_ns;
  return now_mono_ns - age_ns;
}

// Virtual CiA 402 drives on `iface` (classic frames). Physics slaved to SYNC (or, --clock
// wall, integrated on CLOCK_MONOTONIC, caught up at every frame and wake-up); watchdogs on
// CLOCK_MONOTONIC. Wakes at least every 2 ms to run them.
int run_cia402(const PlantArgs& a) {
  sim::Personality personality = sim::Personality::kStandard;
  if (!sim::personality_from_string(a.personality.c_str(), personality)) {
    std::fprintf(stderr, "aslpd plant: error: --personality %s: unknown (one of: %s)\n",
                 a.personality.c_str(), personality_names().c_str());
    return 2;
  }
  socketcan::Socket sock;
  socketcan::Options o{};
  o.receive_buffer_bytes = 1 << 20;
  socketcan::OpenText text{};
  if (sock.open(a.iface.c_str(), o, &text) != socketcan::Status::kOk) {
    std::fprintf(stderr, "aslpd plant: error: %s\n", text.c_str());
    return 4;
  }
  sim::VirtualDrivesConfig vc{};
  if (a.nodes.empty() || a.nodes.size() > static_cast<std::size_t>(sim::kMaxVirtualDrives)) {
    std::fprintf(stderr, "aslpd plant: error: --nodes takes 1..%d node ids (one per joint)\n",
                 sim::kMaxVirtualDrives);
    return 2;
  }
  vc.count = static_cast<int>(a.nodes.size());
  bool personality_node_found = a.personality_node == 0;
  for (int i = 0; i < vc.count; ++i) {
    const int id = a.nodes[static_cast<std::size_t>(i)];
    if (id < 1 || id > 127) {
      std::fprintf(stderr, "aslpd plant: error: node id %d outside 1..127\n", id);
      return 2;
    }
    vc.drive[i].node_id = static_cast<std::uint8_t>(id);
    vc.drive[i].rated_torque_mNm = a.rated_torque_mNm;
    vc.drive[i].encoder_increments = a.encoder_increments;
    vc.drive[i].velocity_units_per_rev_s = a.velocity_units_per_rev_s;
    vc.drive[i].brake_engage_s = a.brake_engage_s;
    if (a.personality_node == 0 || a.personality_node == id) {
      vc.drive[i].personality = personality;
      personality_node_found = true;
    }
  }
  if (!personality_node_found) {
    std::fprintf(stderr, "aslpd plant: error: --personality-node %d is not one of --nodes\n", a.personality_node);
    return 2;
  }
  vc.disturbance = a.pin_disturbance ? a.disturbance : 1.0;
  vc.clock = a.clock == "wall" ? sim::PlantClock::kWall : sim::PlantClock::kSync;
  vc.wall_step_ns = static_cast<std::int64_t>(a.wall_step_us * 1e3);
  const std::map<std::string, sim::InjectedFault> kinds{
      {"none", sim::InjectedFault::kNone},           {"fault", sim::InjectedFault::kFault},
      {"silent-tpdo", sim::InjectedFault::kSilentTpdo}, {"silent-heartbeat", sim::InjectedFault::kSilentHeartbeat},
      {"sdo-abort", sim::InjectedFault::kSdoAbort},     {"slow-sdo", sim::InjectedFault::kSlowSdo},
      {"absurd-tpdo", sim::InjectedFault::kAbsurdTpdo}};
  vc.fault.kind = kinds.at(a.fault);
  vc.fault.node = static_cast<std::uint8_t>(a.fault_node);
  vc.fault.at_step = a.fault_step;
  vc.fault.sdo_index = static_cast<std::uint16_t>(a.fault_sdo_index);
  vc.fault.emcy_code = static_cast<std::uint16_t>(a.fault_emcy);
  vc.fault.sdo_delay_ns = static_cast<std::int64_t>(a.fault_sdo_delay_ms * 1e6);
  vc.fault.position_jump = a.fault_jump_increments;
  sim::VirtualDrives drives(vc);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!a.quiet) {
    char who[32] = "all nodes";
    if (a.personality_node != 0) std::snprintf(who, sizeof who, "node %d", a.personality_node);
    std::fprintf(stderr, "aslpd plant: %d virtual CiA 402 drive(s) on %s (fault: %s; personality: %s, %s; clock: %s)\n",
                 vc.count, a.iface.c_str(), a.fault.c_str(), sim::to_string(personality), who,
                 sim::to_string(vc.clock));
  }
  hal::CanFrame in{};
  sim::CanFrame out[sim::VirtualDrives::kMaxOut];
  // Frames that could not go (interface down, queue full) are dropped and counted, the
  // first of each outage logged: a drive does not die with its bus.
  std::uint64_t dropped = 0;
  bool outage = false;
  const auto send_all = [&](int n) {
    for (int i = 0; i < n; ++i) {
      const socketcan::Status st = sock.send(out[i], sock.ops().monotonic_ns() + 100'000'000);
      if (st == socketcan::Status::kOk) {
        if (outage && !a.quiet) std::fprintf(stderr, "aslpd plant: %s: sending again\n", a.iface.c_str());
        outage = false;
        continue;
      }
      ++dropped;
      if (!outage && !a.quiet) {
        std::fprintf(stderr, "aslpd plant: %s: send failed (%s): frames dropped until it works\n",
                     a.iface.c_str(), socketcan::to_string(st));
      }
      outage = true;
    }
    return true;
  };
  if (!send_all(drives.boot(sock.ops().monotonic_ns(), out)) || dropped > 0) {
    std::fprintf(stderr, "aslpd plant: error: send failed on %s\n", a.iface.c_str());
    return 1;
  }
  sim::DriveState last[sim::kMaxVirtualDrives]{};
  for (int i = 0; i < vc.count; ++i) last[i] = drives.state(i);
  while (g_stop == 0) {
    const socketcan::Status r = sock.receive(in, sock.ops().monotonic_ns() + 2'000'000);
    std::int64_t now = sock.ops().monotonic_ns();
    if (r == socketcan::Status::kOk && !in.is_error()) {
      // --clock wall: the frame at its arrival, and the watchdogs polled at that instant too,
      // not at the (later) read: after a scheduling gap the frames queued meanwhile (the
      // master's heartbeats, RPDOs) are taken in order before a timer may call them missing.
      if (vc.clock == sim::PlantClock::kWall) now = arrival_ns(in, now);
      send_all(drives.handle(in, now, out));
    } else if (r != socketcan::Status::kOk && r != socketcan::Status::kTimeout) {
      // Interface down (ENETDOWN) or another receive error: the watchdogs keep running.
      if (!outage && !a.quiet) {
        std::fprintf(stderr, "aslpd plant: %s: receive failed (%s)\n", a.iface.c_str(), socketcan::to_string(r));
      }
      outage = true;
      struct timespec ts {0, 2'000'000};
      nanosleep(&ts, nullptr);
    }
    send_all(drives.poll(now, out));
    for (int i = 0; i < vc.count; ++i) {
      if (drives.state(i) != last[i]) {
        last[i] = drives.state(i);
        if (!a.quiet) {
          std::fprintf(stderr, "aslpd plant: node %d: %s (after %llu steps; last EMCY 0x%04X)\n",
                       a.nodes[static_cast<std::size_t>(i)], sim::to_string(last[i]),
                       static_cast<unsigned long long>(drives.counters().steps),
                       static_cast<unsigned>(drives.last_emcy(i)));
        }
      }
    }
  }
  const auto& c = drives.counters();
  std::fprintf(stderr,
               "aslpd plant: stopped: %llu SYNCs, %llu steps, %llu resets, %llu RPDOs (%llu wrong "
               "length), %llu TPDOs, %llu SDO (%llu aborted), %llu EMCY, %llu heartbeat and %llu "
               "RPDO timeouts, %llu malformed, %llu SDO replies delayed, %llu frames not sent\n",
               static_cast<unsigned long long>(c.syncs), static_cast<unsigned long long>(c.steps),
               static_cast<unsigned long long>(c.resets), static_cast<unsigned long long>(c.rpdos),
               static_cast<unsigned long long>(c.rpdo_length_errors),
               static_cast<unsigned long long>(c.tpdos_sent), static_cast<unsigned long long>(c.sdo_requests),
               static_cast<unsigned long long>(c.sdo_aborts), static_cast<unsigned long long>(c.emcys_sent),
               static_cast<unsigned long long>(c.heartbeat_timeouts),
               static_cast<unsigned long long>(c.rpdo_timeouts), static_cast<unsigned long long>(c.malformed),
               static_cast<unsigned long long>(c.sdo_delayed), static_cast<unsigned long long>(dropped));
  if (vc.clock == sim::PlantClock::kWall) {
    // What the arm did (sim/virtual_drives counters; tests/hil/test_hil_wall_clock.cpp reads
    // these lines), and whether the plant kept up with the wall clock.
    std::fprintf(stderr,
                 "aslpd plant: wall clock: %llu steps of %lld us, %llu catch-up overruns, max lag "
                 "%.3f ms (%.3f ms at a SYNC), %llu torque ramps; frames read up to %.3f ms after "
                 "their arrival\n",
                 static_cast<unsigned long long>(c.wall_steps),
                 static_cast<long long>(vc.wall_step_ns / 1000),
                 static_cast<unsigned long long>(c.wall_overruns), static_cast<double>(c.wall_lag_max_ns) * 1e-6,
                 static_cast<double>(c.wall_sync_lag_max_ns) * 1e-6,
                 static_cast<unsigned long long>(c.torque_ramps),
                 static_cast<double>(g_max_arrival_age_ns) * 1e-6);
    for (int i = 0; i < vc.count; ++i) {
      std::fprintf(stderr,
                   "aslpd plant: node %d: %u stops, largest fall %.6f rad, stop to standstill %.4f s%s\n",
                   a.nodes[static_cast<std::size_t>(i)], static_cast<unsigned>(c.stops[i]),
                   c.stop_fall_max_rad[i], c.stop_standstill_max_s[i],
                   c.stop_moving[i] ? " (last stop: still moving)" : "");
    }
  }
  return 0;
}

void log_counters(const sim::PlantServerCounters& c, const char* when) {
  std::fprintf(stderr,
               "aslpd plant: %s: %u ticks stepped, %u resets, %u holds; rejected: %u length, %u "
               "unknown, %u stale, %u joint count, %u before select/reset; %u selects refused, %u "
               "foreign\n",
               when, c.ticks_stepped, c.resets, c.holds, c.rejected_length, c.rejected_unknown,
               c.rejected_stale, c.rejected_joints, c.rejected_not_selected, c.selects_refused,
               c.foreign);
}

int run_plant(const PlantArgs& a) {
  if (a.protocol == "cia402") return run_cia402(a);
  socketcan::SocketCanBus io;
  socketcan::OpenText text{};
  if (io.open(a.iface.c_str(), hal::sim_socket_options(hal::SimSide::kPlant), &text) !=
      socketcan::Status::kOk) {
    std::fprintf(stderr, "aslpd plant: error: %s\n", text.c_str());
    return 4;
  }
  sim::PlantServer server;
  if (a.robot == "serial") server.pin_robot(simproto::Robot::kSerialArm);
  if (a.robot == "fivebar") server.pin_robot(simproto::Robot::kFiveBar);
  if (a.pin_disturbance) server.pin_disturbance(a.disturbance);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!a.quiet) {
    std::fprintf(stderr, "aslpd plant: serving on %s (robot %s)\n", a.iface.c_str(),
                 a.robot.empty() ? "as selected" : a.robot.c_str());
  }
  hal::CanFrame in{};
  hal::CanFrame out[sim::PlantServer::kMaxReplies];
  std::uint32_t logged_rejects = 0;
  std::int64_t next_log_ns = io.now_ns() + 5'000'000'000;
  while (g_stop == 0) {
    // Wake at least every 100 ms to notice a signal.
    const hal::BusResult r = io.receive(in, io.now_ns() + 100'000'000);
    if (r != hal::BusResult::kOk && r != hal::BusResult::kTimeout) {
      std::fprintf(stderr, "aslpd plant: error: receive failed on %s\n", a.iface.c_str());
      return 1;
    }
    if (r == hal::BusResult::kOk) {
      const std::uint32_t before = server.counters().rejected_total();
      const int n = server.handle(in, out);
      for (int i = 0; i < n; ++i) {
        if (io.send(out[i], io.now_ns() + 100'000'000) != hal::BusResult::kOk) {
          std::fprintf(stderr, "aslpd plant: error: send failed on %s\n", a.iface.c_str());
          return 1;
        }
      }
      // The first rejections one by one (what and why), then periodic totals.
      if (server.counters().rejected_total() != before && logged_rejects < 10 && !a.quiet) {
        ++logged_rejects;
        std::fprintf(stderr, "aslpd plant: rejected frame id 0x%03X len %u%s\n",
                     static_cast<unsigned>(in.id), static_cast<unsigned>(in.len),
                     logged_rejects == 10 ? " (further rejections: totals only)" : "");
      }
    }
    if (!a.quiet && io.now_ns() > next_log_ns) {
      next_log_ns = io.now_ns() + 5'000'000'000;
      if (server.counters().rejected_total() > 0) log_counters(server.counters(), "so far");
    }
  }
  log_counters(server.counters(), "stopped");
  return 0;
}

}  // namespace

void register_plant(CLI::App& app, Action& action) {
  CLI::App* plant = app.add_subcommand(
      "plant", "virtual plant process: serve the sim protocol on a CAN interface until a signal");
  auto a = std::make_shared<PlantArgs>();
  plant->add_option("--iface", a->iface, "CAN interface (e.g. vcan0)");
  plant->add_option("--robot", a->robot, "serve only this robot (default: as selected)")
      ->check(CLI::IsMember({"serial", "fivebar"}));
  auto* dist = plant->add_option("--disturbance", a->disturbance,
                                 "serve only this disturbance level a (default: as selected)");
  plant->add_flag("--quiet", a->quiet, "log only the final counters");
  plant->add_option("--protocol", a->protocol, "sim (default) or cia402 (virtual CiA 402 drives)")
      ->check(CLI::IsMember({"sim", "cia402"}));
  plant->add_option("--nodes", a->nodes, "cia402: node ids, one per joint (default 1,2)")->delimiter(',');
  plant->add_option("--rated-torque-mNm", a->rated_torque_mNm, "cia402: 0x6076 of every drive");
  plant->add_option("--encoder-increments", a->encoder_increments, "cia402: 0x608F:1 (per motor rev)");
  plant->add_option("--velocity-units-per-rev-s", a->velocity_units_per_rev_s,
                    "cia402: 0x606C units per motor rev/s (increments/s: = encoder; rpm: 60)");
  plant->add_option("--fault", a->fault, "cia402: inject a fault")
      ->check(CLI::IsMember({"none", "fault", "silent-tpdo", "silent-heartbeat", "sdo-abort",
                             "slow-sdo", "absurd-tpdo"}));
  plant->add_option("--fault-node", a->fault_node, "cia402: node the fault hits");
  plant->add_option("--fault-step", a->fault_step, "cia402: plant steps (all iterations) before the fault");
  plant->add_option("--fault-sdo-index", a->fault_sdo_index, "cia402 sdo-abort / slow-sdo: the object (sdo-abort: whose writes abort)");
  plant->add_option("--fault-emcy", a->fault_emcy, "cia402 fault: EMCY error code (default 0x2310)");
  plant->add_option("--fault-sdo-delay-ms", a->fault_sdo_delay_ms,
                    "cia402 slow-sdo: delay of each SDO reply to --fault-sdo-index (0: every object)")
      ->check(CLI::Range(0.0, 60000.0));
  plant->add_option("--fault-jump-increments", a->fault_jump_increments,
                    "cia402 absurd-tpdo: added to 0x6064 in one TPDO at --fault-step (default 2^19)");
  plant->add_option("--personality", a->personality,
                    "cia402: behaviour of a real drive (docs/cia402.md): " + personality_names());
  plant->add_option("--personality-node", a->personality_node,
                    "cia402: only this node gets --personality, the others standard (default: all)");
  plant->add_option("--clock", a->clock,
                    "cia402: sync (default: the arm advances one period per SYNC, frozen on a stop) "
                    "or wall (the arm lives in real time: falls, late cycles, dead masters show)")
      ->check(CLI::IsMember({"sync", "wall"}));
  plant->add_option("--wall-step-us", a->wall_step_us, "cia402 --clock wall: internal integration step (default 100)")
      ->check(CLI::Range(1.0, 100.0));
  plant->add_option("--brake-engage-s", a->brake_engage_s,
                    "cia402 --clock wall: holding brake engage time after its command (default 0.05)")
      ->check(CLI::Range(0.0, 2.0));
  plant->callback([&action, a, dist] {
    a->pin_disturbance = dist->count() > 0;
    action = [a] { return run_plant(*a); };
  });
}

}  // namespace aslpd::cli
