// Each virtual-drive personality's EDS (sim/virtual_drives/eds, written by hand as a vendor
// would) against the virtual drive of that personality (sim/virtual_drives, its dictionary
// written separately): every object the EDS lists answers an SDO upload (CiA 301 expedited
// upload request 0x40) with the EDS's DefaultValue where that is a constant, refuses a
// download when the EDS says ro/const, and the CiA 402 objects we use that the EDS leaves out
// are absent (abort 0x06020000). Raw frames only, no master code.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "aslpd/eds/eds.hpp"
#include "aslpd/sim/virtual_drives.hpp"

namespace aslpd::sim {
namespace {

constexpr std::uint32_t kAbortNoObject = 0x06020000u;
constexpr std::uint32_t kAbortNoSub = 0x06090011u;
constexpr std::uint32_t kAbortReadOnly = 0x06010002u;
constexpr int kNode = 1;

CanFrame sdo_request(int cmd, int index, int sub, std::uint32_t v = 0) {
  CanFrame f{};
  f.id = 0x600u + kNode;
  f.len = 8;
  const int bytes[8] = {cmd,
                        index & 0xFF,
                        (index >> 8) & 0xFF,
                        sub,
                        static_cast<int>(v & 0xFF),
                        static_cast<int>((v >> 8) & 0xFF),
                        static_cast<int>((v >> 16) & 0xFF),
                        static_cast<int>((v >> 24) & 0xFF)};
  for (std::size_t i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(bytes[i]);
  return f;
}

std::uint32_t le32(const CanFrame& f) {
  return static_cast<std::uint32_t>(f.data[4]) | (static_cast<std::uint32_t>(f.data[5]) << 8) |
         (static_cast<std::uint32_t>(f.data[6]) << 16) |
         (static_cast<std::uint32_t>(f.data[7]) << 24);
}

// One drive of personality p on node 1, booted, answering SDOs (slow ones waited for).
struct Probe {
  VirtualDrivesConfig cfg{};
  std::unique_ptr<VirtualDrives> vd;
  std::int64_t now = 1'000'000'000;
  CanFrame out[VirtualDrives::kMaxOut];

  explicit Probe(Personality p) {
    cfg.count = 1;
    cfg.drive[0].node_id = kNode;
    cfg.drive[0].personality = p;
    vd = std::make_unique<VirtualDrives>(cfg);
    bool booted = false;
    for (int n = vd->boot(now, out), t = 0; t < 1000 && !booted; ++t) {
      for (int k = 0; k < n; ++k) booted = booted || out[k].id == 0x700u + kNode;
      now += 10'000'000;  // slow-boot: the boot-up comes seconds later
      n = booted ? 0 : vd->poll(now, out);
    }
    EXPECT_TRUE(booted) << to_string(p);
  }
  // The SDO reply to f (slow-sdo: polled for up to 1 s).
  bool ask(const CanFrame& f, CanFrame& reply) {
    int n = vd->handle(f, now, out);
    for (int t = 0; t < 200; ++t) {
      for (int k = 0; k < n; ++k) {
        if (out[k].id == 0x580u + kNode) {
          reply = out[k];
          return true;
        }
      }
      now += 5'000'000;
      n = vd->poll(now, out);
    }
    return false;
  }
};

std::string hex(int index, int sub) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%04X:%02X", index, sub);
  return b;
}

// Values the drive changes by itself (state, measurements): their EDS DefaultValue is the
// value at power-on only, not what an upload after boot returns.
const std::set<std::uint16_t> kLive = {0x1001, 0x603F, 0x6041, 0x6061, 0x6064, 0x606C, 0x6077};

// The CiA 301 / 402 objects the master reads or writes (and a few it never uses), each
// required to be absent from the drive when its EDS does not list it.
const std::uint16_t kProbedAbsent[] = {
    0x1006, 0x1016, 0x1017, 0x1400, 0x1401, 0x1402, 0x1403, 0x1600, 0x1601, 0x1602, 0x1603, 0x1800,
    0x1801, 0x1802, 0x1803, 0x1A00, 0x1A01, 0x1A02, 0x1A03, 0x6007, 0x603F, 0x6040, 0x6041, 0x605A,
    0x6060, 0x6061, 0x6064, 0x606C, 0x6071, 0x6072, 0x6073, 0x6075, 0x6076, 0x6077, 0x607F, 0x6080,
    0x6081, 0x6083, 0x608F, 0x6091, 0x60A9, 0x60C2, 0x60F4, 0x60FE, 0x60FF, 0x6502};

class EdsPersonality : public ::testing::TestWithParam<Personality> {};

TEST_P(EdsPersonality, EdsAndVirtualDriveAgree) {
  const Personality p = GetParam();
  const std::string path =
      std::string(ASLPD_SOURCE_DIR) + "/sim/virtual_drives/eds/" + to_string(p) + ".eds";
  const eds::ParseResult r = eds::parse_file(path, kNode);
  ASSERT_TRUE(r.ok()) << r.error;
  const eds::Eds& e = r.eds;
  ASSERT_FALSE(e.objects.empty());
  Probe drive(p);
  int probed = 0;
  for (const auto& [index, entry] : e.objects) {
    EXPECT_TRUE(e.listed.count(index))
        << path << ": [" << entry.main.section << "] in no object list";
    std::vector<const eds::Object*> records;
    if (entry.subs.empty()) records.push_back(&entry.main);
    for (const auto& [sub, o] : entry.subs) records.push_back(&o);
    for (const eds::Object* o : records) {
      const std::string at = e.where(*o) + " " + hex(o->index, o->sub);
      CanFrame rep{};
      ASSERT_TRUE(drive.ask(sdo_request(0x40, o->index, o->sub), rep)) << at << ": no reply";
      ASSERT_NE(rep.data[0], 0x80) << at << ": upload aborted 0x" << std::hex << le32(rep);
      ASSERT_EQ(rep.data[0] & 0xF3, 0x43) << at << ": not an expedited upload reply";
      ++probed;
      const int bytes = 4 - ((rep.data[0] >> 2) & 3);
      const std::uint32_t mask = bytes == 4 ? 0xFFFFFFFFu : (1u << (8 * bytes)) - 1u;
      if (o->has_default && !kLive.count(o->index)) {
        EXPECT_EQ(le32(rep) & mask, static_cast<std::uint32_t>(o->default_value) & mask)
            << at << ": DefaultValue " << o->default_value;
      }
      if (!eds::writable(o->access)) {
        ASSERT_TRUE(drive.ask(sdo_request(0x23, o->index, o->sub, 0), rep)) << at;
        EXPECT_EQ(rep.data[0], 0x80) << at << ": " << eds::to_string(o->access) << " but written";
        EXPECT_EQ(le32(rep), kAbortReadOnly) << at << ": " << std::hex << le32(rep);
      }
    }
    if (!entry.subs.empty()) {
      // A sub-index past the EDS's last one: the drive has no such sub either.
      const int past = entry.subs.rbegin()->first + 1;
      CanFrame rep{};
      ASSERT_TRUE(drive.ask(sdo_request(0x40, index, past), rep));
      EXPECT_EQ(le32(rep), kAbortNoSub) << path << ": " << hex(index, past) << " answers";
    }
  }
  EXPECT_GT(probed, 40);
  for (std::uint16_t index : kProbedAbsent) {
    if (e.has(index)) continue;
    CanFrame rep{};
    ASSERT_TRUE(drive.ask(sdo_request(0x40, index, 0), rep));
    EXPECT_EQ(rep.data[0], 0x80) << path << ": 0x" << std::hex << index
                                 << " not in the EDS, but the drive has it";
    EXPECT_EQ(le32(rep), kAbortNoObject) << path << ": 0x" << std::hex << index;
  }
}

INSTANTIATE_TEST_SUITE_P(All, EdsPersonality, ::testing::ValuesIn(kPersonalities),
                         [](const ::testing::TestParamInfo<Personality>& i) {
                           std::string n = to_string(i.param);
                           for (char& c : n) c = c == '-' ? '_' : c;
                           return n;
                         });

}  // namespace
}  // namespace aslpd::sim
