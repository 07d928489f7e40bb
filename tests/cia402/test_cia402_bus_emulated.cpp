// Issue 20's HIL scenario 5 in memory, deterministic: six drives at 1 kHz on one emulated
// 1 Mbit/s classic CAN bus (EmulatedBus: sim::BusModel's exact stuffed frame times,
// arbitration and queueing, on a simulated clock). configure() refuses it (kConfigBusLoad,
// the check users get); with the test-only override (bus_load_unchecked_for_test) the master
// runs it, and what the overload costs is counted, not silent: the bus model shows the
// queueing, the master the stale cycles and the late TPDOs, exactly as many as the bus
// model's own end-of-frame times say missed the TPDO window. The control: two drives at
// 1 kHz through the same EmulatedBus run clean (the emulation itself makes no cycle fail).
// And a gap it shows: with a window wide enough for the TPDO1s the overload is silent in the
// master's counters until its TX queue is full (WideWindowOverloadIsSilentUntilTheTxQueueFills).
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/sim/bus_model.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "emulated_bus.hpp"
#include "rig.hpp"
#include "serial_study.hpp"

namespace aslpd::cia402 {
namespace {

constexpr double kPeriod_s = 1e-3;  // 1 kHz
constexpr std::int64_t kPeriodNs = 1'000'000;
constexpr std::int64_t kBitrate = 1'000'000;  // 1 Mbit/s
constexpr std::uint32_t kSync = 0x080;

sim::VirtualDrivesConfig drives(int n) {
  sim::VirtualDrivesConfig vc{};
  vc.count = n;
  for (int i = 0; i < n; ++i) vc.drive[i].node_id = static_cast<std::uint8_t>(i + 1);
  return vc;
}

// The paper's drives (as the twelve-node test), n of them, in the real-time cycle.
Cia402Config master(int n) {
  Cia402Config cfg = tools::paper_cia402_config();
  cfg.drives = n;
  for (int d = 1; d < n; ++d) {
    cfg.drive[d] = cfg.drive[0];
    cfg.drive[d].node_id = static_cast<std::uint8_t>(d + 1);
  }
  cfg.rpdo_timeout_s = 0.5;
  cfg.tpdo_timeout_s = 0.25;
  cfg.master_heartbeat_timeout_s = 1.0;
  for (int d = 0; d < n; ++d) cfg.drive[d].heartbeat_timeout_s = 1.0;
  cfg.lockstep_tpdo_wait = false;  // the real-time cycle: the TPDO window (0.5 period)
  cfg.bitrate_bps = static_cast<double>(kBitrate);
  return cfg;
}

// One iteration's run as the paced executive does it: wake at the absolute deadline of tick
// k, read_state(k), and write_torque(k) only for a fresh sample (a stale one is refused: no
// command computed from it, so no RPDOs that cycle).
struct RunResult {
  int ticks = 0;          // read_state calls that returned kOk
  int stale_samples = 0;  // of those, sample_tick < k
  Code last = Code::kOk;  // the first non-kOk read_state result (kOk: none)
  Tick failed_at = -1;
};

RunResult run(Cia402Hal& hal, testing::EmulatedBus& bus, int n, int ticks) {
  RunResult r{};
  const JointVector torque = JointVector::Zero(n);
  const std::int64_t t0 = bus.time_ns();
  hal::JointState s{};
  for (Tick k = 0; k < ticks; ++k) {
    const std::int64_t deadline = t0 + k * kPeriodNs;
    if (bus.time_ns() < deadline) bus.advance(deadline - bus.time_ns());
    const Code c = hal.read_state(k, s);
    if (c != Code::kOk) {
      r.last = c;
      r.failed_at = k;
      return r;
    }
    ++r.ticks;
    if (s.sample_tick < k) {
      ++r.stale_samples;
      continue;
    }
    const Code w = hal.write_torque(k, torque);
    if (w != Code::kOk) {
      r.last = w;
      r.failed_at = k;
      return r;
    }
  }
  return r;
}

// What the bus model saw of the cycles from deliveries()[mark] on: per SYNC, its arrival
// (= the master's SYNC stamp) and the TPDO1s (0x180 + node) the drives offered at its end of
// frame; a TPDO1 whose end of frame is after SYNC + window missed the window.
struct BusCycles {
  int syncs = 0;
  std::uint64_t tpdo_late = 0;       // TPDO1s not delivered within their window
  int min_sync_tpdo_bits = 1 << 30;  // SYNC + every TPDO1 of one SYNC, bits on the wire
  std::int64_t max_wait_ns = 0;      // start - arrival, any frame of the run
  std::uint64_t waited = 0;          // frames that started later than they arrived
  int max_depth = 0;                 // frames offered and not yet ended at one SOF (both sides)
};

BusCycles bus_cycles(const testing::EmulatedBus& bus, std::size_t mark, int n,
                     std::int64_t window_ns) {
  BusCycles b{};
  const auto& all = bus.deliveries();
  for (std::size_t i = mark; i < all.size(); ++i) {
    const sim::Delivery& d = all[i];
    if (d.start_ns > d.arrival_ns) ++b.waited;
    if (d.start_ns - d.arrival_ns > b.max_wait_ns) b.max_wait_ns = d.start_ns - d.arrival_ns;
    int depth = 0;
    for (std::size_t j = mark; j < all.size(); ++j) {
      if (all[j].arrival_ns <= d.start_ns && all[j].end_ns > d.start_ns) ++depth;
    }
    if (depth > b.max_depth) b.max_depth = depth;
    if (d.from_side != testing::EmulatedBus::kMaster || d.frame.id != kSync) continue;
    ++b.syncs;
    int in_time = 0;
    int bits = d.bits;
    for (std::size_t j = i + 1; j < all.size(); ++j) {
      const sim::Delivery& t = all[j];
      if (t.from_side != testing::EmulatedBus::kDrives || t.arrival_ns != d.end_ns) continue;
      if (t.frame.id <= 0x180u || t.frame.id > 0x180u + static_cast<std::uint32_t>(n)) continue;
      bits += t.bits;
      if (t.end_ns <= d.arrival_ns + window_ns) ++in_time;
    }
    // A TPDO1 still queued at the end of the run counts as missing, as the master sees it.
    b.tpdo_late += static_cast<std::uint64_t>(n - in_time);
    if (bits < b.min_sync_tpdo_bits) b.min_sync_tpdo_bits = bits;
  }
  return b;
}

constexpr int kOverloaded = 6;

// (a) The check users get: six drives at 1 kHz on 1 Mbit/s are refused at configure().
TEST(Cia402BusEmulated, SixDrivesAt1kHzAreRefusedAtConfigure) {
  sim::VirtualDrives vd(drives(kOverloaded));
  testing::EmulatedBus bus(vd, kBitrate);
  const Cia402Config cfg = master(kOverloaded);
  Cia402Hal hal(bus, cfg);
  EXPECT_EQ(hal.configure(kPeriod_s), Code::kConfigLimitInvalid);
  EXPECT_EQ(hal.fault().error, Error::kConfigBusLoad) << testing::text(hal.fault());
  EXPECT_GT(hal.fault().value, cfg.max_bus_load);
  EXPECT_GT(hal.fault().value, 1.0);  // not merely above the budget: more than the bus
  EXPECT_DOUBLE_EQ(hal.fault().limit, cfg.max_bus_load);
  std::printf("6 drives at 1 kHz, 1 Mbit/s: configure refused: load %.3f (%d bits per cycle, "
              "budget bus_load), max_bus_load %.2f: %s\n",
              hal.fault().value, hal.bus_load().bits_per_cycle, cfg.max_bus_load,
              testing::text(hal.fault()).c_str());
  EXPECT_EQ(bus.model().counters().side[0].frames_in, 0u) << "configure sends nothing";
}

struct Overloaded {
  std::unique_ptr<sim::VirtualDrives> vd = std::make_unique<sim::VirtualDrives>(drives(kOverloaded));
  std::unique_ptr<testing::EmulatedBus> bus = std::make_unique<testing::EmulatedBus>(*vd, kBitrate);
};

void bring_up(Cia402Hal& hal, int n) {
  ASSERT_EQ(hal.configure(kPeriod_s), Code::kOk) << testing::text(hal.fault());
  ASSERT_EQ(hal.activate(), Code::kOk) << testing::text(hal.fault());
  JointVector q0 = JointVector::Zero(n), v0 = JointVector::Zero(n);
  if (n >= 2) q0(1) = 1.0;
  ASSERT_EQ(hal.prepare_iteration(q0, v0), Code::kOk) << testing::text(hal.fault());
}

// (b) With the override the overloaded bus runs, and its cost is counted: every cycle's
// SYNC + TPDO1s need more bits than the window holds, so the bus model's frames queue, the
// last drives' TPDO1s end after the window, and the master counts exactly those as late
// (stale cycles, stale samples handed back), never a silent sample.
TEST(Cia402BusEmulated, WithTheTestOverrideTheQueueingAndMissedWindowsAreCounted) {
  Overloaded o;
  Cia402Config cfg = master(kOverloaded);
  cfg.bus_load_unchecked_for_test = true;
  cfg.stale_limit_cycles = 1000;  // count them all; the default limit: the next test
  Cia402Hal hal(*o.bus, cfg);
  bring_up(hal, kOverloaded);
  if (HasFatalFailure()) return;
  EXPECT_GT(hal.bus_load().load, 1.0) << "the load computed and kept, not refused";
  const sim::BusCounters c0 = o.bus->model().counters();
  const std::size_t mark = o.bus->deliveries().size();
  const std::int64_t t_start = o.bus->time_ns();
  constexpr int kTicks = 20;
  const RunResult r = run(hal, *o.bus, kOverloaded, kTicks);
  ASSERT_EQ(r.last, Code::kOk) << r.failed_at << ": " << testing::text(hal.fault());
  ASSERT_EQ(r.ticks, kTicks);
  // To the next deadline: the last cycle's late TPDO1s end on the bus (the master, stale at
  // its window, does not read them), so the bus model holds kTicks whole cycles.
  o.bus->advance(t_start + kTicks * kPeriodNs - o.bus->time_ns());
  const sim::BusCounters& c1 = o.bus->model().counters();
  const Cia402Counters& m = hal.counters();
  const std::int64_t window_ns = kPeriodNs / 2;  // tpdo_window_s 0: half the period
  const BusCycles b = bus_cycles(*o.bus, mark, kOverloaded, window_ns);

  // The bus model: queueing, and the window cannot hold SYNC + six TPDO1s.
  const double bits_per_cycle = static_cast<double>(c1.bits - c0.bits) / kTicks;
  const double span_ns = static_cast<double>(o.bus->time_ns() - t_start);
  const double busy_share = static_cast<double>(c1.busy_ns - c0.busy_ns) / span_ns;
  const double window_bits = 1e-9 * static_cast<double>(window_ns) * static_cast<double>(kBitrate);
  EXPECT_EQ(b.syncs, kTicks);
  EXPECT_GT(static_cast<double>(b.min_sync_tpdo_bits), window_bits)
      << "SYNC + 6 TPDO1s fit in the window after all";
  EXPECT_GT(c1.frames_waited - c0.frames_waited, 0u);
  EXPECT_EQ(c1.frames_waited - c0.frames_waited, b.waited);
  EXPECT_GE(b.max_depth, kOverloaded);  // one SYNC's TPDO1s queue together
  EXPECT_GE(c1.max_queue_depth, static_cast<std::size_t>(b.max_depth));
  EXPECT_GT(busy_share, 0.7);
  // The master: every cycle stale, as many TPDO1s late as the bus model says missed the
  // window, and read_state said so each time (sample_tick < k), never a silent sample.
  EXPECT_EQ(m.stale_cycles, static_cast<std::uint64_t>(kTicks));
  EXPECT_EQ(r.stale_samples, kTicks);
  EXPECT_GT(m.tpdo_late, 0u);
  EXPECT_EQ(m.tpdo_late, b.tpdo_late) << "the master's late TPDOs differ from the bus model's";
  EXPECT_GT(m.tpdo_late_dropped, 0u);  // the late ones arrived, after their window: dropped
  std::printf("6 drives at 1 kHz with bus_load_unchecked_for_test: computed load %.3f; bus model: "
              "%.0f bits per cycle (SYNC + TPDO1s of one SYNC >= %d bits, window holds %.0f), busy "
              "%.1f %% of the time, %llu frames waited (max %.1f us), max queue depth %d in the run\n",
              hal.bus_load().load, bits_per_cycle, b.min_sync_tpdo_bits, window_bits,
              100.0 * busy_share, static_cast<unsigned long long>(c1.frames_waited - c0.frames_waited),
              1e-3 * static_cast<double>(b.max_wait_ns), b.max_depth);
  std::printf("master: %llu stale cycles of %d, %llu TPDO1s late (bus model: %llu), %llu late ones "
              "dropped, %d stale samples handed back, RPDO margins measured %llu\n",
              static_cast<unsigned long long>(m.stale_cycles), kTicks,
              static_cast<unsigned long long>(m.tpdo_late), static_cast<unsigned long long>(b.tpdo_late),
              static_cast<unsigned long long>(m.tpdo_late_dropped), r.stale_samples,
              static_cast<unsigned long long>(m.rpdo_margins));
}

// (b) continued: with the default stale_limit_cycles (3) the overload is the fault
// kTpdoTimeout at the third stale cycle, and every later command is refused.
TEST(Cia402BusEmulated, WithTheDefaultStaleLimitTheOverloadIsATpdoTimeout) {
  Overloaded o;
  Cia402Config cfg = master(kOverloaded);
  cfg.bus_load_unchecked_for_test = true;
  ASSERT_EQ(cfg.stale_limit_cycles, 3);
  Cia402Hal hal(*o.bus, cfg);
  bring_up(hal, kOverloaded);
  if (HasFatalFailure()) return;
  const RunResult r = run(hal, *o.bus, kOverloaded, 20);
  EXPECT_EQ(r.last, Code::kHalTimeout);
  EXPECT_EQ(r.failed_at, 2);
  EXPECT_EQ(r.stale_samples, 2);
  EXPECT_EQ(hal.fault().error, Error::kTpdoTimeout) << testing::text(hal.fault());
  EXPECT_EQ(hal.counters().stale_cycles, 3u);
  std::printf("default stale_limit_cycles 3: %s\n", testing::text(hal.fault()).c_str());
  hal::JointState s{};
  EXPECT_EQ(hal.read_state(3, s), Code::kHalTimeout);
}

// RPDO1s (0x200 + node) that a SYNC sent after them overtook on the bus (SYNC 0x080 wins
// arbitration): the drives latch them one SYNC later than the master meant.
int rpdos_overtaken(const testing::EmulatedBus& bus, std::size_t mark, int n) {
  const auto& all = bus.deliveries();
  int overtaken = 0;
  std::int64_t last_sync_arrival = -1;
  for (std::size_t i = mark; i < all.size(); ++i) {
    const sim::Delivery& d = all[i];
    if (d.from_side != testing::EmulatedBus::kMaster) continue;
    if (d.frame.id == kSync) last_sync_arrival = d.arrival_ns;
    if (d.frame.id > 0x200u && d.frame.id <= 0x200u + static_cast<std::uint32_t>(n) &&
        last_sync_arrival > d.arrival_ns) {
      ++overtaken;
    }
  }
  return overtaken;
}

// (b) with a window wide enough for SYNC + six TPDO1s (0.9 ms) the cycles complete and the
// RPDOs go out, onto a bus that is then over full (1435 bits per 1000). The RPDOs (lowest
// priority) pile up in the master's TX queue and later SYNCs overtake them, so the drives
// latch commands one or more SYNCs late, while the master's counters show nothing: no stale
// cycle, every RPDO margin positive (measured when send() returns, i.e. in the TX queue, not
// on the wire). Only the full TX queue is counted, many cycles later: kTxQueueFull. A gap,
// recorded here as it is (the bus model sees it; the master does not, until the queue fills).
TEST(Cia402BusEmulated, WideWindowOverloadIsSilentUntilTheTxQueueFills) {
  Overloaded o;
  Cia402Config cfg = master(kOverloaded);
  cfg.bus_load_unchecked_for_test = true;
  cfg.stale_limit_cycles = 1000;
  cfg.tpdo_window_s = 0.9e-3;
  Cia402Hal hal(*o.bus, cfg);
  bring_up(hal, kOverloaded);
  if (HasFatalFailure()) return;
  const std::size_t mark = o.bus->deliveries().size();
  const RunResult r = run(hal, *o.bus, kOverloaded, 200);
  const Cia402Counters& m = hal.counters();
  const BusCycles b = bus_cycles(*o.bus, mark, kOverloaded, 900'000);
  const int overtaken = rpdos_overtaken(*o.bus, mark, kOverloaded);
  EXPECT_EQ(r.last, to_code(Error::kTxQueueFull));
  EXPECT_EQ(hal.fault().error, Error::kTxQueueFull) << testing::text(hal.fault());
  EXPECT_GT(r.failed_at, 20) << "the TX queue (256 frames) fills only after many cycles";
  EXPECT_EQ(r.stale_samples, 0);
  EXPECT_EQ(m.stale_cycles, 0u);
  EXPECT_EQ(m.tpdo_late, 0u);
  EXPECT_EQ(m.rpdo_margin_negative, 0u);
  EXPECT_GT(m.rpdo_margin_min_ns, 0);
  EXPECT_GT(overtaken, 0);
  EXPECT_GE(o.bus->model().counters().side[0].max_queue_depth, o.bus->model().config().queue_capacity);
  std::printf("wide window (0.9 ms), 6 drives at 1 kHz: master: %d reads, 0 stale, min RPDO margin %.3f "
              "ms, %llu negative; then at tick %lld: %s; bus model: %d RPDO1s overtaken by a later "
              "SYNC, max wait %.1f ms, master TX queue %zu frames\n",
              r.ticks, 1e-6 * static_cast<double>(m.rpdo_margin_min_ns),
              static_cast<unsigned long long>(m.rpdo_margin_negative), static_cast<long long>(r.failed_at),
              testing::text(hal.fault()).c_str(), overtaken, 1e-6 * static_cast<double>(b.max_wait_ns),
              o.bus->model().counters().side[0].max_queue_depth);
}

// (c) The control: two drives at 1 kHz through the same emulated bus run 50 ticks clean.
TEST(Cia402BusEmulated, TwoDrivesAt1kHzRunCleanThroughTheSameEmulatedBus) {
  constexpr int kDrives = 2;
  sim::VirtualDrives vd(drives(kDrives));
  testing::EmulatedBus bus(vd, kBitrate);
  const Cia402Config cfg = master(kDrives);
  ASSERT_FALSE(cfg.bus_load_unchecked_for_test);
  Cia402Hal hal(bus, cfg);
  bring_up(hal, kDrives);
  if (HasFatalFailure()) return;
  const sim::BusCounters c0 = bus.model().counters();
  const std::size_t mark = bus.deliveries().size();
  const std::int64_t t_start = bus.time_ns();
  constexpr int kTicks = 50;
  const RunResult r = run(hal, bus, kDrives, kTicks);
  ASSERT_EQ(r.last, Code::kOk) << r.failed_at << ": " << testing::text(hal.fault());
  const Cia402Counters& m = hal.counters();
  const sim::BusCounters& c1 = bus.model().counters();
  const BusCycles b = bus_cycles(bus, mark, kDrives, kPeriodNs / 2);
  EXPECT_EQ(r.ticks, kTicks);
  EXPECT_EQ(r.stale_samples, 0);
  EXPECT_EQ(m.stale_cycles, 0u);
  EXPECT_EQ(m.tpdo_late, 0u);
  EXPECT_EQ(b.tpdo_late, 0u);
  EXPECT_EQ(m.rpdo_margins, static_cast<std::uint64_t>(kTicks));
  EXPECT_EQ(m.rpdo_margin_negative, 0u);
  EXPECT_GE(m.rpdo_margin_min_ns, 0);
  EXPECT_EQ(vd.counters().rpdo_length_errors, 0u);
  const double bits_per_cycle = static_cast<double>(c1.bits - c0.bits) / kTicks;
  const double busy_share = static_cast<double>(c1.busy_ns - c0.busy_ns) /
                            static_cast<double>(bus.time_ns() - t_start);
  EXPECT_LT(busy_share, 0.6);
  std::printf("control, 2 drives at 1 kHz: computed load %.3f; bus model: %.0f bits per cycle, busy "
              "%.1f %%, %llu frames waited; master: %llu stale cycles, %llu TPDO1s late, min RPDO "
              "margin %.3f ms (%llu negative)\n",
              hal.bus_load().load, bits_per_cycle, 100.0 * busy_share,
              static_cast<unsigned long long>(c1.frames_waited - c0.frames_waited),
              static_cast<unsigned long long>(m.stale_cycles),
              static_cast<unsigned long long>(m.tpdo_late), 1e-6 * static_cast<double>(m.rpdo_margin_min_ns),
              static_cast<unsigned long long>(m.rpdo_margin_negative));
}

}  // namespace
}  // namespace aslpd::cia402
