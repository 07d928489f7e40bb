// The raw-frame test bench of the virtual drives' own tests (test_virtual_drive_personalities,
// test_virtual_drive_behaviours): frames written out by hand from CiA 301 (no master code)
// and two drives driven one frame or one poll at a time on a clock of the test's own.
// SDO upload request 0x40; expedited download 0x2F / 0x2B / 0x23 (1 / 2 / 4 bytes).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <vector>

#include "aslpd/sim/virtual_drives.hpp"

namespace aslpd::sim::testing {

inline CanFrame raw(std::uint32_t id, std::initializer_list<int> bytes) {
  CanFrame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::size_t i = 0;
  for (int b : bytes) f.data[i++] = static_cast<std::uint8_t>(b);
  return f;
}
inline int byte(std::uint32_t v, int b) { return static_cast<int>((v >> (8 * b)) & 0xFFu); }
inline CanFrame upload(int node, int index, int sub) {
  return raw(static_cast<std::uint32_t>(0x600 + node),
             {0x40, index & 0xFF, (index >> 8) & 0xFF, sub, 0, 0, 0, 0});
}
// Expedited download of `bytes` (1, 2 or 4) bytes of v.
inline CanFrame download(int node, int index, int sub, int bytes, std::uint32_t v) {
  const int cmd = bytes == 1 ? 0x2F : bytes == 2 ? 0x2B : 0x23;
  return raw(static_cast<std::uint32_t>(0x600 + node),
             {cmd, index & 0xFF, (index >> 8) & 0xFF, sub, byte(v, 0), byte(v, 1), byte(v, 2),
              byte(v, 3)});
}

// Nodes 1 and 2 of the given personalities, booted at t = 1 s; `got` holds what the last
// call emitted.
struct VdBench {
  VirtualDrivesConfig cfg{};
  std::unique_ptr<VirtualDrives> vd;
  std::int64_t now = 1'000'000'000;
  CanFrame out[VirtualDrives::kMaxOut];
  std::vector<CanFrame> got;
  VdBench(Personality p1, Personality p2) {
    cfg.drive[0].node_id = 1;
    cfg.drive[1].node_id = 2;
    cfg.drive[0].personality = p1;
    cfg.drive[1].personality = p2;
    vd = std::make_unique<VirtualDrives>(cfg);
    take(vd->boot(now, out));
  }
  void take(int n) { got.assign(out, out + n); }
  const std::vector<CanFrame>& send(const CanFrame& f) {
    take(vd->handle(f, now, out));
    return got;
  }
  const std::vector<CanFrame>& poll(std::int64_t advance_ns) {
    now += advance_ns;
    take(vd->poll(now, out));
    return got;
  }
};

}  // namespace aslpd::sim::testing
