// HIL over a real vcan0 (natively or in the throwaway VM, via tools/vm/with-vcan.sh): the
// real-arm path of issue 5 over CiA 402. `aslpd reproduce serial --backend cia402
// --run-up 1 --run-out 1 --return-move` against two virtual drives (`aslpd plant --protocol
// cia402`, its own process) that are never reset: the master preloads the holding torque
// before "enable operation", and every iteration starts settled at the task's start after
// the return move. A monitor socket records the bus; its checks decode the frames by hand.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "aslpd/socketcan/socket.hpp"
#include "hil_support.hpp"

namespace aslpd {
namespace {

using hil::iface;
using hil::Monitor;
using hil::Plant;
using hil::slurp;
using hil::spawn;
using hil::wait_exit;

// An expedited SDO download (client -> server, 0x600 + node) of index:sub, decoded by hand.
bool sdo_write_of(const hal::CanFrame& f, std::uint32_t node, int index, int sub) {
  return f.id == 0x600 + node && f.len == 8 && (f.data[0] & 0xE3) == 0x23 &&
         (f.data[1] | (f.data[2] << 8)) == index && f.data[3] == sub;
}
int sdo_value16(const hal::CanFrame& f) {
  return static_cast<std::int16_t>(f.data[4] | (f.data[5] << 8));
}

TEST(HilCia402RealArm, PreloadAtEnableAndEveryIterationStartsSettledWithoutAReset) {
  Monitor mon;
  ASSERT_TRUE(mon.ok()) << "no " << iface();
  Plant plant;
  ASSERT_GT(plant.pid(), 0);
  ASSERT_TRUE(plant.ready()) << slurp(plant.log());
  const std::string log = "/tmp/aslpd_hil_cia402_real_arm.log";
  const pid_t cli =
      spawn({ASLPD_CLI, "reproduce", "serial", "--backend", "cia402", "--iface", iface(),
             "--rate-hz", "1000", "--iterations", "2", "--run-up", "1", "--run-out", "1",
             "--return-move", "--out", "/tmp/aslpd_hil_cia402_real_arm"},
            log, log);  // stdout and stderr into one file
  ASSERT_GT(cli, 0);
  const int rc = wait_exit(cli);
  const std::string out = slurp(log);
  ASSERT_EQ(rc, 0) << out;
  std::printf("%s", out.c_str());

  const auto recs = mon.snapshot();
  // Preload: per node, the last 0x6071 write before the enable-operation controlword
  // (0x6040 = 0x000F) holds the arm where it booted, both links horizontal:
  // G1 = (10 * 0.5 + 5 * 1) 9.81 + 5 * 0.25 * 9.81 = 110.3625 N m -> 552 steps of 0.2 N m,
  // G2 = 12.2625 N m -> 61 steps.
  for (std::uint32_t node : {1u, 2u}) {
    int preload = -100000;
    bool enabled = false;
    for (const auto& r : recs) {
      if (sdo_write_of(r.f, node, 0x6071, 0)) preload = sdo_value16(r.f);
      if (sdo_write_of(r.f, node, 0x6040, 0) && sdo_value16(r.f) == 0x000F) {
        enabled = true;
        break;
      }
    }
    ASSERT_TRUE(enabled) << "node " << node << " never enabled";
    EXPECT_EQ(preload, node == 1 ? 552 : 61) << "node " << node;
  }
  // No simulation reset on the wire (object 0x2F00): the arm was brought back, not reset.
  int resets = 0;
  for (const auto& r : recs) {
    const hal::CanFrame& f = r.f;
    resets +=
        (f.id == 0x601 || f.id == 0x602) && f.len == 8 && f.data[1] == 0x00 && f.data[2] == 0x2F;
  }
  EXPECT_EQ(resets, 0);
  // Every iteration starts settled: the CLI's "return move" line per iteration.
  int moves = 0;
  std::size_t at = 0;
  while ((at = out.find("return move:", at)) != std::string::npos) {
    const std::size_t e = out.find("start |q-q0| ", at);
    ASSERT_NE(e, std::string::npos);
    double q_err = 1.0, v_err = 1.0;
    ASSERT_EQ(std::sscanf(out.c_str() + e, "start |q-q0| %lf rad, |q'| %lf", &q_err, &v_err), 2);
    EXPECT_LE(q_err, 2e-3) << out.substr(at, 120);
    EXPECT_LE(v_err, 1e-2) << out.substr(at, 120);
    ++moves;
    at = e;
  }
  EXPECT_EQ(moves, 2);
}

}  // namespace
}  // namespace aslpd
