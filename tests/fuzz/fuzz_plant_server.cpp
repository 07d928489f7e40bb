// Fuzz target: the virtual plant's protocol engine (sim/plant_server), fed a
// SEQUENCE of sim-protocol frames (fuzz_common.hpp's layout), so the state it
// keeps (select, multi-part reset assembly, expected tick, hold) is explored,
// not just one frame's decode. Invariants beyond "no sanitizer report":
// replies fit the reply buffer, are valid FD lengths, only ever state or ack
// frames, and every ack decodes; a torque frame steps the plant at most once.
#include "aslpd/sim/plant_server.hpp"
#include "fuzz_common.hpp"

namespace sp = aslpd::simproto;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aslpd::fuzz::Bytes in(data, size);
  aslpd::sim::PlantServer server;
  // The first byte pins the plant process like `aslpd plant --robot/--disturbance`.
  const std::uint8_t pins = in.u8();
  if ((pins & 1u) != 0) server.pin_robot(sp::Robot::kSerialArm);
  if ((pins & 2u) != 0) server.pin_disturbance(1.0);
  int frames = 0;
  while (!in.done() && frames++ < 512) {
    const aslpd::hal::CanFrame f = aslpd::fuzz::read_frame(in);
    const std::uint32_t stepped_before = server.counters().ticks_stepped;
    aslpd::hal::CanFrame out[aslpd::sim::PlantServer::kMaxReplies];
    const int n = server.handle(f, out);
    ASLPD_FUZZ_CHECK(n >= 0 && n <= aslpd::sim::PlantServer::kMaxReplies);
    ASLPD_FUZZ_CHECK(server.counters().ticks_stepped - stepped_before <= 1u);
    for (int i = 0; i < n; ++i) {
      ASLPD_FUZZ_CHECK(out[i].len <= sp::kMaxLen);
      ASLPD_FUZZ_CHECK(sp::fd_length(out[i].len) == out[i].len);
      ASLPD_FUZZ_CHECK(out[i].id == sp::kIdState || out[i].id == sp::kIdAck);
      if (out[i].id == sp::kIdAck) {
        sp::Ack a{};
        ASLPD_FUZZ_CHECK(sp::decode_ack(out[i], a) == sp::Reject::kNone);
      }
    }
  }
  return 0;
}
