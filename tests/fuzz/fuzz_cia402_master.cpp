// Fuzz target: the CiA 402 master (hal/cia402, Cia402Hal) fed SEQUENCES of frames through
// its bus seam (hal::CanBus, as tests/cia402/loopback.hpp), with real virtual drives
// (sim/virtual_drives) behind the bus so runs get through bring-up into the lockstep loop.
// The input is two streams: [u8 op count][ops...] drives the HAL (configure, activate,
// prepare, read, write, safe stop, service, deactivate); the rest answers every receive
// with a selector byte: deliver the drives' next real frame, a fuzzed frame
// (fuzz_canopen.hpp: SDO replies and aborts, TPDOs, EMCY, heartbeat, boot-up, anything),
// a replay, a timeout, an I/O error or bus-off. Invariants beyond "no sanitizer report":
// the master only ever sends plausible classic frames; read_state() that returns kOk gives
// the tick asked for with finite values for every joint, or an older tick (a stale cycle).
#include <cmath>
#include <deque>

#include "aslpd/cia402/cia402_hal.hpp"
#include "aslpd/sim/virtual_drives.hpp"
#include "fuzz_canopen.hpp"

namespace {

namespace cia = aslpd::cia402;
using aslpd::fuzz::Bytes;

class FuzzBus final : public aslpd::hal::CanBus {
 public:
  FuzzBus(Bytes& in, aslpd::sim::VirtualDrives& drives) : in_(in), drives_(drives) {
    aslpd::sim::CanFrame out[aslpd::sim::VirtualDrives::kMaxOut];
    const int n = drives_.boot(now_, out);
    for (int i = 0; i < n; ++i) queue(out[i]);
  }
  aslpd::hal::BusResult send(const aslpd::hal::CanFrame& f, std::int64_t) override {
    ASLPD_FUZZ_CHECK(aslpd::fuzz::plausible_classic(f));
    aslpd::sim::CanFrame out[aslpd::sim::VirtualDrives::kMaxOut];
    const int n = drives_.handle(f, now_, out);
    ASLPD_FUZZ_CHECK(n >= 0 && n <= aslpd::sim::VirtualDrives::kMaxOut);
    for (int i = 0; i < n; ++i) queue(out[i]);
    return aslpd::hal::BusResult::kOk;
  }
  aslpd::hal::BusResult receive(aslpd::hal::CanFrame& f, std::int64_t deadline_ns) override {
    now_ += 1000;
    poll();
    if (in_.done()) return timeout(deadline_ns);
    const std::uint8_t sel = in_.u8();
    if (sel < 0xA0u) {
      if (rx_.empty()) return timeout(deadline_ns);
      f = rx_.front();
      rx_.pop_front();
      return aslpd::hal::BusResult::kOk;
    }
    switch (sel) {
      case 0xFF:
        return aslpd::hal::BusResult::kError;
      case 0xFE:
        return timeout(deadline_ns);
      case 0xFD:
        return aslpd::hal::BusResult::kBusOff;
      case 0xFC:
        if (!rx_.empty()) {  // a replay of the newest frame
          f = rx_.back();
          return aslpd::hal::BusResult::kOk;
        }
        return timeout(deadline_ns);
      default:
        f = aslpd::fuzz::read_can_frame(in_);
        return aslpd::hal::BusResult::kOk;
    }
  }
  std::int64_t now_ns() override { return now_ += 1000; }

 private:
  void queue(const aslpd::sim::CanFrame& f) {
    ASLPD_FUZZ_CHECK(aslpd::fuzz::plausible_classic(f));
    if (rx_.size() < 4096) rx_.push_back(f);  // bounded: a stuck master must not grow it forever
  }
  void poll() {
    aslpd::sim::CanFrame out[aslpd::sim::VirtualDrives::kMaxOut];
    const int n = drives_.poll(now_, out);
    for (int i = 0; i < n; ++i) queue(out[i]);
  }
  aslpd::hal::BusResult timeout(std::int64_t deadline_ns) {
    if (deadline_ns > now_) now_ = deadline_ns;
    poll();
    return aslpd::hal::BusResult::kTimeout;
  }
  Bytes& in_;
  aslpd::sim::VirtualDrives& drives_;
  std::deque<aslpd::hal::CanFrame> rx_;
  std::int64_t now_ = 1'000'000'000;
};

cia::Cia402Config config(std::uint8_t setup) {
  cia::Cia402Config c{};
  c.drives = 2;
  c.statusword_cyclic = (setup & 0x01u) != 0;
  c.max_bus_load = 0.9;
  c.simulation_reset = true;  // the virtual drives have 0x2F00
  for (int i = 0; i < 2; ++i) {
    cia::DriveConfig& d = c.drive[i];
    d.node_id = static_cast<std::uint8_t>(i + 1);
    d.max_torque_Nm = 1000.0;
    d.max_velocity_rad_s = 50.0;
    d.min_position_rad = -50.0;
    d.max_position_rad = 50.0;
    d.sdo_retries = (setup & 0x02u) != 0 ? 0 : 1;
    d.velocity_from_position = (setup & 0x04u) != 0;
    d.reaction = (setup & 0x08u) != 0 ? cia::SafeStopReaction::kDisableVoltage
                                      : cia::SafeStopReaction::kQuickStop;
  }
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes head(data, size);
  const std::uint8_t setup = head.u8();
  const std::size_t n_ops = head.u8();
  const std::size_t ops_at = 2;
  const std::size_t ops_len = size > ops_at ? (n_ops < size - ops_at ? n_ops : size - ops_at) : 0;
  Bytes ops(data + (size > ops_at ? ops_at : size), ops_len);
  Bytes bus_in(data + (size > ops_at ? ops_at : size) + ops_len,
               size > ops_at + ops_len ? size - ops_at - ops_len : 0);

  aslpd::sim::VirtualDrivesConfig vcfg{};
  vcfg.drive[0].node_id = 1;
  vcfg.drive[1].node_id = 2;
  aslpd::sim::VirtualDrives drives(vcfg);
  FuzzBus bus(bus_in, drives);
  cia::Cia402Hal hal(bus, config(setup));
  aslpd::JointVector q0, v0, tau;
  q0.resize(2);
  v0.resize(2);
  tau.resize(2);
  for (int i = 0; i < 2; ++i) q0(i) = v0(i) = tau(i) = 0.0;
  aslpd::Tick k = 0;
  while (!ops.done()) {
    const std::uint8_t op = ops.u8();
    switch (op % 8u) {
      case 0:
        (void)hal.configure(1e-3);
        break;
      case 1:
        (void)hal.activate();
        break;
      case 2:
        if (aslpd::ok(hal.prepare_iteration(q0, v0))) k = 0;
        break;
      case 3: {
        aslpd::hal::JointState s{};
        if (aslpd::ok(hal.read_state(k, s))) {
          // The tick asked for, or (a stale cycle, issue 20) an older one the caller must
          // refuse or hold on; never a later one.
          ASLPD_FUZZ_CHECK(s.sample_tick <= k);
          if (s.sample_tick == k) {
            ASLPD_FUZZ_CHECK(s.q_rad.size() == 2 && s.qdot_rad_s.size() == 2);
            for (int i = 0; i < 2; ++i) {
              ASLPD_FUZZ_CHECK(std::isfinite(s.q_rad(i)) && std::isfinite(s.qdot_rad_s(i)));
            }
          }
        }
        break;
      }
      case 4:
        tau(0) = static_cast<double>(static_cast<std::int8_t>(op)) * 2.0;  // op's high bits
        if (aslpd::ok(hal.write_torque(k, tau))) ++k;
        break;
      case 5:
        (void)hal.request_safe_stop(aslpd::FaultDetail{});
        break;
      case 6:
        (void)hal.service(0.01);
        break;
      default:
        (void)hal.deactivate();
        break;
    }
  }
  char buf[256];
  (void)cia::format_fault(hal.fault(), buf, sizeof buf);
  return 0;
}
