// The master's use of two bus facts (issue 20): frames lost on reception during a run
// (hal::CanBus::rx_dropped(): SO_RXQ_OVFL, controller RX overflow) are a fault before the
// next SYNC, and a cycle's RPDOs go out in one send_batch only where the bus makes that one
// OS call a stop cannot split (batch_is_one_call(); else frame by frame with a pause check
// between them, tests/cia402/test_cia402_master.cpp StopInsideOneSend...). Against the
// virtual drives in memory (Loopback), through a decorator that reports drops and counts
// the calls.
#include <gtest/gtest.h>

#include <cstdint>

#include "aslpd/cia402/cia402_hal.hpp"
#include "rig.hpp"

namespace aslpd::cia402 {
namespace {

using Rig = testing::Cia402Rig;
using testing::text;

// Passes everything to the Loopback; rx_dropped() and batch_is_one_call() are the test's.
class Decorated final : public hal::CanBus {
 public:
  explicit Decorated(hal::CanBus& inner) : inner_(inner) {}
  hal::BusResult send(const hal::CanFrame& f, std::int64_t deadline_ns) override {
    ++sends;
    return inner_.send(f, deadline_ns);
  }
  hal::BusResult send_batch(const hal::CanFrame* frames, int count, std::int64_t deadline_ns,
                            int* sent = nullptr) override {
    ++batches;
    last_batch = count;
    return hal::CanBus::send_batch(frames, count, deadline_ns, sent);  // loops over send()
  }
  hal::BusResult receive(hal::CanFrame& f, std::int64_t deadline_ns) override {
    return inner_.receive(f, deadline_ns);
  }
  std::int64_t now_ns() override { return inner_.now_ns(); }
  std::uint64_t rx_dropped() const override { return dropped; }
  bool batch_is_one_call() const override { return one_call; }

  std::uint64_t dropped = 0;
  bool one_call = false;
  int sends = 0, batches = 0, last_batch = 0;

 private:
  hal::CanBus& inner_;
};

JointVector vec(double a, double b) {
  JointVector v(2);
  v << a, b;
  return v;
}

void bring_up(Cia402Hal& hal) {
  ASSERT_EQ(hal.configure(1e-3), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.activate(), Code::kOk) << text(hal.fault());
  ASSERT_EQ(hal.prepare_iteration(vec(0.0, 1.0), vec(0.0, 0.0)), Code::kOk) << text(hal.fault());
}

TEST(Cia402RxBatch, FramesLostOnReceptionDuringTheRunAreAFaultBeforeTheNextSync) {
  Rig r;
  Decorated bus(*r.bus);
  bus.dropped = 7;  // lost before the run (bring-up): not this run's
  Cia402Hal hal(bus, r.cfg);
  bring_up(hal);
  hal::JointState s{};
  for (Tick k = 0; k < 5; ++k) {
    ASSERT_EQ(hal.read_state(k, s), Code::kOk) << k << ": " << text(hal.fault());
    ASSERT_EQ(hal.write_torque(k, vec(0.0, 0.0)), Code::kOk) << k;
  }
  const std::uint64_t syncs = hal.counters().syncs_sent;
  bus.dropped = 9;  // two frames lost during tick 4's cycle
  EXPECT_NE(hal.read_state(5, s), Code::kOk);
  EXPECT_EQ(hal.fault().error, Error::kRxDropped) << text(hal.fault());
  EXPECT_EQ(hal.fault().tick, 5);
  EXPECT_EQ(hal.fault().value, 2.0);
  EXPECT_EQ(hal.counters().syncs_sent, syncs) << "a SYNC went out after frames were lost";
  EXPECT_NE(text(hal.fault()).find("lost on reception"), std::string::npos) << text(hal.fault());
}

TEST(Cia402RxBatch, RpdosInOneBatchOnlyWhereTheBusMakesItOneCall) {
  for (const bool one_call : {false, true}) {
    Rig r;
    Decorated bus(*r.bus);
    bus.one_call = one_call;
    Cia402Hal hal(bus, r.cfg);
    bring_up(hal);
    hal::JointState s{};
    ASSERT_EQ(hal.read_state(0, s), Code::kOk) << text(hal.fault());
    const int sends0 = bus.sends;
    ASSERT_EQ(hal.write_torque(0, vec(1.0, -1.0)), Code::kOk) << text(hal.fault());
    EXPECT_EQ(bus.sends - sends0, 2) << one_call;  // one RPDO per drive either way
    EXPECT_EQ(bus.batches, one_call ? 1 : 0) << one_call;
    if (one_call) {
      EXPECT_EQ(bus.last_batch, 2);
    }
  }
}

}  // namespace
}  // namespace aslpd::cia402
