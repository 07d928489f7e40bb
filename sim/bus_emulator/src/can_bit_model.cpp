// The classic CAN frame, bit by bit (see can_bit_model.hpp).
#include "aslpd/sim/can_bit_model.hpp"

namespace aslpd::sim::canbits {

namespace {

constexpr std::uint16_t kCrc15Poly = 0x4599;

// Appends the `count` low bits of `value`, most significant first (CAN's order on the wire).
void put(Bits& out, int& n, std::uint32_t value, int count) noexcept {
  for (int i = count - 1; i >= 0; --i) {
    out[static_cast<std::size_t>(n++)] = static_cast<std::uint8_t>((value >> i) & 1u);
  }
}

// The stuffing rule over the bits of `in` (SOF..CRC), into `out` from index 0; returns the
// stuffed count. A stuff bit is the complement of the run it ends and counts as the first
// bit of the next run; a run of five ending on the last CRC bit still gets its stuff bit.
int stuff(const Bits& in, int n_in, Bits& out) noexcept {
  int n = 0;
  int run = 0;
  std::uint8_t last = 2;  // no previous bit
  for (int i = 0; i < n_in; ++i) {
    const std::uint8_t b = in[static_cast<std::size_t>(i)];
    out[static_cast<std::size_t>(n++)] = b;
    run = (b == last) ? run + 1 : 1;
    last = b;
    if (run == 5) {
      last = static_cast<std::uint8_t>(1u - b);
      out[static_cast<std::size_t>(n++)] = last;
      run = 1;
    }
  }
  return n;
}

}  // namespace

std::uint16_t crc15(const std::uint8_t* bits, int n) noexcept {
  // The shift-register form of ISO 11898-1 (CRC_RG), one input bit per step.
  std::uint16_t crc = 0;
  for (int i = 0; i < n; ++i) {
    const unsigned next = (bits[i] ^ (crc >> 14)) & 1u;
    crc = static_cast<std::uint16_t>((static_cast<unsigned>(crc) << 1) & 0x7FFFu);
    if (next != 0) crc = static_cast<std::uint16_t>(crc ^ kCrc15Poly);
  }
  return crc;
}

int data_bytes(const hal::CanFrame& f) noexcept {
  if ((f.flags & hal::can_flag::kRemote) != 0) return 0;
  return f.len > 8 ? 8 : f.len;
}

int stuffable_bits(const hal::CanFrame& f, Bits& out) noexcept {
  int n = 0;
  const std::uint32_t rtr = (f.flags & hal::can_flag::kRemote) != 0 ? 1u : 0u;
  // DLC: classic frames carry 0..8 (a remote frame its requested length).
  const std::uint32_t dlc = f.len > 8 ? 8u : f.len;
  put(out, n, 0, 1);  // SOF, dominant
  if (f.is_extended()) {
    const std::uint32_t id = f.id & 0x1FFFFFFFu;
    put(out, n, id >> 18, 11);  // base identifier
    put(out, n, 1, 1);          // SRR, recessive
    put(out, n, 1, 1);          // IDE, recessive: extended
    put(out, n, id & 0x3FFFFu, 18);
    put(out, n, rtr, 1);
    put(out, n, 0, 2);  // r1, r0: dominant
  } else {
    put(out, n, f.id & 0x7FFu, 11);
    put(out, n, rtr, 1);
    put(out, n, 0, 1);  // IDE, dominant: standard
    put(out, n, 0, 1);  // r0
  }
  put(out, n, dlc, 4);
  const int bytes = data_bytes(f);
  for (int i = 0; i < bytes; ++i) put(out, n, f.data[static_cast<std::size_t>(i)], 8);
  put(out, n, crc15(out.data(), n), 15);
  return n;
}

int wire_bits(const hal::CanFrame& f, Bits& out) noexcept {
  Bits raw{};
  const int n_raw = stuffable_bits(f, raw);
  int n = stuff(raw, n_raw, out);
  put(out, n, 1, 1);       // CRC delimiter
  put(out, n, 1, 1);       // ACK slot as the transmitter sends it (receivers pull it dominant)
  put(out, n, 1, 1);       // ACK delimiter
  put(out, n, 0x7Fu, 7);   // EOF
  put(out, n, 0x7u, 3);    // interframe space
  return n;
}

FrameBits frame_bits(const hal::CanFrame& f) noexcept {
  Bits wire{};
  const int total = wire_bits(f, wire);
  return {total - unstuffed_bits(f), total};
}

int unstuffed_bits(const hal::CanFrame& f) noexcept {
  return (f.is_extended() ? 54 : 34) + 8 * data_bytes(f) + kTailBits;
}

int davis_max_bits(const hal::CanFrame& f) noexcept {
  const int g = f.is_extended() ? 54 : 34;
  return unstuffed_bits(f) + (g + 8 * data_bytes(f) - 1) / 4;
}

std::uint32_t arbitration_key(const hal::CanFrame& f) noexcept {
  const std::uint32_t rtr = (f.flags & hal::can_flag::kRemote) != 0 ? 1u : 0u;
  if (f.is_extended()) {
    const std::uint32_t id = f.id & 0x1FFFFFFFu;
    return ((id >> 18) << 21) | (1u << 20) | (1u << 19) | ((id & 0x3FFFFu) << 1) | rtr;
  }
  // A standard frame has won by the time its IDE bit is sent: the rest of the key is 0.
  return ((f.id & 0x7FFu) << 21) | (rtr << 20);
}

}  // namespace aslpd::sim::canbits
