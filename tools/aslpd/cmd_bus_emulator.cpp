// `aslpd bus-emulator [--bitrate BPS] IFACE_A IFACE_B`: a classic CAN bus with frame time and
// arbitration between two interfaces (issue 20, docs/bus_emulator.md). vcan delivers a frame
// the moment it is sent, so no test over vcan alone can see a bus that is too full; here the
// master sits on IFACE_A, the drives on IFACE_B, and every frame crosses to the other side
// only after its exact stuffed bit time on one shared, arbitrated bus (sim/bus_emulator).
//
// Timing: arrivals are taken at the kernel's receive stamp (SO_TIMESTAMPNS: on vcan the
// moment the sender sent), so a late read does not shift the emulated bus. Deliveries are
// made at each frame's emulated end of frame: the loop sleeps to that absolute deadline
// (clock_nanosleep, CLOCK_MONOTONIC, TIMER_ABSTIME) for the last stretch, and measures how
// late it actually sent (lateness): a slow host shows in the counters, it is not silent.
//
// No allocation in the forwarding loop: the bus model's queues are allocated before it
// starts (--queue frames per side; a full queue drops and counts).
// Exit: 0 after SIGINT/SIGTERM or --duration, 2 usage, 4 an interface cannot be opened,
// 1 the stats file cannot be written.
#include <poll.h>
#include <sys/prctl.h>
#include <time.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "aslpd/sim/bus_model.hpp"
#include "aslpd/socketcan/socket.hpp"
#include "commands.hpp"

namespace aslpd::cli {

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_bus_signal(int) { g_stop = 1; }

struct EmulatorArgs {
  std::int64_t bitrate_bps = 1'000'000;
  std::string iface[2];
  std::string stats_json;
  double duration_s = 0.0;
  std::size_t queue_frames = 256;
  std::string order[2] = {"priority", "priority"};
  double spin_us = 0.0;
  bool quiet = false;
};

// Per-process figures beyond the bus model's own (what the host did with the emulated times).
struct HostCounters {
  sim::LogHistogram late;             // actual send time - emulated end of frame
  std::uint64_t late_over_frame = 0;  // later than the frame's own bit time
  std::uint64_t tx_failed[2] = {0, 0};  // frames for side s the kernel refused
  std::uint64_t rx_errors[2] = {0, 0};
  std::int64_t started_ns = 0;
  std::int64_t stopped_ns = 0;
};

std::int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t deadline_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && g_stop == 0) {
  }
}

// CLOCK_REALTIME - CLOCK_MONOTONIC, to turn the kernel's receive stamps (realtime) into the
// bus model's monotonic time. Read as mono, real, mono and kept from the tightest of `tries`
// triples: a stall between two clock reads (milliseconds in a software-emulated VM) would
// otherwise shift every arrival by that much (seen: frames delivered 200-300 us before the
// bus could have carried them).
std::int64_t realtime_offset_ns(int tries) {
  std::int64_t best_width = sim::BusModel::kIdle;
  std::int64_t best = 0;
  for (int i = 0; i < tries; ++i) {
    const std::int64_t m0 = clock_ns(CLOCK_MONOTONIC);
    const std::int64_t r = clock_ns(CLOCK_REALTIME);
    const std::int64_t m1 = clock_ns(CLOCK_MONOTONIC);
    if (m1 - m0 < best_width) {
      best_width = m1 - m0;
      best = r - (m0 + (m1 - m0) / 2);
    }
  }
  return best;
}

double us(std::int64_t ns) { return static_cast<double>(ns) / 1000.0; }

// Sends every completed frame to the other side, measuring how late it went.
void deliver(sim::BusModel& bus, socketcan::Socket* sock, HostCounters& host) {
  sim::Delivery d;
  while (bus.pop(d)) {
    const int to = 1 - d.from_side;
    const std::int64_t late_ns = clock_ns(CLOCK_MONOTONIC) - d.end_ns;
    host.late.record(late_ns);
    if (late_ns > d.end_ns - d.start_ns) ++host.late_over_frame;
    d.frame.rx_time_ns = 0;
    if (sock[to].try_send(d.frame) != socketcan::Status::kOk) ++host.tx_failed[to];
  }
}

// Reads what both sockets hold, oldest kernel stamp first, into the bus model.
void take_arrivals(sim::BusModel& bus, socketcan::Socket* sock, HostCounters& host,
                   std::int64_t real_minus_mono) {
  const std::int64_t mono = clock_ns(CLOCK_MONOTONIC);
  hal::CanFrame pending[2];
  bool have[2] = {false, false};
  std::int64_t at[2] = {0, 0};
  const auto fill = [&](int s) {
    const socketcan::Status st = sock[s].try_receive(pending[s]);
    have[s] = st == socketcan::Status::kOk;
    if (st != socketcan::Status::kOk && st != socketcan::Status::kTimeout) ++host.rx_errors[s];
    if (!have[s]) return;
    const std::int64_t stamp = pending[s].rx_time_ns;
    at[s] = stamp == 0 ? mono : stamp - real_minus_mono;
    if (at[s] > mono) at[s] = mono;  // the two clocks' offset wobbles by a few ns
  };
  fill(0);
  fill(1);
  // Bounded: under a flood, deliveries still go out between rounds.
  for (int n = 0; n < 512 && (have[0] || have[1]); ++n) {
    const int s = !have[1] || (have[0] && at[0] <= at[1]) ? 0 : 1;
    (void)bus.submit(s, pending[s], at[s]);  // refusals are counted by the model
    fill(s);
  }
}

void print_summary(std::FILE* out, const EmulatorArgs& a, const sim::BusModel& bus,
                   const HostCounters& host, bool json) {
  const sim::BusCounters& c = bus.counters();
  const double run_s = static_cast<double>(host.stopped_ns - host.started_ns) / 1e9;
  const std::int64_t span_ns = c.last_end_ns - c.first_arrival_ns;
  const double load = span_ns > 0 ? 100.0 * static_cast<double>(c.busy_ns) / static_cast<double>(span_ns) : 0.0;
  const std::uint64_t frames = c.side[0].frames_out + c.side[1].frames_out;
  const double mean_wait_us = c.frames_waited > 0 ? us(c.total_wait_ns) / static_cast<double>(c.frames_waited) : 0.0;
  if (!json) {
    std::fprintf(out,
                 "aslpd bus-emulator: stopped after %.1f s at %lld bit/s: %s->%s %llu frames, %s->%s "
                 "%llu frames; %llu bits, busy %.3f ms (%.1f %% of the traffic's span); max queue %zu "
                 "(%s %zu, %s %zu); %llu frames waited (mean %.1f us, max %.1f us); latency p50 %.1f "
                 "p99 %.1f max %.1f us; lateness p50 %.1f p99 %.1f max %.1f us (%llu later than their "
                 "own frame time); dropped (queue full) %llu/%llu, error frames %llu/%llu, invalid "
                 "%llu/%llu, send failures %llu/%llu, receive errors %llu/%llu\n",
                 run_s, static_cast<long long>(a.bitrate_bps), a.iface[0].c_str(), a.iface[1].c_str(),
                 static_cast<unsigned long long>(c.side[0].frames_out), a.iface[1].c_str(),
                 a.iface[0].c_str(), static_cast<unsigned long long>(c.side[1].frames_out),
                 static_cast<unsigned long long>(c.bits), static_cast<double>(c.busy_ns) / 1e6, load,
                 c.max_queue_depth, a.iface[0].c_str(), c.side[0].max_queue_depth, a.iface[1].c_str(),
                 c.side[1].max_queue_depth, static_cast<unsigned long long>(c.frames_waited), mean_wait_us,
                 us(c.max_wait_ns), us(c.latency.percentile_ns(0.5)), us(c.latency.percentile_ns(0.99)),
                 us(c.latency.max_ns()), us(host.late.percentile_ns(0.5)), us(host.late.percentile_ns(0.99)),
                 us(host.late.max_ns()), static_cast<unsigned long long>(host.late_over_frame),
                 static_cast<unsigned long long>(c.side[0].dropped_full),
                 static_cast<unsigned long long>(c.side[1].dropped_full),
                 static_cast<unsigned long long>(c.side[0].error_frames),
                 static_cast<unsigned long long>(c.side[1].error_frames),
                 static_cast<unsigned long long>(c.side[0].invalid), static_cast<unsigned long long>(c.side[1].invalid),
                 static_cast<unsigned long long>(host.tx_failed[1]), static_cast<unsigned long long>(host.tx_failed[0]),
                 static_cast<unsigned long long>(host.rx_errors[0]), static_cast<unsigned long long>(host.rx_errors[1]));
    return;
  }
  std::fprintf(out, "{\n  \"bitrate_bps\": %lld,\n  \"run_s\": %.3f,\n  \"frames\": %llu,\n",
               static_cast<long long>(a.bitrate_bps), run_s, static_cast<unsigned long long>(frames));
  std::fprintf(out, "  \"sides\": [\n");
  for (int s = 0; s < 2; ++s) {
    const sim::SideCounters& sc = c.side[s];
    std::fprintf(out,
                 "    {\"iface\": \"%s\", \"tx_order\": \"%s\", \"frames_in\": %llu, \"frames_out\": %llu, "
                 "\"dropped_queue_full\": %llu, \"error_frames\": %llu, \"invalid\": %llu, "
                 "\"max_queue_depth\": %zu, \"send_failures_to\": %llu, \"receive_errors\": %llu}%s\n",
                 a.iface[s].c_str(), a.order[s].c_str(), static_cast<unsigned long long>(sc.frames_in),
                 static_cast<unsigned long long>(sc.frames_out), static_cast<unsigned long long>(sc.dropped_full),
                 static_cast<unsigned long long>(sc.error_frames), static_cast<unsigned long long>(sc.invalid),
                 sc.max_queue_depth, static_cast<unsigned long long>(host.tx_failed[s]),
                 static_cast<unsigned long long>(host.rx_errors[s]), s == 0 ? "," : "");
  }
  std::fprintf(out, "  ],\n  \"bits\": %llu,\n  \"busy_ns\": %lld,\n  \"traffic_span_ns\": %lld,\n"
               "  \"load_percent\": %.2f,\n  \"max_queue_depth\": %zu,\n  \"frames_waited\": %llu,\n"
               "  \"total_wait_ns\": %lld,\n  \"max_wait_ns\": %lld,\n",
               static_cast<unsigned long long>(c.bits), static_cast<long long>(c.busy_ns),
               static_cast<long long>(span_ns), load, c.max_queue_depth,
               static_cast<unsigned long long>(c.frames_waited), static_cast<long long>(c.total_wait_ns),
               static_cast<long long>(c.max_wait_ns));
  std::fprintf(out, "  \"latency_ns\": {\"p50\": %lld, \"p99\": %lld, \"max\": %lld, \"mean\": %.0f},\n",
               static_cast<long long>(c.latency.percentile_ns(0.5)),
               static_cast<long long>(c.latency.percentile_ns(0.99)),
               static_cast<long long>(c.latency.max_ns()), c.latency.mean_ns());
  std::fprintf(out,
               "  \"lateness_ns\": {\"p50\": %lld, \"p99\": %lld, \"max\": %lld, \"mean\": %.0f, "
               "\"count\": %llu, \"later_than_own_frame_time\": %llu}\n}\n",
               static_cast<long long>(host.late.percentile_ns(0.5)),
               static_cast<long long>(host.late.percentile_ns(0.99)), static_cast<long long>(host.late.max_ns()),
               host.late.mean_ns(), static_cast<unsigned long long>(host.late.count()),
               static_cast<unsigned long long>(host.late_over_frame));
}

int run_bus_emulator(const EmulatorArgs& a) {
  for (const std::string& name : a.iface) {
    if (name.empty() || name.size() > 15) {
      std::fprintf(stderr, "aslpd bus-emulator: error: interface name '%s': must be 1..15 characters (IFNAMSIZ)\n",
                   name.c_str());
      return 2;
    }
  }
  if (a.iface[0] == a.iface[1]) {
    std::fprintf(stderr, "aslpd bus-emulator: error: both sides are %s: give two interfaces\n", a.iface[0].c_str());
    return 2;
  }
  if (a.bitrate_bps <= 0) {
    std::fprintf(stderr, "aslpd bus-emulator: error: --bitrate %lld: must be > 0 bit/s\n",
                 static_cast<long long>(a.bitrate_bps));
    return 2;
  }
  sim::BusConfig cfg{};
  cfg.bitrate_bps = a.bitrate_bps;
  cfg.queue_capacity = a.queue_frames;
  for (int s = 0; s < 2; ++s) cfg.order[s] = a.order[s] == "fifo" ? sim::TxOrder::kFifo : sim::TxOrder::kPriority;

  socketcan::Socket sock[2];
  for (int s = 0; s < 2; ++s) {
    socketcan::Options o{};
    o.receive_buffer_bytes = 1 << 20;  // a burst waits in the kernel, stamped, until read
    // Loopback on (the other sockets on the far interface are the receivers of what we
    // send), our own frames off (receive_own false): what we deliver never comes back in.
    socketcan::OpenText text{};
    if (sock[s].open(a.iface[s].c_str(), o, &text) != socketcan::Status::kOk) {
      std::fprintf(stderr, "aslpd bus-emulator: error: %s\n", text.c_str());
      return 4;
    }
  }
  std::FILE* stats = nullptr;
  if (!a.stats_json.empty()) {
    stats = std::fopen(a.stats_json.c_str(), "w");  // opened now: a bad path fails before the run
    if (stats == nullptr) {
      std::fprintf(stderr, "aslpd bus-emulator: error: cannot write %s\n", a.stats_json.c_str());
      return 1;
    }
  }
  auto bus = std::make_unique<sim::BusModel>(cfg);
  auto host = std::make_unique<HostCounters>();
  // The default 50 us timer slack would be lateness of our own making.
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  std::signal(SIGINT, on_bus_signal);
  std::signal(SIGTERM, on_bus_signal);
  host->started_ns = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t end_ns =
      a.duration_s > 0.0 ? host->started_ns + static_cast<std::int64_t>(a.duration_s * 1e9) : sim::BusModel::kIdle;
  if (!a.quiet) {
    std::fprintf(stderr, "aslpd bus-emulator: %s <-> %s at %lld bit/s (queue %zu frames per side, tx order %s/%s)\n",
                 a.iface[0].c_str(), a.iface[1].c_str(), static_cast<long long>(a.bitrate_bps), a.queue_frames,
                 a.order[0].c_str(), a.order[1].c_str());
  }
  // Within this much of a delivery the loop stops polling and sleeps to the exact deadline;
  // frames arriving meanwhile wait in the kernel with their stamps and are taken first.
  constexpr std::int64_t kFinalSleepNs = 200'000;
  const std::int64_t spin_ns = static_cast<std::int64_t>(a.spin_us * 1000.0);
  pollfd fds[2] = {{sock[0].fd(), POLLIN, 0}, {sock[1].fd(), POLLIN, 0}};
  // The offset only moves when the realtime clock is stepped or slewed: resampled each second.
  std::int64_t real_minus_mono = realtime_offset_ns(32);
  std::int64_t offset_due_ns = host->started_ns + 1'000'000'000;
  while (g_stop == 0) {
    if (clock_ns(CLOCK_MONOTONIC) > offset_due_ns) {
      real_minus_mono = realtime_offset_ns(8);
      offset_due_ns += 1'000'000'000;
    }
    // The bus is advanced to a time taken before the sockets were read: a frame that lands
    // while they are read is stamped after it, so the next round takes it at its own stamp
    // instead of clamping it to a later model time.
    std::int64_t now = clock_ns(CLOCK_MONOTONIC);
    take_arrivals(*bus, sock, *host, real_minus_mono);
    bus->advance(now);
    deliver(*bus, sock, *host);
    if (now >= end_ns) break;
    const std::int64_t next = bus->next_end_ns();
    now = clock_ns(CLOCK_MONOTONIC);
    if (next != sim::BusModel::kIdle && next - now <= kFinalSleepNs) {
      // --spin-us: the last stretch spins on the clock instead (a host whose timer wake-ups
      // are late, e.g. a software-emulated VM, at the price of a busy CPU).
      if (next - now > spin_ns) sleep_until(next - spin_ns);
      while (spin_ns > 0 && clock_ns(CLOCK_MONOTONIC) < next && g_stop == 0) {
      }
      continue;
    }
    std::int64_t wait_ns = next == sim::BusModel::kIdle ? 100'000'000 : next - kFinalSleepNs - now;
    if (end_ns - now < wait_ns) wait_ns = end_ns - now;
    if (wait_ns < 0) wait_ns = 0;
    const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000), static_cast<long>(wait_ns % 1'000'000'000)};
    (void)ppoll(fds, 2, &ts, nullptr);
  }
  host->stopped_ns = clock_ns(CLOCK_MONOTONIC);
  print_summary(stderr, a, *bus, *host, false);
  if (stats != nullptr) {
    print_summary(stats, a, *bus, *host, true);
    if (std::fclose(stats) != 0) {
      std::fprintf(stderr, "aslpd bus-emulator: error: writing %s failed\n", a.stats_json.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

void register_bus_emulator(CLI::App& app, Action& action) {
  CLI::App* cmd = app.add_subcommand(
      "bus-emulator",
      "a classic CAN bus with frame time and arbitration between two interfaces (docs/bus_emulator.md)");
  auto a = std::make_shared<EmulatorArgs>();
  cmd->add_option("--bitrate", a->bitrate_bps, "bit rate in bit/s (default 1000000)");
  cmd->add_option("iface_a", a->iface[0], "the master's side (e.g. vcan0)")->required();
  cmd->add_option("iface_b", a->iface[1], "the drives' side (e.g. vcan1)")->required();
  cmd->add_option("--stats-json", a->stats_json, "write the counters as JSON to FILE at exit");
  cmd->add_option("--duration", a->duration_s, "seconds to run (0: until SIGINT/SIGTERM)")->check(CLI::Range(0.0, 1e9));
  cmd->add_option("--queue", a->queue_frames, "frames each side may have waiting (default 256; more are dropped and counted)")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_option("--tx-order-a", a->order[0], "priority (default: lowest id of the side goes first) or fifo (oldest first)")
      ->check(CLI::IsMember({"priority", "fifo"}));
  cmd->add_option("--tx-order-b", a->order[1], "the same for the second side")->check(CLI::IsMember({"priority", "fifo"}));
  cmd->add_option("--spin-us", a->spin_us,
                  "busy-wait the last N us before each delivery instead of sleeping (default 0: sleep)")
      ->check(CLI::Range(0.0, 200.0));
  cmd->add_flag("--quiet", a->quiet, "print only the final counters");
  cmd->callback([&action, a] { action = [a] { return run_bus_emulator(*a); }; });
}

}  // namespace aslpd::cli
