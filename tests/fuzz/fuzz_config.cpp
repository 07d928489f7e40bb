// Fuzz target: the configuration loader (tools/config load_config_text) on
// arbitrary text, with the file's directory a scratch directory holding a
// valid trajectory file `traj.csv` (so trajectory-file references resolve).
// When the loader accepts a file, everything downstream of it runs too: the
// controller configuration, the bus budget, the task duration and both
// hashes. Invariants: no exception escapes; every diagnostic formats; an
// accepted configuration has at least one joint and gains for every joint.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "aslpd/config/config.hpp"
#include "fuzz_common.hpp"

namespace {

const std::string& scratch_dir() {
  static const std::string dir = [] {
    namespace fs = std::filesystem;
    const fs::path d = fs::temp_directory_path() / ("aslpd_fuzz_config_" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::ofstream t(d / "traj.csv");
    t << "t_s,q1_rad,qdot1_rad_s,qddot1_rad_s2,q2_rad,qdot2_rad_s,qddot2_rad_s2\n";
    for (int r = 0; r < 8; ++r) t << 0.001 * r << ",0,0,0,0,0,0\n";
    return d.string();
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const aslpd::config::LoadResult res = aslpd::config::load_config_text(text, "fuzz.yaml", scratch_dir());
  for (const auto& d : res.diagnostics) (void)d.format();
  if (!res.ok()) return 0;
  const aslpd::config::Config& c = res.config;
  ASLPD_FUZZ_CHECK(c.joint_count() >= 1 && c.joint_count() <= aslpd::kMaxJoints);
  ASLPD_FUZZ_CHECK(c.controller.kp0_Nm_per_rad.size() == c.joints.size());
  ASLPD_FUZZ_CHECK(c.controller.kd0_Nm_s_per_rad.size() == c.joints.size());
  (void)aslpd::config::to_controller_config(c);
  (void)aslpd::config::bus_bits_per_cycle(c);
  (void)aslpd::config::task_duration_s(res);
  (void)aslpd::config::reference_hash(c, res.trajectory);
  (void)aslpd::config::calibration_hash(c);
  return 0;
}
