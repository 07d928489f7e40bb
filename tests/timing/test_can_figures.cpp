// The timing tool's CAN-path figures: the CiA 402 bus load and bus-limited
// rate against numbers worked out by hand from the classic CAN frame format,
// the per-cycle order statistics, and that timing.json carries every CAN
// figure (read back with a small hand-written JSON reader). No timing here.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "can_path.hpp"
#include "report.hpp"

namespace {

using namespace aslpd::timing;

// Classic CAN, 11-bit id, n data bytes: SOF 1 + id 11 + RTR 1 + IDE 1 + r0 1 +
// DLC 4 + data 8n + CRC 15 = 34 + 8n bits that bit stuffing applies to, at
// worst one stuff bit per 4 after the first: floor((34 + 8n - 1) / 4); then
// CRC delimiter 1 + ACK 2 + EOF 7 + interframe space 3 = 13 fixed bits.
//   SYNC      n = 0: 34 +  0 +  8 + 13 =  55
//   RPDO1     n = 4: 34 + 32 + 16 + 13 =  95   (controlword + target torque)
//   TPDO1     n = 8: 34 + 64 + 24 + 13 = 135   (position + velocity)
//   TPDO2     n = 2: 34 + 16 + 12 + 13 =  75   (statusword)
//   heartbeat n = 1: 34 +  8 + 10 + 13 =  65
// Two drives: 55 + 2 (95 + 135) = 515 bits per cycle (issue 5's figure);
// six drives: 55 + 6 x 230 = 1435.
TEST(CanFigures, BusLoadOfTwoDrivesMatchesTheHandCount) {
  const BusFigures b = cia402_bus_figures(timing_cia402_config(2), 1000.0);
  EXPECT_EQ(b.drives, 2);
  EXPECT_EQ(b.bits_per_cycle, 515);
  EXPECT_DOUBLE_EQ(b.bitrate_bps, 1e6);
  EXPECT_NEAR(b.cycle_bus_time_s, 515e-6, 1e-12);
  EXPECT_NEAR(b.max_rate_hz, 1941.747572815534, 1e-9);  // 1e6 / 515
  // 515 bits x 1000 Hz + 3 heartbeats (2 drives + master) x 65 bits x 10 Hz, over 1e6.
  EXPECT_NEAR(b.load, (515.0 * 1000.0 + 3.0 * 65.0 * 10.0) / 1e6, 1e-12);
  EXPECT_DOUBLE_EQ(b.rate_hz, 1000.0);
}

TEST(CanFigures, BusLoadOfSixDrivesDoesNotFitOneMegabitAtOneKilohertz) {
  const BusFigures b = cia402_bus_figures(timing_cia402_config(6), 1000.0);
  EXPECT_EQ(b.drives, 6);
  EXPECT_EQ(b.bits_per_cycle, 1435);
  EXPECT_NEAR(b.max_rate_hz, 696.8641114982578, 1e-9);                      // 1e6 / 1435
  EXPECT_NEAR(b.load, (1435.0 * 1000.0 + 7.0 * 65.0 * 10.0) / 1e6, 1e-12);  // 1.43955
  EXPECT_GT(b.load, 1.0);
}

TEST(CanFigures, CyclicStatuswordAddsOneTpdo2PerDrive) {
  aslpd::cia402::Cia402Config c = timing_cia402_config(2);
  c.statusword_cyclic = true;
  const BusFigures b = cia402_bus_figures(c, 500.0);
  EXPECT_TRUE(b.statusword_cyclic);
  EXPECT_EQ(b.bits_per_cycle, 515 + 2 * 75);  // 665
  EXPECT_NEAR(b.max_rate_hz, 1e6 / 665.0, 1e-9);
  EXPECT_NEAR(b.load, (665.0 * 500.0 + 3.0 * 65.0 * 10.0) / 1e6, 1e-12);
}

TEST(CanFigures, SixDrivesAreMeasuredAtTheHighestRateTheHalAccepts) {
  // max_bus_load 0.6: 1435 r / 1e6 + 0.00455 <= 0.6 holds for r = 400 (0.57855),
  // not for 450 (0.65030); two drives fit at 1 kHz (0.51695).
  EXPECT_DOUBLE_EQ(cia402_plant_rate_hz(timing_cia402_config(6), 1000.0), 400.0);
  EXPECT_DOUBLE_EQ(cia402_plant_rate_hz(timing_cia402_config(2), 1000.0), 1000.0);
}

TEST(CanFigures, MeasuredConfigurationHasDistinctNodeIds) {
  const aslpd::cia402::Cia402Config c = timing_cia402_config(6);
  ASSERT_EQ(c.drives, 6);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(c.drive[i].node_id, i + 1);
}

TEST(CanFigures, CycleStatsAreNearestRankOrderStatistics) {
  std::vector<std::int64_t> v;
  for (int i = 100; i >= 1; --i) v.push_back(i * 1000);  // 1..100 us, reversed
  const CycleStats s = cycle_stats(v);
  EXPECT_EQ(s.cycles, 100u);
  EXPECT_EQ(s.p50_ns, 50'000);  // rank ceil(0.5 x 100) = 50
  EXPECT_EQ(s.p99_ns, 99'000);  // rank 99
  EXPECT_EQ(s.max_ns, 100'000);
  EXPECT_DOUBLE_EQ(s.mean_ns, 50'500.0);
  EXPECT_NEAR(s.per_s, 1e9 / 50'500.0, 1e-9);
  const CycleStats one = cycle_stats({7});
  EXPECT_EQ(one.p50_ns, 7);
  EXPECT_EQ(one.p99_ns, 7);
}

// ---- a small JSON reader, enough for timing.json ----
struct Json {
  enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = kNull;
  bool b = false;
  double num = 0.0;
  std::string str;
  std::vector<Json> arr;
  std::map<std::string, Json> obj;
  const Json& operator[](const std::string& k) const {
    static const Json missing{};
    const auto it = obj.find(k);
    if (it == obj.end()) ADD_FAILURE() << "missing key " << k;
    return it == obj.end() ? missing : it->second;
  }
  bool has(const std::string& k) const { return obj.count(k) != 0; }
};

class Reader {
 public:
  explicit Reader(std::string text) : t_(std::move(text)) {}
  bool parse(Json& out) {
    if (!value(out)) return false;
    ws();
    return i_ == t_.size();
  }

 private:
  void ws() {
    while (i_ < t_.size() && std::isspace(static_cast<unsigned char>(t_[i_]))) ++i_;
  }
  bool lit(const char* w) {
    const std::string s(w);
    if (t_.compare(i_, s.size(), s) != 0) return false;
    i_ += s.size();
    return true;
  }
  bool string(std::string& out) {
    if (t_[i_] != '"') return false;
    for (++i_; i_ < t_.size(); ++i_) {
      const char c = t_[i_];
      if (c == '"') {
        ++i_;
        return true;
      }
      if (c == '\\') {
        if (++i_ >= t_.size()) return false;
        if (t_[i_] == 'u') {
          if (i_ + 4 >= t_.size()) return false;
          out += static_cast<char>(std::stoi(t_.substr(i_ + 1, 4), nullptr, 16));
          i_ += 4;
        } else {
          out += t_[i_];
        }
      } else {
        out += c;
      }
    }
    return false;
  }
  bool value(Json& v) {
    ws();
    if (i_ >= t_.size()) return false;
    const char c = t_[i_];
    if (c == '{') {
      v.kind = Json::kObject;
      ++i_;
      ws();
      if (t_[i_] == '}') return ++i_, true;
      for (;;) {
        ws();
        std::string k;
        if (!string(k)) return false;
        ws();
        if (t_[i_++] != ':') return false;
        if (!value(v.obj[k])) return false;
        ws();
        if (t_[i_] == ',') {
          ++i_;
          continue;
        }
        return t_[i_++] == '}';
      }
    }
    if (c == '[') {
      v.kind = Json::kArray;
      ++i_;
      ws();
      if (t_[i_] == ']') return ++i_, true;
      for (;;) {
        v.arr.emplace_back();
        if (!value(v.arr.back())) return false;
        ws();
        if (t_[i_] == ',') {
          ++i_;
          continue;
        }
        return t_[i_++] == ']';
      }
    }
    if (c == '"') {
      v.kind = Json::kString;
      return string(v.str);
    }
    if (lit("true")) return v.kind = Json::kBool, v.b = true, true;
    if (lit("false")) return v.kind = Json::kBool, v.b = false, true;
    if (lit("null")) return v.kind = Json::kNull, true;
    std::size_t used = 0;
    try {
      v.num = std::stod(t_.substr(i_, 40), &used);
    } catch (...) {
      return false;
    }
    v.kind = Json::kNumber;
    i_ += used;
    return used > 0;
  }
  std::string t_;
  std::size_t i_ = 0;
};

CycleStats stats(std::int64_t p50, std::int64_t p99, std::int64_t max, double mean) {
  CycleStats s{};
  s.cycles = 1000;
  s.p50_ns = p50;
  s.p99_ns = p99;
  s.max_ns = max;
  s.mean_ns = mean;
  s.per_s = 1e9 / mean;
  return s;
}

TEST(CanFigures, TimingJsonCarriesEveryCanFigure) {
  Report rep;
  rep.machine = {{"cpu_model", "test cpu"}};
  CanSection& can = rep.can;
  can.available = true;
  can.iface = "vcan0";
  can.ran_in = "vm";
  can.cycles = 1000;
  can.repeats = 2;
  CanCase c{};
  c.name = "cia402";
  c.drives = 2;
  c.plant_rate_hz = 1000.0;
  c.frames = "2 x RPDO1 + SYNC out, 2 x TPDO1 in";
  c.has_bus = true;
  c.bus = cia402_bus_figures(timing_cia402_config(2), 1000.0);
  // Distinct values everywhere, so a figure written in the wrong place shows.
  c.runs.push_back({0, "", stats(101'000, 303'000, 909'000, 111'000.0),
                    stats(50'000, 100'000, 300'000, 55'000.0)});
  c.runs.push_back({1, "", stats(121'000, 363'000, 999'000, 131'000.0),
                    stats(60'000, 110'000, 330'000, 65'000.0)});
  can.cases.push_back(c);
  CanCase f = c;
  f.runs.push_back({2, "floor: echo failed", {}, {}});
  f.name = "lockstep";
  f.has_bus = false;
  can.cases.push_back(f);

  const std::string path = ::testing::TempDir() + "/timing_can_test.json";
  ASSERT_TRUE(write_json(rep, path));
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  Json root;
  ASSERT_TRUE(Reader(text.str()).parse(root)) << text.str();

  const Json& j = root["can"];
  EXPECT_TRUE(j["available"].b);
  EXPECT_TRUE(j["ran_in_vm"].b);
  EXPECT_EQ(j["ran_in"].str, "vm");
  EXPECT_EQ(j["iface"].str, "vcan0");
  EXPECT_EQ(j["cycles"].num, 1000);
  EXPECT_EQ(j["repeats"].num, 2);
  ASSERT_EQ(j["cases"].arr.size(), 2u);
  const Json& k = j["cases"].arr[0];
  EXPECT_EQ(k["name"].str, "cia402");
  EXPECT_EQ(k["drives"].num, 2);
  EXPECT_EQ(k["plant_rate_hz"].num, 1000);
  EXPECT_EQ(k["frames"].str, c.frames);
  const Json& bus = k["bus"];
  EXPECT_EQ(bus["bits_per_cycle"].num, 515);
  EXPECT_NEAR(bus["max_rate_hz"].num, 1941.75, 0.01);
  EXPECT_NEAR(bus["cycle_bus_time_s"].num, 515e-6, 1e-9);
  EXPECT_NEAR(bus["load"].num, 0.51695, 1e-5);
  EXPECT_EQ(bus["rate_hz"].num, 1000);
  EXPECT_EQ(bus["bitrate_bps"].num, 1e6);
  EXPECT_FALSE(bus["statusword_cyclic"].b);

  // Summary: medians over the two repeats, and the per-repeat ratio ours / floor.
  const Json& s = k["summary"];
  EXPECT_EQ(s["ours_p50_ns"]["median"].num, 111'000);
  EXPECT_EQ(s["ours_p50_ns"]["min"].num, 101'000);
  EXPECT_EQ(s["ours_p50_ns"]["max"].num, 121'000);
  EXPECT_EQ(s["ours_p50_ns"]["n"].num, 2);
  EXPECT_EQ(s["floor_p99_ns"]["median"].num, 105'000);
  EXPECT_EQ(s["ours_max_ns"]["max"].num, 999'000);
  EXPECT_EQ(s["floor_mean_ns"]["min"].num, 55'000);
  EXPECT_NEAR(s["ours_over_floor_p50"]["min"].num, 121.0 / 60.0, 1e-5);
  EXPECT_NEAR(s["ours_over_floor_p50"]["max"].num, 101.0 / 50.0, 1e-5);
  EXPECT_NEAR(s["ours_over_floor_p99"]["max"].num, 363.0 / 110.0, 1e-5);
  EXPECT_NEAR(s["ours_over_floor_max"]["median"].num, 0.5 * (909.0 / 300.0 + 999.0 / 330.0), 1e-5);
  EXPECT_NEAR(s["ours_over_floor_mean"]["min"].num, 131.0 / 65.0, 1e-5);

  // Every run, both sides, every statistic.
  ASSERT_EQ(k["runs"].arr.size(), 2u);
  const Json& r1 = k["runs"].arr[1];
  EXPECT_EQ(r1["repeat"].num, 1);
  EXPECT_EQ(r1["error"].str, "");
  EXPECT_EQ(r1["ours"]["p50_ns"].num, 121'000);
  EXPECT_EQ(r1["ours"]["p99_ns"].num, 363'000);
  EXPECT_EQ(r1["ours"]["max_ns"].num, 999'000);
  EXPECT_EQ(r1["ours"]["mean_ns"].num, 131'000);
  EXPECT_NEAR(r1["ours"]["cycles_per_s"].num, 1e9 / 131'000.0, 1e-2);
  EXPECT_EQ(r1["ours"]["cycles"].num, 1000);
  EXPECT_EQ(r1["floor"]["p50_ns"].num, 60'000);
  EXPECT_EQ(r1["floor"]["p99_ns"].num, 110'000);
  EXPECT_EQ(r1["floor"]["max_ns"].num, 330'000);
  EXPECT_EQ(r1["floor"]["mean_ns"].num, 65'000);

  // A failed repeat is carried with its reason and left out of the summary.
  const Json& l = j["cases"].arr[1];
  EXPECT_EQ(l["name"].str, "lockstep");
  EXPECT_FALSE(l.has("bus"));
  ASSERT_EQ(l["runs"].arr.size(), 3u);
  EXPECT_EQ(l["runs"].arr[2]["error"].str, "floor: echo failed");
  EXPECT_EQ(l["summary"]["ours_p50_ns"]["n"].num, 2);

  // The rest of the report is still there.
  for (const char* key :
       {"machine", "settings", "notes", "rt_setup", "compute", "wake", "suites"}) {
    EXPECT_TRUE(root.has(key)) << key;
  }
  std::remove(path.c_str());
}

TEST(CanFigures, UnavailableSectionSaysWhy) {
  Report rep;
  rep.can.why = "not available: no vcan0 (no SocketCAN)";
  const std::string path = ::testing::TempDir() + "/timing_can_unavailable.json";
  ASSERT_TRUE(write_json(rep, path));
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  Json root;
  ASSERT_TRUE(Reader(text.str()).parse(root)) << text.str();
  EXPECT_FALSE(root["can"]["available"].b);
  EXPECT_FALSE(root["can"]["ran_in_vm"].b);
  EXPECT_EQ(root["can"]["why"].str, rep.can.why);
  std::remove(path.c_str());
}

}  // namespace
