// Writes the seed corpus of every fuzz target from real frames and files:
// frames encoded with the sim protocol's own encoders, the HAL's stream with
// the replies a real PlantServer gives, error frames as the kernel sends them,
// the example configurations, a trajectory file and encoded profiles.
// The CANopen targets' seeds come from a real bus: the candump -L artefact of the CiA 402
// HIL test (build/release/artefacts/hil-cia402.candump.log).
// Usage: aslpd_fuzz_seeds <tests/fuzz/corpus> <examples dir> [candump log]. Not part of the
// build's default targets: the corpus it wrote is in the repository.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "aslpd/canlog/candump_reader.hpp"
#include "aslpd/profile/profile.hpp"
#include "aslpd/sim/plant_server.hpp"
#include "aslpd/hal/can_frame.hpp"
#include "fuzz_canopen.hpp"
#include "fuzz_common.hpp"

namespace {

namespace fs = std::filesystem;
namespace sp = aslpd::simproto;
using Buf = std::vector<std::uint8_t>;

void save(const fs::path& dir, const std::string& name, const Buf& b) {
  fs::create_directories(dir);
  std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
void save_text(const fs::path& dir, const std::string& name, const std::string& s) {
  save(dir, name, Buf(s.begin(), s.end()));
}

sp::Select select_for(sp::Robot r) {
  sp::Select s{};
  s.robot = r;
  s.substeps = 1;
  s.disturbance = 1.0;
  s.period_s = 1.0 / 4000.0;
  return s;
}

// select, reset (all parts), `ticks` torque frames, hold, query: what a run sends.
std::vector<aslpd::hal::CanFrame> controller_frames(sp::Robot robot, int joints, int ticks) {
  std::vector<aslpd::hal::CanFrame> fs_;
  fs_.push_back(sp::encode_select(select_for(robot)));
  double q[sp::kMaxJoints] = {0.0, 1.0, 0.2, 0.3, 0.4};
  double v[sp::kMaxJoints] = {3.0, 0.0};
  for (int p = 0; p < sp::state_parts(joints); ++p) {
    fs_.push_back(sp::encode_state(sp::kIdReset, 1, q, v, joints, p, 0));
  }
  for (int k = 0; k < ticks; ++k) {
    double tau[sp::kMaxJoints] = {20.0 * std::sin(0.01 * k), -5.0, 1.0};
    fs_.push_back(sp::encode_torque(static_cast<std::uint32_t>(k), tau, joints));
  }
  aslpd::hal::CanFrame hold{};
  hold.id = sp::kIdHold;
  fs_.push_back(hold);
  aslpd::hal::CanFrame query{};
  query.id = sp::kIdQuery;
  fs_.push_back(query);
  return fs_;
}

void plant_server_seeds(const fs::path& dir) {
  for (const auto& [name, robot, joints] : {std::tuple{"serial_run", sp::Robot::kSerialArm, 2},
                                            std::tuple{"fivebar_run", sp::Robot::kFiveBar, 2}}) {
    Buf b{0x00};  // no pins
    for (const aslpd::hal::CanFrame& f : controller_frames(robot, joints, 12)) aslpd::fuzz::write_frame(f, b);
    save(dir, name, b);
  }
  // Stale, duplicate and wrong-length frames after a good start; a pinned process.
  Buf b{0x03};
  auto run = controller_frames(sp::Robot::kSerialArm, 2, 3);
  for (const aslpd::hal::CanFrame& f : run) aslpd::fuzz::write_frame(f, b);
  double tau[2] = {1.0, 2.0};
  aslpd::fuzz::write_frame(sp::encode_torque(1, tau, 2), b);  // duplicate
  aslpd::hal::CanFrame bad = sp::encode_torque(3, tau, 2);
  bad.len = 12;
  aslpd::fuzz::write_frame(bad, b);
  save(dir, "stale_and_malformed", b);
}

void sim_can_hal_seeds(const fs::path& dir) {
  // The stream SimCanHal consumes with selector 0 (deliver the real reply):
  // configure, activate, prepare, then read/write ticks, safe stop, query.
  const std::uint8_t kDeliver = 0x00;
  for (const auto& [name, setup] : {std::pair{"serial_run", std::uint8_t{0x02}},
                                    std::pair{"fivebar_run", std::uint8_t{0x12}}}) {
    Buf b{setup};
    b.push_back(0);  // configure
    b.push_back(kDeliver);
    b.push_back(1);  // activate
    b.push_back(2);  // prepare
    b.push_back(kDeliver);
    for (int k = 0; k < 10; ++k) {
      b.push_back(3);  // read_state (state already there: no receive)
      b.push_back(4);  // write_torque
      b.push_back(3);  // read_state of k + 1: one receive
      b.push_back(kDeliver);
    }
    b.push_back(5);  // safe stop
    b.push_back(kDeliver);
    b.push_back(6);  // query
    b.push_back(kDeliver);
    b.push_back(7);
    save(dir, name, b);
  }
  // Garbage and a stale state in front of the real replies; a timeout; an error.
  Buf b{0x02, 0, 0x00, 1, 2, 0x00, 3, 4, 3};
  b.push_back(0xC0);  // a fuzzed frame: a state of another tick
  double q[2] = {0.5, 0.5};
  double v[2] = {0.0, 0.0};
  aslpd::fuzz::write_frame(sp::encode_state(sp::kIdState, 7, q, v, 2, 0, 0), b);
  b.push_back(0xC0);  // a state with a NaN
  double nan_q[2] = {std::nan(""), 0.0};
  aslpd::fuzz::write_frame(sp::encode_state(sp::kIdState, 1, nan_q, v, 2, 0, 0), b);
  b.push_back(0xFD);  // a replay
  b.push_back(0x00);
  b.push_back(4);
  b.push_back(3);
  b.push_back(0xFE);  // timeout
  b.push_back(5);
  b.push_back(0xFF);  // error
  save(dir, "garbage_timeout_error", b);
}

void socketcan_seeds(const fs::path& dir) {
  // Error frames as <linux/can/error.h> lays them out (class bits in the id).
  struct Seed {
    const char* name;
    std::uint32_t id;
    std::uint8_t d[8];
  };
  const Seed seeds[] = {
      {"bus_off", 0x040, {0, 0, 0, 0, 0, 0, 0, 0}},
      {"ctrl_passive_counters", 0x004 | 0x200, {0, 0x30, 0, 0, 0, 0, 131, 4}},
      {"ctrl_warning", 0x004, {0, 0x0C, 0, 0, 0, 0, 0, 0}},
      {"prot_ack_buserror", 0x008 | 0x020 | 0x080, {0, 0, 0x04, 0x0A, 0, 0, 0, 0}},
      {"restarted", 0x100, {0, 0, 0, 0, 0, 0, 0, 0}},
      {"lostarb_trx_txtimeout", 0x002 | 0x010 | 0x001, {7, 0, 0, 0, 0x40, 0, 0, 0}},
      {"ctrl_active", 0x004, {0, 0x40, 0, 0, 0, 0, 0, 0}},
  };
  for (const Seed& s : seeds) {
    Buf b;
    for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(s.id >> (8 * i)));
    b.push_back(8);
    b.push_back(aslpd::hal::can_flag::kError);
    b.insert(b.end(), s.d, s.d + 8);
    save(dir, s.name, b);
  }
  Buf data_frame{0x23, 0x01, 0, 0, 8, 0, 1, 2, 3, 4, 5, 6, 7, 8};
  save(dir, "data_frame", data_frame);
}

std::string trajectory_csv(int rows, double dt) {
  std::string s =
      "# (sin 3t, cos 3t) and exact derivatives\n"
      "t_s,q1_rad,qdot1_rad_s,qddot1_rad_s2,q2_rad,qdot2_rad_s,qddot2_rad_s2\n";
  char line[256];
  for (int r = 0; r < rows; ++r) {
    const double t = r * dt;
    std::snprintf(line, sizeof line, "%.6g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", t, std::sin(3 * t),
                  3 * std::cos(3 * t), -9 * std::sin(3 * t), std::cos(3 * t), -3 * std::sin(3 * t),
                  -9 * std::cos(3 * t));
    s += line;
  }
  return s;
}

void trajectory_seeds(const fs::path& dir) {
  save_text(dir, "paper_sin3t_40rows.csv", trajectory_csv(40, 1e-3));
  save_text(dir, "short_4rows.csv", trajectory_csv(4, 1e-3));
  // Non-uniform sampling (resampled with a warning) and a single joint.
  save_text(dir, "nonuniform.csv",
            "t_s,q1_rad,qdot1_rad_s,qddot1_rad_s2\n0,0,0,0\n0.001,0,0,0\n0.0021,0,0,0\n"
            "0.003,0,0,0\n0.004,0,0,0\n");
}

void config_seeds(const fs::path& dir, const fs::path& examples) {
  for (const auto& e : fs::directory_iterator(examples)) {
    if (e.path().extension() == ".yaml")
      fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing);
  }
  save_text(dir, "sim_can_trajectory.yaml",
            "format_version: 1\n"
            "backend:\n  kind: sim-can\n  plant: serial-arm\n  bus:\n    interface: vcan0\n"
            "joints:\n  - name: a\n    node_id: 1\n    max_torque_Nm: 200\n"
            "  - name: b\n    node_id: 2\n    max_torque_Nm: 200\n"
            "controller:\n  kp0_Nm_per_rad: [20, 10]\n  kd0_Nm_s_per_rad: [20, 10]\n"
            "  schedule:\n    kind: paper\n"
            "task:\n  reference:\n    kind: trajectory-file\n    file: traj.csv\n"
            "  rate_hz: 1000\n  iterations: 2\n"
            "profile:\n  path: out/x.profile\n  ramp_in_s: 0.001\n");
}

void profile_seeds(const fs::path& dir) {
  namespace pf = aslpd::profile;
  pf::ProfileHeader h{};
  h.joints = 2;
  h.samples = 64;
  h.rate_hz = 4000.0;
  h.duration_s = 64.0 / 4000.0;
  h.iteration = 7;
  h.kp0_Nm_per_rad[0] = 20.0;
  h.kp0_Nm_per_rad[1] = 10.0;
  h.kd0_Nm_s_per_rad[0] = 20.0;
  h.kd0_Nm_s_per_rad[1] = 10.0;
  h.schedule_cap = 1e300;
  h.reference_hash = 0x1234;
  h.calibration_hash = 0x5678;
  std::vector<double> s(128);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = 7.0 + 1e-6 * static_cast<double>(i / 2);
  std::vector<unsigned char> out;
  pf::encode(h, s, out);
  save(dir, "serial_64x2_iter7.profile", Buf(out.begin(), out.end()));
  h.joints = 3;
  h.samples = 5;
  h.backend_kind = 1;
  pf::encode(h, std::span<const double>(s.data(), 15), out);
  save(dir, "three_joints_other_backend.profile", Buf(out.begin(), out.end()));
}

struct LogLine {
  std::string text;
  aslpd::canlog::Record rec;
};

std::vector<LogLine> read_log(const fs::path& path) {
  std::ifstream in(path);
  std::vector<LogLine> out;
  std::string line;
  while (std::getline(in, line)) {
    LogLine l{line, {}};
    aslpd::canlog::ParseError e;
    if (aslpd::canlog::parse_line(line, l.rec, e)) out.push_back(l);
  }
  return out;
}

bool from_master(const aslpd::hal::CanFrame& f) {
  const std::uint32_t fc = f.id & 0x780u;
  return f.id == 0x000 || f.id == 0x080 || fc == 0x200 || fc == 0x600 || f.id == 0x77F;
}

void canlog_seeds(const fs::path& dir, const std::vector<LogLine>& log) {
  auto excerpt = [&](std::size_t from, std::size_t count) {
    std::string s;
    for (std::size_t i = from; i < log.size() && i < from + count; ++i) s += log[i].text + "\n";
    return s;
  };
  std::size_t first_sync = 0;
  while (first_sync < log.size() && log[first_sync].rec.frame.id != 0x080) ++first_sync;
  save_text(dir, "hil_bring_up.log", excerpt(0, 60));
  save_text(dir, "hil_lockstep.log", excerpt(first_sync, 40));
  save_text(dir, "hil_shutdown.log", excerpt(log.size() > 24 ? log.size() - 24 : 0, 24));
  save_text(dir, "every_syntax.log",
            "(1700000000.000001) vcan0 12345678#00\n"
            "(1700000000.000002) vcan0 701#R\n"
            "(1700000000.000003) vcan0 701#R1\n"
            "(1700000000.000004) can1 101##3000102030405060708090A0B\n"
            "(1700000000.000005) vcan0 20000004#0020000000000080\n"
            "(1700000000.000006) vcan0 123#1122334455667788_C\n"
            "(1700000000.000007)  vcan0 123#11.22 T\r\n"
            "(1700000000.000008) vcan0 105##4\n"
            "\n"
            "(1700000000.000009) vcan0 081#1023030000000000\n"
            "(1700000000.000010) vcan0 582#8072600020000008\n");
  save_text(dir, "malformed.log",
            "(1700000000.5) vcan0 1234#00\n"
            "(1700000000.5) vcan0 123##0000102030405060708\n"
            "(17000000001.123456) vcan0 123#00\n"
            "(1700000000.5) vcan0 123#00 extra\n"
            "(1700000000.5) vcan0 123#R9\n"
            "garbage\n");
}

void virtual_drives_seeds(const fs::path& dir, const std::vector<LogLine>& log) {
  // What the master sent on the HIL bus, in order (ops 0 frame / 1 SYNC), with time passing
  // at each heartbeat of the master; once without and once with an injected fault.
  for (const auto& [name, setup] : {std::pair{"hil_master_frames", std::uint8_t{0x00}},
                                    std::pair{"hil_master_frames_fault", std::uint8_t{0x04}}}) {
    Buf b{setup};
    for (const LogLine& l : log) {
      const aslpd::hal::CanFrame& f = l.rec.frame;
      if (!from_master(f)) continue;
      if (f.id == 0x080 && f.len == 0) {
        b.push_back(1);
        continue;
      }
      b.push_back(0);
      aslpd::fuzz::write_can_frame(f, b);
      if (f.id == 0x77F) {
        b.push_back(2);
        b.push_back(5);  // 50 ms
      }
    }
    save(dir, name, b);
  }
}

void cia402_master_seeds(const fs::path& dir, const std::vector<LogLine>& log) {
  // Ops: configure, activate, prepare, 20 x (read, write), service, deactivate.
  Buf ops{0, 1, 2};
  for (int k = 0; k < 20; ++k) {
    ops.push_back(3);
    ops.push_back(4);
  }
  ops.push_back(6);
  ops.push_back(7);
  auto seed = [&](const Buf& bus) {
    Buf b{0x00, static_cast<std::uint8_t>(ops.size())};
    b.insert(b.end(), ops.begin(), ops.end());
    b.insert(b.end(), bus.begin(), bus.end());
    return b;
  };
  // 1: every receive gets the virtual drives' own next frame.
  save(dir, "bring_up_run_shutdown", seed(Buf(1500, 0x00)));
  // 2: the drives' frames of the HIL bus after our NMT reset, replayed as bus input in their
  // recorded order (a timeout first ends the master's drain of stale frames).
  Buf replay{0xFE};
  bool after_reset = false;
  for (const LogLine& l : log) {
    const aslpd::hal::CanFrame& f = l.rec.frame;
    after_reset = after_reset || (f.id == 0x000 && f.len == 2 && f.data[0] == 0x82);
    if (!after_reset || from_master(f)) continue;
    replay.push_back(0xA0);
    aslpd::fuzz::write_can_frame(f, replay);
  }
  save(dir, "hil_drive_frames_replayed", seed(replay));
  // 3: real replies with an EMCY, a boot-up, an SDO abort and an absurd TPDO1 injected.
  Buf inj(140, 0x00);  // bring-up takes ~125 receives, each tick ~2
  const std::uint8_t frames[][11] = {
      {0x81, 0x01, 8, 0x10, 0x23, 0x03, 0, 0, 0, 0, 0},           // EMCY 0x2310 node 1
      {0x8E, 0x01, 1, 0x00},                                      // boot-up node 1
      {0x8B, 0x02, 8, 0x80, 0x72, 0x60, 0x00, 0x20, 0, 0, 0x08},  // SDO abort node 2
      {0x83, 0x01, 8, 0xFF, 0xFF, 0xFF, 0x7F, 0, 0, 0, 0x80},     // TPDO1 node 1 at the limits
      {0x85, 0x02, 2, 0x08, 0x02},                                // statusword fault node 2
  };
  for (const auto& f : frames) {
    inj.push_back(0xA0);
    inj.insert(inj.end(), f, f + 3 + f[2]);
    inj.insert(inj.end(), 6, 0x00);
  }
  inj.push_back(0xFC);  // a replay
  inj.push_back(0xFE);  // a timeout
  inj.push_back(0xFF);  // an I/O error
  inj.push_back(0xFD);  // bus-off
  save(dir, "injected_emcy_bootup_abort_tpdo", seed(inj));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && argc != 4) {
    std::fprintf(stderr, "usage: %s <corpus dir> <examples dir> [candump log]\n", argv[0]);
    return 2;
  }
  const fs::path c = argv[1];
  plant_server_seeds(c / "plant_server");
  sim_can_hal_seeds(c / "sim_can_hal");
  socketcan_seeds(c / "socketcan_error");
  trajectory_seeds(c / "trajectory");
  fs::create_directories(c / "config");
  config_seeds(c / "config", argv[2]);
  profile_seeds(c / "profile");
  if (argc == 4) {
    const std::vector<LogLine> log = read_log(argv[3]);
    if (log.empty()) {
      std::fprintf(stderr, "%s: no frames\n", argv[3]);
      return 1;
    }
    canlog_seeds(c / "canlog", log);
    virtual_drives_seeds(c / "virtual_drives", log);
    cia402_master_seeds(c / "cia402_master", log);
  }
  return 0;
}
