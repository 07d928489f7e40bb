// The sim backend against the virtual plant's protocol engine, connected in
// memory (no kernel CAN here): the whole paper run through the protocol, a
// flood of malformed frames, and a plant that stops answering.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <vector>

#include "aslpd/hal/sim_can_hal.hpp"
#include "aslpd/sim/plant_server.hpp"
#include "serial_study.hpp"

namespace aslpd {
namespace {

namespace sp = simproto;

// Frames sent by the backend go to the server; its replies queue up for
// receive(). `inject` puts arbitrary frames in front of the backend, like
// other nodes on the bus; `mute_after` makes the plant go silent.
class LoopbackIo final : public hal::CanBus {
 public:
  hal::BusResult send(const hal::CanFrame& f, std::int64_t) override {
    ++sent;
    if (mute_after >= 0 && server.counters().ticks_stepped >= static_cast<std::uint32_t>(mute_after)) {
      return hal::BusResult::kOk;  // on the bus, but nobody answers
    }
    hal::CanFrame out[sim::PlantServer::kMaxReplies];
    const int n = server.handle(f, out);
    for (int i = 0; i < n; ++i) rx.push_back(out[i]);
    // Garbage from elsewhere arrives before the real reply, every tick.
    for (const hal::CanFrame& g : flood) rx.push_front(g);
    for (const hal::CanFrame& g : flood_to_plant) {
      hal::CanFrame ignored[sim::PlantServer::kMaxReplies];
      server.handle(g, ignored);
    }
    return hal::BusResult::kOk;
  }
  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    if (rx.empty()) {
      while (now_ns() < deadline_ns) {
      }
      return hal::BusResult::kTimeout;
    }
    f = rx.front();
    rx.pop_front();
    return hal::BusResult::kOk;
  }
  std::int64_t now_ns() override {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  sim::PlantServer server;
  std::deque<hal::CanFrame> rx;
  std::vector<hal::CanFrame> flood;
  std::vector<hal::CanFrame> flood_to_plant;
  long mute_after = -1;
  long sent = 0;
};

struct Rig {
  LoopbackIo io;
  SinusoidReference ref;
  std::vector<double> mem;
  AslPdController ctl;
  TickExecutive exec;
  std::unique_ptr<hal::SimCanHal> hal;

  explicit Rig(double rate_hz, double timeout_s = 1.0) {
    SinusoidReference::make_paper_serial(ref);
    const auto ticks = static_cast<std::size_t>(std::llround(5.0 * rate_hz));
    mem.assign(FeedforwardStore::required_doubles(ticks, 2, 2), 0.0);
    EXPECT_EQ(ctl.configure(tools::paper_serial_controller(1.0 / rate_hz, true), mem, ticks),
              Code::kOk);
    hal::SimCanConfig sc{};
    sc.reply_timeout_s = timeout_s;
    hal = std::make_unique<hal::SimCanHal>(io, sc);
    ExecutiveConfig ec{};
    ec.rate_hz = rate_hz;
    EXPECT_EQ(exec.configure(ctl, ref, *hal, nullptr, ec), Code::kOk);
    EXPECT_EQ(hal->activate(), Code::kOk);
  }
};

std::vector<IterationReport> in_process(int iterations, double rate_hz) {
  tools::SerialStudy s;
  tools::SerialStudyConfig c{};
  c.iterations = iterations;
  c.rate_hz = rate_hz;
  c.trace_iterations.clear();
  EXPECT_EQ(s.configure(c), "");
  std::vector<IterationReport> r;
  for (int j = 0; j < iterations; ++j) r.push_back(s.run_iteration(j));
  return r;
}

void expect_close(const IterationReport& a, const IterationReport& b, double rel) {
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(a.metrics.max_abs_e_rad[i], b.metrics.max_abs_e_rad[i], rel * b.metrics.max_abs_e_rad[i])
        << "iteration " << a.iteration << " joint " << i + 1;
    EXPECT_NEAR(a.metrics.max_abs_edot_rad_s[i], b.metrics.max_abs_edot_rad_s[i],
                rel * b.metrics.max_abs_edot_rad_s[i])
        << "iteration " << a.iteration << " joint " << i + 1;
  }
}

TEST(SimCanHal, Table1ThroughTheProtocolMatchesInProcessWithinFloat32Resolution) {
  // 2 kHz keeps this unit test quick; the HIL test runs the default rate over vcan.
  const auto ref = in_process(9, 2000.0);
  Rig r(2000.0);
  for (int j = 0; j < 9; ++j) {
    const IterationReport rep = r.exec.run_iteration(j);
    ASSERT_EQ(rep.result, Code::kOk) << to_string(rep.result);
    // float32 state and torque (2^-24 relative) over 9 learning iterations:
    // stated tolerance 0.1 % relative per cell.
    expect_close(rep, ref[static_cast<std::size_t>(j)], 1e-3);
  }
  EXPECT_EQ(r.io.server.counters().rejected_total(), 0u);
  EXPECT_EQ(r.io.server.counters().ticks_stepped, 9u * 10000u);
}

TEST(SimCanHal, FloodOfMalformedFramesChangesNothingAndIsCounted) {
  const auto ref = in_process(3, 1000.0);
  Rig r(1000.0);
  const double tau1[1] = {1000.0};
  const double tau2[2] = {1000.0, 1000.0};
  const double q[2] = {9, 9}, v[2] = {9, 9};
  // Towards the controller: states of the wrong tick, wrong length, wrong joint count.
  hal::CanFrame stale = sp::encode_state(sp::kIdState, 123456, q, v, 2, 0, 0);
  hal::CanFrame truncated = sp::encode_state(sp::kIdState, 0, q, v, 2, 0, 0);
  truncated.len = 12;
  r.io.flood = {stale, truncated, sp::encode_ack(sp::Ack{})};
  // Towards the plant: a partial torque set, a stale tick, unknown command, short frame.
  hal::CanFrame unknown{};
  unknown.id = 0x10C;
  unknown.len = 3;
  hal::CanFrame short_torque = sp::encode_torque(0, tau2, 2);
  short_torque.len = 5;
  r.io.flood_to_plant = {sp::encode_torque(1, tau1, 1), sp::encode_torque(999999, tau2, 2), unknown,
                         short_torque};
  for (int j = 0; j < 3; ++j) {
    const IterationReport rep = r.exec.run_iteration(j);
    ASSERT_EQ(rep.result, Code::kOk);
    expect_close(rep, ref[static_cast<std::size_t>(j)], 1e-3);
  }
  const auto& pc = r.io.server.counters();
  const std::uint32_t ticks = 3 * 5000;
  EXPECT_EQ(pc.ticks_stepped, ticks);
  EXPECT_GE(pc.rejected_joints, ticks);
  EXPECT_GE(pc.rejected_stale, ticks);
  EXPECT_GE(pc.rejected_unknown, ticks);
  EXPECT_GE(pc.rejected_length, ticks);
  const auto& hc = r.hal->counters();
  EXPECT_GE(hc.rejected_stale, ticks);
  EXPECT_GE(hc.rejected_malformed, ticks);
  EXPECT_GE(hc.unexpected, ticks);
}

TEST(SimCanHal, PlantThatStopsAnsweringIsDetectedWithinTheDeadline) {
  Rig r(1000.0, 0.02);  // 20 ms reply deadline
  r.io.mute_after = 1234;  // the plant dies after stepping 1234 ticks
  const auto t0 = std::chrono::steady_clock::now();
  const IterationReport rep = r.exec.run_iteration(0);
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(rep.result, Code::kHalTimeout);
  // It answered up to the state of tick 1234; the torque of tick 1234 went
  // unanswered, so the state of tick 1235 is the one that never came.
  EXPECT_EQ(rep.fault.tick, 1235);
  EXPECT_TRUE(r.hal->safe_stopped());  // safe stop requested (hold), not zero torque
  EXPECT_GE(r.hal->counters().timeouts, 1u);
  EXPECT_LT(waited_s, 5.0);  // bounded, not a hang (correctness, not a timing figure)
  EXPECT_EQ(r.ctl.store().committed_iterations(), 0);
}

}  // namespace
}  // namespace aslpd
