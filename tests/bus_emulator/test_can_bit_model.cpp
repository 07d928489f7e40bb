// The classic CAN bit model (sim/bus_emulator/can_bit_model.hpp) against references that do
// not come from it:
//  - four frames laid out bit by bit below, field by field, stuff bits in [brackets]; the
//    CRC field of each was computed with a separate Python long division (GF(2), generator
//    0xC599 = x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1) and is re-checked here by this
//    file's own long division (reference_crc15);
//  - the published check value of CRC-15/CAN: 0x059E over ASCII "123456789" (Greg Cook's
//    CRC RevEng catalogue, "CRC-15/CAN": width=15 poly=0x4599 init=0 refin=false
//    refout=false xorout=0 check=0x059e);
//  - the unstuffed lengths (44 + 8 s bits SOF..EOF standard, + 3 IFS) and the worst-case
//    stuff bits floor((g + 8 s - 1) / 4) of Davis et al. 2007 (g = 34 / 54);
//  - properties every stuffed frame must have (no six equal bits in a row up to the CRC
//    end; destuffed, it decodes back to the frame and its CRC residue is zero), checked by
//    a destuffer and decoder written here.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "aslpd/sim/can_bit_model.hpp"

namespace aslpd::sim {
namespace {

using canbits::Bits;

hal::CanFrame frame(std::uint32_t id, std::vector<std::uint8_t> data, bool ext = false, bool rtr = false) {
  hal::CanFrame f{};
  f.id = id;
  f.len = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) f.data[i] = data[i];
  if (ext) f.flags |= hal::can_flag::kExtended;
  if (rtr) f.flags |= hal::can_flag::kRemote;
  return f;
}

// A hand-written stuffed stream SOF..CRC ("0 1 [0]", spaces ignored, stuff bits bracketed)
// followed by the fixed tail: CRC delimiter, ACK slot, ACK delimiter, EOF, IFS, all 1.
struct Hand {
  std::string wire;  // '0'/'1' per bit on the wire
  int stuff = 0;
};
Hand hand(const std::string& s) {
  Hand h;
  bool in_stuff = false;
  for (char c : s) {
    if (c == '[') in_stuff = true;
    if (c == ']') in_stuff = false;
    if (c == '0' || c == '1') {
      h.wire += c;
      h.stuff += in_stuff ? 1 : 0;
    }
  }
  h.wire += "1" "1" "1" "1111111" "111";
  return h;
}
std::string as_string(const Bits& b, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += b[static_cast<std::size_t>(i)] != 0 ? '1' : '0';
  return s;
}

// CRC-15 by polynomial long division (message * x^15 mod g), not the shift register.
std::uint16_t reference_crc15(const std::vector<int>& msg) {
  const std::uint32_t g = 0xC599;  // 16 bits: x^15 .. 1
  std::vector<int> m(msg);
  m.resize(msg.size() + 15, 0);
  for (std::size_t i = 0; i < msg.size(); ++i) {
    if (m[i] == 0) continue;
    for (int j = 0; j < 16; ++j) m[i + static_cast<std::size_t>(j)] ^= static_cast<int>((g >> (15 - j)) & 1u);
  }
  std::uint16_t r = 0;
  for (std::size_t i = msg.size(); i < m.size(); ++i) r = static_cast<std::uint16_t>((r << 1) | m[i]);
  return r;
}
std::vector<int> bits_of(const std::string& s) {
  std::vector<int> v;
  for (char c : s) v.push_back(c == '1' ? 1 : 0);
  return v;
}

TEST(CanBitModel, Crc15MatchesThePublishedCheckValueAndALongDivision) {
  std::vector<int> msg;
  std::vector<std::uint8_t> raw;
  for (char c : std::string("123456789")) {
    for (int i = 7; i >= 0; --i) {
      msg.push_back((static_cast<unsigned char>(c) >> i) & 1);
      raw.push_back(static_cast<std::uint8_t>((static_cast<unsigned char>(c) >> i) & 1));
    }
  }
  EXPECT_EQ(reference_crc15(msg), 0x059E);
  EXPECT_EQ(canbits::crc15(raw.data(), static_cast<int>(raw.size())), 0x059E);
  std::mt19937 rng(7);
  for (int k = 0; k < 200; ++k) {
    const int n = static_cast<int>(rng() % 120) + 1;
    std::vector<int> m;
    std::vector<std::uint8_t> r;
    for (int i = 0; i < n; ++i) {
      m.push_back(static_cast<int>(rng() & 1u));
      r.push_back(static_cast<std::uint8_t>(m.back()));
    }
    ASSERT_EQ(canbits::crc15(r.data(), n), reference_crc15(m)) << "n " << n;
  }
}

struct Worked {
  const char* name;
  hal::CanFrame f;
  const char* stream;  // SOF..CRC, stuffed, by hand
  int total_bits;      // counted by hand: stuffable + stuff + 13
  std::uint16_t crc;
};

// The worked examples, one field per group (stuff bits in the group of the bit whose run
// of five they end). Standard: SOF | 11 id | RTR IDE r0 | DLC | data bytes | CRC-15.
// Extended: SOF | 11 base id | SRR IDE | 18 ext id | RTR r1 r0 | DLC | data | CRC-15.
// Totals: stuffable bits (34 + 8 s / 54 + 8 s) + stuff bits + 13 tail bits.
const Worked kWorked[] = {
    // id 0x000, DLC 0: 34 dominant bits (the CRC of all zeros is 0). The stuff bit (1)
    // after every five 0s ends after the 5th, 10th, ..., 30th bit: 6; 34 + 6 + 13 = 53.
    // (Not the worst case: runs of five where each stuff bit starts a run of its own
    // value give one every four bits, which the Davis bound (34 - 1) / 4 = 8 allows.)
    {"id 0x000 DLC 0", frame(0x000, {}),
     "0 0000[1]00000[1]00 000[1] 0000 0[1]00000[1]00000[1]0000", 53, 0x0000},
    // id 0x7FF, DLC 8, data FF x 8, CRC 0x4C89 = 100110010001001. Id: 11 ones after SOF
    // -> 2 stuff bits. The DLC 1000 ends dominant, so the 64 data ones are runs of five
    // each ended by a 0: 12 in the data; the last four data ones and the CRC's first 1
    // make a 13th run: 2 + 12 + 1 = 15; 98 + 15 + 13 = 126.
    {"id 0x7FF DLC 8 FF..", frame(0x7FF, {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}),
     "0 11111[0]11111[0]1 000 1000 "
     "11111[0]111 11[0]11111[0]1 1111[0]1111 1[0]11111[0]11 "
     "111[0]11111[0] 11111[0]111 11[0]11111[0]1 1111[0]1111 "
     "1[0]00110010001001",
     126, 0x4C89},
    // SYNC, id 0x080 DLC 0, CRC 0x1C05 = 001110000000101. SOF and the id's leading 000
    // and its trailing 0000000 with RTR IDE r0 and the all-0 DLC are long dominant runs:
    // 1 + 1 + 1 in id/control/DLC, 1 in the CRC's 0000000: 4; 34 + 4 + 13 = 51.
    {"SYNC 0x080 DLC 0", frame(0x080, {}),
     "0 000100000[1]00 000[1] 0000 0[1]011100000[1]00101", 51, 0x1C05},
    // A TPDO, id 0x181 DLC 4 data 37 02 00 10, CRC 0x560B = 101011000001011. Stuff: id 1,
    // 02 1, 00 1, 10 1, CRC 1 = 5; 34 + 32 + 5 + 13 = 84.
    {"TPDO 0x181 DLC 4", frame(0x181, {0x37, 0x02, 0x00, 0x10}),
     "0 001100000[1]01 000 0100 00110111 00000[1]010 0000[1]0000 0[1]0010000 "
     "10101100000[1]1011",
     84, 0x560B},
    // The rule that a stuff bit counts toward the next run: id 0x555 (alternating, no
    // stuffing) DLC 2 data 07 C1, CRC 0x53AB = 101001110101011. RTR IDE r0 000 and the
    // DLC's 00 are five 0s -> [1]; the DLC's last 0 and 07's 0000 -> [1]; 07's 111 and C1's
    // 11 -> [0]; and that [0] with C1's next four 0s is a run of five -> [1] after only
    // four data bits (a model that restarts the count after a stuff bit puts it one later).
    // 4 stuff bits; 34 + 16 + 4 + 13 = 67.
    {"id 0x555 DLC 2 07 C1", frame(0x555, {0x07, 0xC1}),
     "0 10101010101 000 00[1]10 0000[1]0111 11[0]0000[1]01 101001110101011", 67, 0x53AB},
    // Stuffing reaches to the last CRC bit: id 0x104 DLC 0, CRC 0x75DF = 111010111011111
    // ends in five 1s, so a stuff bit (0) follows the CRC, before the recessive delimiter.
    // Stuff: id's 00000 [1]; its 00 with RTR IDE r0 [1]; after the CRC [0]: 3; 34 + 3 + 13 = 50.
    {"id 0x104 DLC 0", frame(0x104, {}), "0 00100000[1]100 000[1] 0000 111010111011111[0]", 50, 0x75DF},
    // Extended 0x18FF1234 (base 0x63F = 11000111111, ext 0x31234 = 110001001000110100)
    // DLC 1 data 55, CRC 0x07D0 = 000011111010000. Stuff: base id's 11111 1; its last 1
    // with SRR IDE (both recessive) and the ext id's leading 11: 1; RTR r1 r0 000 after
    // the ext id's trailing 00: 1; the CRC's 11111: 1. 4; 54 + 8 + 4 + 13 = 79.
    {"ext 0x18FF1234 DLC 1", frame(0x18FF1234, {0x55}, true),
     "0 1100011111[0]1 11 11[0]0001001000110100 000[1] 0001 01010101 000011111[0]010000", 79,
     0x07D0},
};

TEST(CanBitModel, WorkedExamplesBitByBit) {
  for (const Worked& w : kWorked) {
    const Hand h = hand(w.stream);
    ASSERT_EQ(static_cast<int>(h.wire.size()), w.total_bits) << w.name << ": the hand count";
    Bits out{};
    const int n = canbits::wire_bits(w.f, out);
    EXPECT_EQ(as_string(out, n), h.wire) << w.name;
    const canbits::FrameBits fb = canbits::frame_bits(w.f);
    EXPECT_EQ(fb.total_bits, w.total_bits) << w.name;
    EXPECT_EQ(fb.stuff_bits, h.stuff) << w.name;
    // The CRC written in the example is what the long division gives over SOF..data.
    Bits raw{};
    const int n_raw = canbits::stuffable_bits(w.f, raw);
    const std::string unstuffed = as_string(raw, n_raw);
    EXPECT_EQ(reference_crc15(bits_of(unstuffed.substr(0, static_cast<std::size_t>(n_raw - 15)))), w.crc)
        << w.name;
  }
}

TEST(CanBitModel, UnstuffedLengthsAndTheDavisBound) {
  // 44 + 8 s from SOF to EOF, + 3 IFS: 111 for 8 bytes; worst case 111 + 24 = 135.
  const auto f8 = frame(0x123, {1, 2, 3, 4, 5, 6, 7, 8});
  EXPECT_EQ(canbits::unstuffed_bits(f8), 111);
  EXPECT_EQ(canbits::davis_max_bits(f8), 135);
  EXPECT_EQ(canbits::unstuffed_bits(frame(0x123, {})), 47);
  EXPECT_EQ(canbits::davis_max_bits(frame(0x123, {})), 55);
  // Extended: 64 + 8 s + 3; 8 bytes: 131 + (54 + 63) / 4 = 160.
  const auto e8 = frame(0x1234567, {1, 2, 3, 4, 5, 6, 7, 8}, true);
  EXPECT_EQ(canbits::unstuffed_bits(e8), 131);
  EXPECT_EQ(canbits::davis_max_bits(e8), 160);
  // A remote frame carries no data whatever its DLC.
  auto r = frame(0x123, {0, 0, 0, 0}, false, true);
  EXPECT_EQ(canbits::unstuffed_bits(r), 47);
}

// Destuffs SOF..CRC of a wire stream, checking the rule (a stuff bit after every five equal
// bits is their complement) and that no six equal bits appear; returns the unstuffed bits.
std::string destuff(const std::string& wire, int unstuffed_len, bool& ok) {
  std::string out;
  std::size_t i = 0;
  int run = 0;
  char last = 'x';
  ok = true;
  while (static_cast<int>(out.size()) < unstuffed_len && i < wire.size()) {
    const char b = wire[i++];
    out += b;
    run = b == last ? run + 1 : 1;
    last = b;
    if (run == 5) {
      if (i >= wire.size() || wire[i] == b) ok = false;
      last = wire[i++];
      run = 1;
    }
  }
  return out;
}
std::uint32_t field(const std::string& s, std::size_t at, std::size_t n) {
  return static_cast<std::uint32_t>(std::stoul(s.substr(at, n), nullptr, 2));
}

TEST(CanBitModel, RandomFramesLieBetweenTheUnstuffedLengthAndTheDavisBoundAndDecodeBack) {
  std::mt19937 rng(20);
  int max_std8 = 0;
  for (int k = 0; k < 20000; ++k) {
    const bool ext = (rng() & 1u) != 0;
    const bool rtr = rng() % 8 == 0;
    std::vector<std::uint8_t> data(rng() % 9);
    // Biased bytes (0x00, 0xFF, 0x0F, 0xF0 often) to reach long runs.
    const std::uint8_t pick[] = {0x00, 0xFF, 0x0F, 0xF0, 0x07, 0xE0, 0x83, 0x3E};
    for (auto& d : data) d = rng() % 2 == 0 ? pick[rng() % 8] : static_cast<std::uint8_t>(rng());
    const std::uint32_t id = ext ? (rng() & 0x1FFFFFFFu) : (rng() % 4 == 0 ? (rng() % 2) * 0x7FF : rng() & 0x7FFu);
    const hal::CanFrame f = frame(id, data, ext, rtr);
    const canbits::FrameBits fb = canbits::frame_bits(f);
    ASSERT_GE(fb.total_bits, canbits::unstuffed_bits(f));
    ASSERT_LE(fb.total_bits, canbits::davis_max_bits(f));
    if (!ext && !rtr && data.size() == 8 && fb.total_bits > max_std8) max_std8 = fb.total_bits;
    Bits out{};
    const int n = canbits::wire_bits(f, out);
    ASSERT_EQ(n, fb.total_bits);
    const std::string wire = as_string(out, n);
    const int g = ext ? 54 : 34;
    const int s = rtr ? 0 : static_cast<int>(data.size());
    bool ok = false;
    const std::string u = destuff(wire, g + 8 * s, ok);
    ASSERT_TRUE(ok) << "stuffing rule broken for id " << id;
    ASSERT_EQ(static_cast<int>(u.size()), g + 8 * s);
    // CRC residue over SOF..CRC is zero.
    ASSERT_EQ(reference_crc15(bits_of(u)), 0) << "id " << id;
    // Fields decode back.
    ASSERT_EQ(u[0], '0');
    std::size_t at = 12;
    std::uint32_t got_id = field(u, 1, 11);
    if (ext) {
      ASSERT_EQ(u.substr(12, 2), "11");  // SRR, IDE
      got_id = (got_id << 18) | field(u, 14, 18);
      at = 32;
    }
    ASSERT_EQ(got_id, id);
    ASSERT_EQ(u[at], rtr ? '1' : '0');
    ASSERT_EQ(field(u, at + (ext ? 3 : 3), 4), data.size());
    for (int b = 0; b < s; ++b) {
      ASSERT_EQ(field(u, at + 7 + static_cast<std::size_t>(8 * b), 8), data[static_cast<std::size_t>(b)]);
    }
    // The tail: 13 recessive bits right after the stuffed CRC.
    ASSERT_EQ(wire.substr(wire.size() - 13), "1111111111111");
  }
  std::printf("longest standard 8-byte frame seen: %d bits (bound 135)\n", max_std8);
}

TEST(CanBitModel, ArbitrationKeyOrdersLikeTheWire) {
  using canbits::arbitration_key;
  EXPECT_LT(arbitration_key(frame(0x100, {})), arbitration_key(frame(0x101, {})));
  // Standard before extended with the same 11 base bits, whether data or remote.
  EXPECT_LT(arbitration_key(frame(0x100, {})), arbitration_key(frame(0x100u << 18, {}, true)));
  EXPECT_LT(arbitration_key(frame(0x100, {}, false, true)), arbitration_key(frame(0x100u << 18, {}, true)));
  // But an extended frame with a lower base id beats a standard one.
  EXPECT_LT(arbitration_key(frame(0x0FFu << 18 | 0x3FFFF, {}, true)), arbitration_key(frame(0x100, {})));
  // Data before remote.
  EXPECT_LT(arbitration_key(frame(0x100, {})), arbitration_key(frame(0x100, {}, false, true)));
  EXPECT_LT(arbitration_key(frame(0x1234, {}, true)), arbitration_key(frame(0x1234, {}, true, true)));
  EXPECT_LT(arbitration_key(frame(0x1234, {}, true)), arbitration_key(frame(0x1235, {}, true)));
}

TEST(CanBitModel, BitTimes) {
  EXPECT_EQ(canbits::bits_to_ns(111, 1'000'000), 111'000);
  EXPECT_EQ(canbits::bits_to_ns(111, 125'000), 888'000);
  EXPECT_EQ(canbits::bits_to_ns(1, 3'000'000), 334);  // rounded up: never faster than real
}

}  // namespace
}  // namespace aslpd::sim
