// HIL over real vcan interfaces (natively or in the throwaway VM, tools/vm/with-vcan.sh,
// which makes vcan1 next to vcan0): `aslpd bus-emulator` between vcan0 (the master's side)
// and vcan1 (the drives' side), its own process. Frames sent on one side come out on the
// other after their stuffed bit time, one at a time, lowest identifier first.
//
// What real failure this catches: over plain vcan every frame arrives at once, so a master
// whose cycle does not fit the bus (SYNC + RPDOs + every drive's TPDOs longer than the
// period; the last drive's TPDO arriving after the master's deadline) passes every test. With
// the emulator between master and drives, frames have their wire time and queue behind each
// other by priority: a bus that is too full shows as late TPDOs and as the emulator's
// queueing counters. This test checks the emulator itself is such a bus: a back-to-back
// burst is spread over at least its frames' bit times, a burst waiting behind a long frame
// comes out by priority (and in send order with --tx-order-a fifo), nothing is lost, and the
// counters (JSON at exit) show the queueing; it prints how well this host (the VM) holds the
// emulated timing (the emulator's own lateness, p50/p99/max).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "aslpd/sim/bus_model.hpp"
#include "aslpd/sim/can_bit_model.hpp"
#include "aslpd/socketcan/socket.hpp"
#include "hil_support.hpp"

namespace aslpd {
namespace {

using hil::slurp;
using hil::spawn;
using hil::wait_exit;
using hil::wait_for_line;

constexpr const char* kA = "vcan0";
constexpr const char* kB = "vcan1";

// One `aslpd bus-emulator` process, started and waited for until it has both sockets bound.
class Emulator {
 public:
  explicit Emulator(std::vector<std::string> options, const std::string& tag) {
    log_ = "/tmp/aslpd_hil_bus_emulator_" + tag + ".log";
    json_ = "/tmp/aslpd_hil_bus_emulator_" + tag + ".json";
    std::remove(json_.c_str());
    std::vector<std::string> a = {ASLPD_CLI, "bus-emulator", "--stats-json", json_};
    a.insert(a.end(), options.begin(), options.end());
    a.push_back(kA);
    a.push_back(kB);
    pid_ = spawn(a, {}, log_);
    ready_ = pid_ > 0 && wait_for_line(log_, {"aslpd bus-emulator: vcan0 <-> vcan1"}, 30.0, pid_);
  }
  ~Emulator() { stop(); }
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;
  bool ready() const { return ready_; }
  int stop() {
    if (pid_ <= 0) return rc_;
    kill(pid_, SIGTERM);
    rc_ = wait_exit(pid_, 30.0);
    pid_ = -1;
    std::fprintf(stderr, "%s", slurp(log_).c_str());
    return rc_;
  }
  std::string json() const { return slurp(json_); }
  std::string log() const { return slurp(log_); }

 private:
  pid_t pid_ = -1;
  bool ready_ = false;
  int rc_ = -1;
  std::string log_, json_;
};

// A number after "key": in the emulator's JSON (first occurrence); -1 when absent.
double json_number(const std::string& j, const std::string& key, std::size_t from = 0) {
  const std::size_t at = j.find("\"" + key + "\":", from);
  if (at == std::string::npos) return -1.0;
  return std::stod(j.substr(at + key.size() + 3));
}

socketcan::Socket open_socket(const char* iface) {
  socketcan::Socket s;
  socketcan::Options o{};
  o.receive_buffer_bytes = 4 << 20;
  (void)s.open(iface, o);
  return s;
}

hal::CanFrame frame8(std::uint32_t id, std::uint8_t fill) {
  hal::CanFrame f{};
  f.id = id;
  f.len = 8;
  for (int i = 0; i < 8; ++i) f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(fill + i);
  return f;
}

// Up to n frames from s within timeout_s (kernel stamps in rx_time_ns, CLOCK_REALTIME).
std::vector<hal::CanFrame> collect(socketcan::Socket& s, std::size_t n, double timeout_s) {
  std::vector<hal::CanFrame> got;
  const std::int64_t until = s.ops().monotonic_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  hal::CanFrame f{};
  while (got.size() < n && s.ops().monotonic_ns() < until) {
    if (s.receive(f, until) == socketcan::Status::kOk && !f.is_error()) got.push_back(f);
  }
  return got;
}
void flush(socketcan::Socket& s) {
  hal::CanFrame f{};
  while (s.try_receive(f) == socketcan::Status::kOk) {
  }
}

double bits_us(const hal::CanFrame& f, double bitrate_bps) {
  return sim::canbits::frame_bits(f).total_bits * 1e6 / bitrate_bps;
}

// The order an ideal bus gives the frames `sent` (with their send stamps from a monitor
// socket): the emulator must agree, however late the host makes it.
std::vector<std::uint32_t> model_order(const std::vector<hal::CanFrame>& sent, std::int64_t bitrate_bps,
                                       sim::TxOrder order, std::uint64_t* waited = nullptr) {
  sim::BusConfig cfg{};
  cfg.bitrate_bps = bitrate_bps;
  cfg.order[0] = order;
  sim::BusModel bus(cfg);
  for (const auto& f : sent) (void)bus.submit(0, f, f.rx_time_ns);
  bus.advance(sent.back().rx_time_ns + 10'000'000'000);
  std::vector<std::uint32_t> ids;
  sim::Delivery d;
  while (bus.pop(d)) ids.push_back(d.frame.id);
  if (waited != nullptr) *waited = bus.counters().frames_waited;
  return ids;
}

// A bus with frame time can never be early: the k-th frame of a burst that started at the
// first send stamp arrives no sooner than the first k frame times after it, and no frame
// sooner than its own frame time after it was sent. (Lateness only makes arrivals later; on
// plain vcan both fail at once.) The 10 us allow for the clock offset the emulator samples
// to turn receive stamps into CLOCK_MONOTONIC.
void expect_never_early(const std::vector<hal::CanFrame>& sent, const std::vector<hal::CanFrame>& got,
                        double bitrate_bps, const char* what) {
  double cum_us = 0.0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const double t_us = sim::canbits::frame_bits(got[i]).total_bits * 1e6 / bitrate_bps;
    cum_us += t_us;
    const double since_first_us = static_cast<double>(got[i].rx_time_ns - sent.front().rx_time_ns) / 1e3;
    EXPECT_GE(since_first_us, cum_us - 10.0) << what << ": frame " << i << " earlier than the bus could carry it";
    for (const auto& s : sent) {
      if (s.id != got[i].id) continue;
      EXPECT_GE(static_cast<double>(got[i].rx_time_ns - s.rx_time_ns) / 1e3, t_us - 10.0)
          << what << ": frame 0x" << std::hex << got[i].id << " faster than its frame time";
    }
  }
}

TEST(HilBusEmulator, FrameTimeArbitrationQueueingAndLateness) {
  socketcan::Socket rx_a = open_socket(kA);
  socketcan::Socket rx_b = open_socket(kB);
  socketcan::Socket tx_a = open_socket(kA);
  socketcan::Socket tx_b = open_socket(kB);
  ASSERT_TRUE(rx_a.is_open() && tx_a.is_open()) << "no " << kA;
  ASSERT_TRUE(rx_b.is_open() && tx_b.is_open())
      << "no " << kB << ": tools/vm/with-vcan.sh makes it next to vcan0 (natively: ip link add dev vcan1 type vcan)";

  // ---- 1 Mbit/s: one frame each way, then back-to-back bursts.
  {
    // ASLPD_BUS_EMULATOR_SPIN_US (carried into the VM): try `--spin-us` on this host.
    std::vector<std::string> opts = {"--bitrate", "1000000"};
    if (const char* spin = std::getenv("ASLPD_BUS_EMULATOR_SPIN_US")) opts.insert(opts.end(), {"--spin-us", spin});
    Emulator emu(opts, "1m");
    ASSERT_TRUE(emu.ready()) << emu.log();
    const hal::CanFrame one = frame8(0x7FF, 0xF0);
    ASSERT_EQ(tx_a.send(one, tx_a.ops().monotonic_ns() + 1'000'000'000), socketcan::Status::kOk);
    auto sent = collect(rx_a, 1, 5.0);  // our own frame on vcan0: its send stamp
    auto got = collect(rx_b, 1, 5.0);
    ASSERT_EQ(got.size(), 1u);
    ASSERT_EQ(sent.size(), 1u);
    EXPECT_EQ(got[0].id, one.id);
    EXPECT_EQ(got[0].len, 8);
    EXPECT_EQ(got[0].data, one.data);
    const double one_us = static_cast<double>(got[0].rx_time_ns - sent[0].rx_time_ns) / 1e3;
    std::printf("one frame vcan0 -> vcan1: %.1f us on the wire (frame time %.0f us)\n", one_us, bits_us(one, 1e6));
    EXPECT_GE(one_us, bits_us(one, 1e6) - 5.0) << "delivered before its end of frame";
    // The reverse direction.
    const hal::CanFrame back = frame8(0x181, 0x11);
    ASSERT_EQ(tx_b.send(back, tx_b.ops().monotonic_ns() + 1'000'000'000), socketcan::Status::kOk);
    got = collect(rx_a, 1, 5.0);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].id, 0x181u);
    flush(rx_b);

    // Back-to-back: 50 eight-byte frames sent as fast as we can (a send is ~10 us, a frame
    // >= 111 us): they queue, and go out one frame time after the other.
    constexpr int kBurst = 50;
    std::vector<hal::CanFrame> burst;
    for (int i = 0; i < kBurst; ++i) burst.push_back(frame8(0x200 + static_cast<std::uint32_t>(i), static_cast<std::uint8_t>(i)));
    for (const auto& f : burst) ASSERT_EQ(tx_a.send(f, tx_a.ops().monotonic_ns() + 1'000'000'000), socketcan::Status::kOk);
    sent = collect(rx_a, kBurst, 10.0);
    got = collect(rx_b, kBurst, 10.0);
    ASSERT_EQ(got.size(), static_cast<std::size_t>(kBurst)) << "frames lost";
    ASSERT_EQ(sent.size(), static_cast<std::size_t>(kBurst));
    double frame_sum_us = 0.0;
    std::vector<double> gaps, ratio;
    for (int i = 1; i < kBurst; ++i) {
      EXPECT_EQ(got[static_cast<std::size_t>(i)].id, burst[static_cast<std::size_t>(i)].id) << "rising ids keep their order";
      const double t_us = bits_us(burst[static_cast<std::size_t>(i)], 1e6);
      const double gap_us = static_cast<double>(got[static_cast<std::size_t>(i)].rx_time_ns - got[static_cast<std::size_t>(i) - 1].rx_time_ns) / 1e3;
      frame_sum_us += t_us;
      gaps.push_back(gap_us);
      ratio.push_back(gap_us / t_us);
    }
    const double span_us = static_cast<double>(got.back().rx_time_ns - got.front().rx_time_ns) / 1e3;
    const double send_span_us = static_cast<double>(sent.back().rx_time_ns - sent[1].rx_time_ns) / 1e3;
    std::sort(gaps.begin(), gaps.end());
    std::sort(ratio.begin(), ratio.end());
    std::printf("burst of %d x 8 bytes at 1 Mbit/s: sent within %.0f us; on vcan1 over %.0f us "
                "(sum of frame times %.0f us); gap min %.1f median %.1f max %.1f us; gap / frame time "
                "min %.2f median %.2f\n",
                kBurst, send_span_us, span_us, frame_sum_us, gaps.front(), gaps[gaps.size() / 2],
                gaps.back(), ratio.front(), ratio[ratio.size() / 2]);
    expect_never_early(sent, got, 1e6, "burst vcan0 -> vcan1");
    const std::vector<hal::CanFrame> burst_sent = sent;
    // And back: 20 frames from the drives' side.
    for (int i = 0; i < 20; ++i) ASSERT_EQ(tx_b.send(frame8(0x281 + static_cast<std::uint32_t>(i), 0), tx_b.ops().monotonic_ns() + 1'000'000'000), socketcan::Status::kOk);
    sent = collect(rx_b, 20, 10.0);
    got = collect(rx_a, 20, 10.0);
    ASSERT_EQ(got.size(), 20u);
    ASSERT_EQ(sent.size(), 20u);
    expect_never_early(sent, got, 1e6, "burst vcan1 -> vcan0");

    ASSERT_EQ(emu.stop(), 0);
    const std::string j = emu.json();
    ASSERT_FALSE(j.empty()) << "no --stats-json";
    EXPECT_EQ(json_number(j, "frames"), 1 + 1 + kBurst + 20);
    // The queueing the send stamps imply on an ideal bus, and at least a real queue (the
    // sender outruns a 1 Mbit/s bus even in the VM; measured 39 deep).
    std::uint64_t waited_ideal = 0;
    (void)model_order(burst_sent, 1'000'000, sim::TxOrder::kPriority, &waited_ideal);
    std::printf("frames that waited: %.0f (an ideal bus, given the burst's send stamps: %llu of its %d)\n",
                json_number(j, "frames_waited"), static_cast<unsigned long long>(waited_ideal), kBurst);
    EXPECT_GE(json_number(j, "frames_waited"), static_cast<double>(waited_ideal));
    EXPECT_GE(json_number(j, "max_queue_depth"), 3);
    const std::size_t lat = j.find("\"lateness_ns\"");
    ASSERT_NE(lat, std::string::npos);
    const std::size_t wl = j.find("\"latency_ns\"");
    std::printf("emulated latency (queueing + frame time) p50 %.1f p99 %.1f max %.1f us; the "
                "emulator's lateness on this host p50 %.1f p99 %.1f max %.1f us (%s)\n",
                json_number(j, "p50", wl) / 1e3, json_number(j, "p99", wl) / 1e3, json_number(j, "max", wl) / 1e3,
                json_number(j, "p50", lat) / 1e3, json_number(j, "p99", lat) / 1e3, json_number(j, "max", lat) / 1e3,
                std::getenv("ASLPD_VCAN_PATH") != nullptr ? std::getenv("ASLPD_VCAN_PATH") : "?");
    // Where the host holds the timing (lateness p99 under half a frame time), the gaps of
    // the back-to-back burst are the frame times themselves; a loaded software-emulated VM
    // stalls for milliseconds and the emulator then catches up in bunches (still never
    // early, checked above), so there the gaps are only reported.
    if (json_number(j, "p99", lat) / 1e3 < 0.5 * 111.0) {
      EXPECT_GE(ratio[ratio.size() / 2], 0.9) << "median gap / frame time";
    } else {
      std::printf("gap check skipped: the emulator's lateness p99 %.0f us exceeds half a frame time on this host\n",
                  json_number(j, "p99", lat) / 1e3);
    }
  }

  // ---- Priority: a burst waiting behind a long frame. At 5 kbit/s the 8-byte blocker takes
  // ~25 ms, longer than even a loaded VM takes to send the burst, so all of it waits and
  // arbitrates: sorted by id (priority), in send order (--tx-order-a fifo). Whatever the
  // sender's timing, the order must be the one an ideal bus gives those send stamps.
  const std::vector<std::uint32_t> ids = {0x7FF, 0x380, 0x123, 0x300, 0x080, 0x250, 0x181, 0x701, 0x100};
  constexpr std::int64_t kSlowBps = 5000;
  for (const char* order : {"priority", "fifo"}) {
    const bool fifo = std::string(order) == "fifo";
    Emulator emu({"--bitrate", std::to_string(kSlowBps), "--tx-order-a", order}, order);
    ASSERT_TRUE(emu.ready()) << emu.log();
    flush(rx_a);
    flush(rx_b);
    for (std::uint32_t id : ids) {
      ASSERT_EQ(tx_a.send(frame8(id, 0), tx_a.ops().monotonic_ns() + 1'000'000'000), socketcan::Status::kOk);
      // The blocker alone first: a frame sent within its SOF bit (200 us here) would join
      // its arbitration and win.
      if (id == ids.front()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    const auto sent = collect(rx_a, ids.size(), 10.0);
    const auto got = collect(rx_b, ids.size(), 20.0);
    ASSERT_EQ(got.size(), ids.size());
    ASSERT_EQ(sent.size(), ids.size());
    std::vector<std::uint32_t> seen;
    for (const auto& f : got) seen.push_back(f.id);
    EXPECT_EQ(seen, model_order(sent, kSlowBps, fifo ? sim::TxOrder::kFifo : sim::TxOrder::kPriority))
        << "tx order " << order;
    const double send_span_us = static_cast<double>(sent.back().rx_time_ns - sent[1].rx_time_ns) / 1e3;
    const double blocker_us = bits_us(frame8(0x7FF, 0), static_cast<double>(kSlowBps));
    if (static_cast<double>(sent.back().rx_time_ns - sent.front().rx_time_ns) / 1e3 < blocker_us) {
      std::vector<std::uint32_t> want(ids);
      if (!fifo) std::sort(want.begin() + 1, want.end());
      EXPECT_EQ(seen, want) << "tx order " << order;
    }
    expect_never_early(sent, got, static_cast<double>(kSlowBps), order);
    std::printf("tx order %s: burst of 8 sent within %.0f us behind a %.0f us frame, came out as:", order,
                send_span_us, blocker_us);
    for (std::uint32_t id : seen) std::printf(" 0x%03X", static_cast<unsigned>(id));
    std::printf("\n");
    ASSERT_EQ(emu.stop(), 0);
    EXPECT_GE(json_number(emu.json(), "frames_waited"), 1.0);
  }
}

// The CiA 402 master on vcan0 and two virtual drives on vcan1, through the emulator at
// 1 Mbit/s: the run works on a bus with frame time, and every cycle's TPDOs reach the master
// no sooner than the bus can carry SYNC and both TPDO1s (over plain vcan they come ~100 us
// after SYNC in the VM, whatever the bitrate). Printed: SYNC -> last TPDO1 per cycle against
// the 4 ms period; a cycle that does not fit the bus shows here as TPDOs after the period.
TEST(HilBusEmulator, Cia402MasterThroughTheBus) {
  hil::Monitor mon;  // on vcan0: the master's own frames at send time, the drives' as delivered
  ASSERT_TRUE(mon.ok());
  Emulator emu({"--bitrate", "1000000"}, "cia402");
  ASSERT_TRUE(emu.ready()) << emu.log();
  const std::string plant_log = "/tmp/aslpd_hil_bus_emulator_plant.log";
  const pid_t plant = spawn({ASLPD_CLI, "plant", "--protocol", "cia402", "--iface", kB, "--nodes", "1,2"}, {}, plant_log);
  ASSERT_GT(plant, 0);
  ASSERT_TRUE(wait_for_line(plant_log, {"virtual CiA 402 drive(s) on"}, 30.0, plant)) << slurp(plant_log);
  const std::string log = "/tmp/aslpd_hil_bus_emulator_master.log";
  const int rc = wait_exit(spawn({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", kA,
                                  "--rate-hz", "250", "--iterations", "1", "--out", "/tmp/aslpd_hil_bus_emulator_out"},
                                 log, log),
                           300.0);
  kill(plant, SIGTERM);
  (void)wait_exit(plant, 30.0);
  ASSERT_EQ(rc, 0) << slurp(log) << slurp(plant_log);
  ASSERT_TRUE(mon.drain());
  ASSERT_EQ(emu.stop(), 0);
  const auto recs = mon.snapshot();
  // Per SYNC (0x080), the last TPDO1 (0x181, 0x182) before the next SYNC; the floor is the
  // bit times of those very frames (their data decides the stuffing), 1 bit = 1 us.
  const auto bits_of = [](const hal::CanFrame& f) { return sim::canbits::frame_bits(f).total_bits * 1.0; };
  std::vector<double> sync_to_tpdo_us;
  double floor_us = 0.0;
  int too_early = 0;
  for (std::size_t i = 0; i < recs.size(); ++i) {
    if (recs[i].f.id != 0x080) continue;
    std::int64_t last = 0;
    int tpdos = 0;
    double cycle_floor_us = bits_of(recs[i].f);
    for (std::size_t k = i + 1; k < recs.size() && recs[k].f.id != 0x080; ++k) {
      if (recs[k].f.id == 0x181 || recs[k].f.id == 0x182) {
        last = recs[k].f.rx_time_ns;
        cycle_floor_us += bits_of(recs[k].f);
        ++tpdos;
      }
    }
    if (tpdos != 2) continue;
    const double d_us = static_cast<double>(last - recs[i].f.rx_time_ns) / 1e3;
    sync_to_tpdo_us.push_back(d_us);
    floor_us = cycle_floor_us;
    if (d_us < cycle_floor_us - 10.0) ++too_early;  // 10 us: the emulator's clock offset
  }
  ASSERT_GT(sync_to_tpdo_us.size(), 200u) << "cycles with both TPDO1s seen";
  std::sort(sync_to_tpdo_us.begin(), sync_to_tpdo_us.end());
  const auto q = [&](double p) { return sync_to_tpdo_us[static_cast<std::size_t>(p * static_cast<double>(sync_to_tpdo_us.size() - 1))]; };
  const auto over = std::count_if(sync_to_tpdo_us.begin(), sync_to_tpdo_us.end(), [](double d) { return d > 4000.0; });
  std::printf("cia402 through the bus: %zu cycles, SYNC -> last TPDO1 min %.0f p50 %.0f p99 %.0f max %.0f us "
              "(bus floor of the last cycle %.0f us; %ld cycles over the 4000 us period)\n",
              sync_to_tpdo_us.size(), sync_to_tpdo_us.front(), q(0.5), q(0.99), sync_to_tpdo_us.back(),
              floor_us, static_cast<long>(over));
  EXPECT_EQ(too_early, 0) << "TPDOs sooner than SYNC + two TPDO1 frame times";
  const std::string j = emu.json();
  std::printf("emulator: %.0f frames, %.0f bits, %.0f frames waited\n", json_number(j, "frames"),
              json_number(j, "bits"), json_number(j, "frames_waited"));
  EXPECT_GT(json_number(j, "frames_waited"), 0.0);
}

TEST(HilBusEmulator, ClearErrorsForBadArguments) {
  struct Case {
    std::vector<std::string> args;
    int rc;
    const char* says;
  };
  const std::vector<Case> cases = {
      {{"vcan0", "an_interface_name_too_long"}, 2, "must be 1..15 characters"},
      {{"vcan0", "vcan9"}, 4, "vcan9"},
      {{"--bitrate", "0", "vcan0", "vcan1"}, 2, "must be > 0"},
      {{"--bitrate", "-5", "vcan0", "vcan1"}, 2, "must be > 0"},
      {{"vcan0", "vcan0"}, 2, "give two interfaces"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> a = {ASLPD_CLI, "bus-emulator", "--duration", "0.1"};
    a.insert(a.end(), c.args.begin(), c.args.end());
    const std::string log = "/tmp/aslpd_hil_bus_emulator_err.log";
    const int rc = wait_exit(spawn(a, log, log), 30.0);
    const std::string out = slurp(log);
    EXPECT_EQ(rc, c.rc) << out;
    EXPECT_NE(out.find(c.says), std::string::npos) << out;
  }
}

}  // namespace
}  // namespace aslpd
