// The classic CAN frame layout the CANopen fuzz targets read from their input
// (fuzz_cia402_master.cpp, fuzz_virtual_drives.cpp) and the seed generator writes:
//   [u8 service][u8 node][u8 len][min(len % 9, 8) bytes]
// service bit 7 set: the id is raw, ((service & 0x0F) << 7) | (node & 0x7F): every 11-bit id;
// clear: service % 8 picks the CANopen service the drives and master use and the node is
// node & 0x7F (0 and > the configured nodes are legal input: the decoders must refuse them):
//   0 NMT 0x000, 1 EMCY 0x080+n, 2 TPDO1 0x180+n, 3 RPDO1 0x200+n, 4 TPDO2 0x280+n,
//   5 SDO reply 0x580+n, 6 SDO request 0x600+n, 7 heartbeat 0x700+n.
#pragma once

#include <vector>

#include "aslpd/hal/can_frame.hpp"
#include "fuzz_common.hpp"

namespace aslpd::fuzz {

inline hal::CanFrame read_can_frame(Bytes& in) {
  static constexpr std::uint32_t kBase[8] = {0x000, 0x080, 0x180, 0x200,
                                             0x280, 0x580, 0x600, 0x700};
  hal::CanFrame f{};
  const std::uint8_t service = in.u8();
  const std::uint8_t node = in.u8() & 0x7Fu;
  if ((service & 0x80u) != 0) {
    f.id = (static_cast<std::uint32_t>(service & 0x0Fu) << 7) | node;
  } else {
    f.id = kBase[service % 8u] + (service % 8u == 0 ? 0u : node);
  }
  f.len = static_cast<std::uint8_t>(in.u8() % 9u);
  for (std::size_t i = 0; i < f.len; ++i) f.data[i] = in.u8();
  return f;
}

// The inverse, for seeds: always the raw-id form, so any classic frame round-trips.
inline void write_can_frame(const hal::CanFrame& f, std::vector<std::uint8_t>& out) {
  out.push_back(static_cast<std::uint8_t>(0x80u | ((f.id >> 7) & 0x0Fu)));
  out.push_back(static_cast<std::uint8_t>(f.id & 0x7Fu));
  out.push_back(f.len);
  for (std::size_t i = 0; i < f.len && i < 8; ++i) out.push_back(f.data[i]);
}

// A frame the master or a drive may put on the bus: classic, 11-bit, at most 8 bytes.
inline bool plausible_classic(const hal::CanFrame& f) {
  return !f.is_fd() && !f.is_extended() && !f.is_error() && f.len <= 8 && f.id <= 0x7FFu;
}

}  // namespace aslpd::fuzz
