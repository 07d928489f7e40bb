// Fuzz target: the virtual CiA 402 drives (sim/virtual_drives) fed SEQUENCES of frames
// (NMT, SDO requests, RPDOs, SYNC, anything: fuzz_canopen.hpp) with the wall clock moving,
// so the state they keep (NMT state, SDO server, PDO mapping order, power state machine,
// watchdogs, the arm slaved to SYNC) is explored, not one frame's decode.
// Input: [u8 setup] then records [u8 op][...]: op % 4 = 0 a fuzzed frame, 1 a SYNC,
// 2 time passes (u8 x 10 ms) and the watchdogs run, 3 an RPDO1 of node 1 or 2 from the input.
// Invariants beyond "no sanitizer report": every reply fits the output buffer and is a
// plausible classic frame at a configured node's EMCY / SDO / heartbeat id or a TPDO off the
// CiA 301 restricted ids; the arm's state is finite.
#include <cmath>

#include "aslpd/sim/virtual_drives.hpp"
#include "fuzz_canopen.hpp"

namespace {

// CiA 301 (7.3.5) restricted CAN-IDs: never a PDO's.
bool restricted_can_id(std::uint32_t id) {
  return id <= 0x7Fu || (id >= 0x101u && id <= 0x180u) || (id >= 0x581u && id <= 0x5FFu) ||
         (id >= 0x601u && id <= 0x67Fu) || (id >= 0x6E0u && id <= 0x6FFu) || id >= 0x701u;
}

void check_out(const aslpd::sim::CanFrame* out, int n, int nodes) {
  ASLPD_FUZZ_CHECK(n >= 0 && n <= aslpd::sim::VirtualDrives::kMaxOut);
  for (int i = 0; i < n; ++i) {
    const aslpd::hal::CanFrame& f = out[i];
    ASLPD_FUZZ_CHECK(aslpd::fuzz::plausible_classic(f));
    // EMCY, SDO reply and heartbeat at a configured node's own ids; anything else is a TPDO,
    // whose COB-ID the master may move, but never onto a restricted id.
    bool own = false;
    for (std::uint32_t node = 1; node <= static_cast<std::uint32_t>(nodes); ++node) {
      own = own || f.id == 0x080u + node || f.id == 0x580u + node || f.id == 0x700u + node;
    }
    ASLPD_FUZZ_CHECK(own || !restricted_can_id(f.id));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aslpd::fuzz::Bytes in(data, size);
  const std::uint8_t setup = in.u8();
  aslpd::sim::VirtualDrivesConfig cfg{};
  cfg.count = (setup & 0x01u) != 0 ? 1 : 2;
  cfg.drive[0].node_id = 1;
  cfg.drive[1].node_id = 2;
  if ((setup & 0x02u) != 0) {  // an rpm-scaled velocity and a geared axis
    cfg.drive[0].velocity_units_per_rev_s = 60.0;
    cfg.drive[0].gear_motor_revs = 100;
  }
  const std::uint8_t fault = (setup >> 2) & 0x07u;
  if (fault >= 1 && fault <= 4) {
    cfg.fault.kind = static_cast<aslpd::sim::InjectedFault>(fault);
    cfg.fault.node = 1;
    cfg.fault.at_step = 3;
    cfg.fault.sdo_index = 0x6072;
  }
  aslpd::sim::VirtualDrives drives(cfg);
  std::int64_t now = 1'000'000'000;
  aslpd::sim::CanFrame out[aslpd::sim::VirtualDrives::kMaxOut];
  check_out(out, drives.boot(now, out), cfg.count);
  int records = 0;
  while (!in.done() && records++ < 2048) {
    const std::uint8_t op = in.u8();
    aslpd::hal::CanFrame f{};
    switch (op % 4u) {
      case 0:
        f = aslpd::fuzz::read_can_frame(in);
        break;
      case 1:
        f.id = 0x080;
        break;
      case 2:
        now += 10'000'000LL * in.u8();
        check_out(out, drives.poll(now, out), cfg.count);
        continue;
      default:
        f.id = 0x200u + 1u + (op >> 7);
        f.len = 4;
        for (int i = 0; i < 4; ++i) f.data[static_cast<std::size_t>(i)] = in.u8();
        break;
    }
    now += 1'000'000;  // 1 ms per frame
    check_out(out, drives.handle(f, now, out), cfg.count);
    double q[2] = {0.0, 0.0};
    double v[2] = {0.0, 0.0};
    drives.plant_state(q, v);
    ASLPD_FUZZ_CHECK(std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(v[0]) &&
                     std::isfinite(v[1]));
  }
  return 0;
}
