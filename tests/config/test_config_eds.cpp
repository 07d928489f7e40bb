// The configuration against the drive's EDS (joints[i].eds, tools/config/src/config_eds.cpp):
// the real-arm example with each joint's `eds` pointing at a virtual-drive personality's EDS,
// in memory (load_config_text) and through `aslpd validate` / `aslpd run` (exit 2, the EDS
// section and both values named; warnings as `aslpd: warning:`).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "aslpd/config/config.hpp"

namespace {

namespace fs = std::filesystem;
using aslpd::config::Diagnostic;
using aslpd::config::LoadResult;

const std::string kSource = ASLPD_SOURCE_DIR;
const std::string kExample = kSource + "/examples/paper-serial-cia402-real-arm.yaml";
const std::string kBrake = "    brake: { control: true, release_s: 0.08, apply_s: 0.04 }\n";

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The example with `eds: <path>` (and `extra` keys) after each joint's brake line.
std::string with_eds(const std::string& path, const std::string& extra = "") {
  std::string s = slurp(kExample);
  std::size_t at = 0;
  int joints = 0;
  while ((at = s.find(kBrake, at)) != std::string::npos) {
    at += kBrake.size();
    const std::string add = "    eds: " + path + "\n" + extra;
    s.insert(at, add);
    at += add.size();
    ++joints;
  }
  EXPECT_EQ(joints, 2);
  return s;
}

// From the examples directory, as the example file itself is read.
LoadResult load_personality(const std::string& name, const std::string& extra = "") {
  return aslpd::config::load_config_text(
      with_eds("../sim/virtual_drives/eds/" + name + ".eds", extra), "arm.yaml",
      kSource + "/examples");
}

std::string dump(const LoadResult& r) {
  std::string s;
  for (const Diagnostic& d : r.diagnostics) s += "  " + d.format_cli() + "\n";
  return s;
}

int count(const LoadResult& r, bool warning, const std::string& what) {
  int n = 0;
  for (const Diagnostic& d : r.diagnostics) {
    n += d.warning == warning && d.message.find(what) != std::string::npos ? 1 : 0;
  }
  return n;
}

TEST(ConfigEds, StandardValidatesClean) {
  const LoadResult r = load_personality("standard");
  EXPECT_TRUE(r.ok()) << dump(r);
  EXPECT_TRUE(r.diagnostics.empty()) << dump(r);
  EXPECT_NE(r.config.joints[0].eds_path.find("sim/virtual_drives/eds/standard.eds"),
            std::string::npos);
}

TEST(ConfigEds, ScaleMismatchNamesTheSectionAndBothValues) {
  const LoadResult r = load_personality("scale-mismatch");
  ASSERT_FALSE(r.ok());
  const std::string want =
      "scale-mismatch.eds:[6076] (line 1065): DefaultValue 10000 mN m, but "
      "motor_rated_torque_Nm is 200 N m (200000 mN m)";
  EXPECT_EQ(count(r, false, want), 2) << dump(r);
  // Located at the key, one per joint.
  for (const Diagnostic& d : r.diagnostics) {
    if (d.warning) continue;
    EXPECT_TRUE(d.key == "joints[0].eds" || d.key == "joints[1].eds") << d.key;
    EXPECT_GT(d.line, 0);
  }
}

TEST(ConfigEds, ScaleFromDriveSkipsTheScaleComparisons) {
  const LoadResult r = load_personality("scale-mismatch", "    scale_from_drive: true\n");
  EXPECT_TRUE(r.ok()) << dump(r);
}

TEST(ConfigEds, FixedMappingShortNamesTheVelocityMapping) {
  const LoadResult r = load_personality("fixed-mapping-short");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(count(r, false,
                  "[606C] (line 1041): PDOMapping 0, AccessType ro: 0x606C cannot be "
                  "mapped into a TPDO"),
            2)
      << dump(r);
  EXPECT_EQ(count(r, false, "the fixed TPDO mappings (0x1A00, 0x1A01) carry no 0x606C"), 2)
      << dump(r);
  EXPECT_EQ(count(r, true, "fixed PDO mapping: the master reads and follows it"), 6) << dump(r);
  // Velocity from positions: 0x606C is not needed, the mapping suffices.
  const LoadResult v =
      load_personality("fixed-mapping-short", "    velocity_from_position: true\n");
  EXPECT_TRUE(v.ok()) << dump(v);
}

TEST(ConfigEds, NoSpeedLimitPassesWithWarnings) {
  const LoadResult r = load_personality("no-speed-limit");
  EXPECT_TRUE(r.ok()) << dump(r);
  EXPECT_EQ(count(r, true, "no 0x6080 (max motor speed): max_velocity_rad_s is set as 0x607F"), 2)
      << dump(r);
  EXPECT_EQ(count(r, true, "no 0x6007"), 2) << dump(r);
}

TEST(ConfigEds, EveryOtherPersonalityValidates) {
  for (const char* p : {"minimal-pdos", "ro-interpolation", "fixed-mapping", "rpm-velocity",
                        "cyclic-status-only", "slow-boot", "slow-sdo"}) {
    const LoadResult r = load_personality(p);
    EXPECT_TRUE(r.ok()) << p << "\n" << dump(r);
  }
}

// An EDS written here: the checks a personality does not reach. One directory per test:
// ctest runs each test as its own process, in parallel (-j), and a shared drive.eds was
// overwritten by another test between the write and the load.
LoadResult load_snippet(const std::string& eds_text) {
  const fs::path dir = fs::path(::testing::TempDir()) /
                       ("aslpd_config_eds_" +
                        std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  fs::create_directories(dir);
  std::ofstream(dir / "drive.eds") << eds_text;
  return aslpd::config::load_config_text(with_eds("drive.eds"), "arm.yaml", dir.string());
}

TEST(ConfigEds, MissingObjectsCountsAndAccessRefused) {
  const LoadResult r = load_snippet(
      "[DeviceInfo]\nNrOfRXPDO=1\nNrOfTXPDO=1\n"
      "[6040]\nDataType=0x0006\nAccessType=ro\nPDOMapping=1\n"
      "[6071]\nDataType=0x0003\nAccessType=rw\nPDOMapping=0\n"
      "[6064]\nDataType=0x0004\nAccessType=ro\nPDOMapping=1\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(count(r, false, "drive.eds:[DeviceInfo] (line 1): NrOfTXPDO 1, but CST needs 2"), 2)
      << dump(r);
  EXPECT_EQ(count(r, false, "drive.eds:[6040] (line 4): AccessType ro: 0x6040 must be writable"), 2)
      << dump(r);
  EXPECT_EQ(count(r, false, "[6071] (line 8): PDOMapping 0"), 2) << dump(r);
  EXPECT_EQ(count(r, false, "no object 0x6076 (motor rated torque)"), 2) << dump(r);
  EXPECT_EQ(count(r, false, "no object 0x1A01 (TPDO2 mapping)"), 2) << dump(r);
  EXPECT_EQ(count(r, false, "no object 0x60FE (digital outputs), which brake.control: true"), 2)
      << dump(r);
  EXPECT_EQ(count(r, true, "max speed cannot be set in the drive"), 2) << dump(r);
}

TEST(ConfigEds, MalformedEdsRefusedWithItsLine) {
  const LoadResult r = load_snippet("[DeviceInfo]\nNrOfRXPDO=1\n[6076]\nAccessType=sometimes\n");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(count(r, false, "drive.eds:4: AccessType=sometimes"), 2) << dump(r);
}

TEST(ConfigEds, EncoderAndGearAgainstTheEds) {
  std::string s = slurp(kSource + "/sim/virtual_drives/eds/standard.eds");
  const std::string enc =
      "ParameterName=Encoder increments\nDataType=0x0007\nAccessType=ro\nDefaultValue=1048576";
  const std::string gear =
      "ParameterName=Motor revolutions\nDataType=0x0007\nAccessType=ro\nDefaultValue=1\n"
      "PDOMapping=0\n\n[6091sub2]";
  ASSERT_NE(s.find(enc), std::string::npos);
  s.replace(s.find(enc), enc.size(),
            "ParameterName=Encoder increments\nDataType=0x0007\nAccessType=ro\nDefaultValue=4096");
  ASSERT_NE(s.find(gear), std::string::npos);
  s.replace(s.find(gear), gear.size(),
            "ParameterName=Motor revolutions\nDataType=0x0007\nAccessType=ro\nDefaultValue=3\n"
            "PDOMapping=0\n\n[6091sub2]");
  const LoadResult r = load_snippet(s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(count(r, false,
                  "DefaultValue 4096 increments per 1 motor revolution(s) (0x608F:2), "
                  "but encoder_counts_per_rev is 1048576"),
            2)
      << dump(r);
  EXPECT_EQ(count(r, false,
                  "DefaultValue 3 motor revolutions per 1 shaft revolution(s) "
                  "(0x6091:2), but gear_ratio is 1"),
            2)
      << dump(r);
}

// Through the CLI: the configuration next to its EDS (relative path), exit codes and lines.
struct Cli {
  int code;
  std::string err;
};
Cli aslpd(const std::string& args, const fs::path& dir) {
  const std::string cmd = std::string(ASLPD_CLI) + " " + args + " >" + (dir / "stdout").string() +
                          " 2>" + (dir / "stderr").string();
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp((dir / "stderr").string())};
}
fs::path arm_with(const std::string& personality, const std::string& test) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("aslpd_config_eds_cli_" + test);
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::copy_file(kSource + "/sim/virtual_drives/eds/" + personality + ".eds", dir / "drive.eds");
  std::ofstream(dir / "arm.yaml") << with_eds("drive.eds");
  return dir;
}

TEST(ConfigEdsCli, ValidateRefusesAScaleMismatchWithExit2) {
  const fs::path d = arm_with("scale-mismatch", "mismatch");
  const Cli v = aslpd("validate " + (d / "arm.yaml").string(), d);
  EXPECT_EQ(v.code, 2) << v.err;
  EXPECT_NE(v.err.find("arm.yaml:78:5: error: joints[0].eds: " + (d / "drive.eds").string() +
                       ":[6076] (line 1065): DefaultValue 10000 mN m, but motor_rated_torque_Nm "
                       "is 200 N m (200000 mN m)"),
            std::string::npos)
      << v.err;
  // run validates first: nothing is run (no bus is opened, exit 2 as validate).
  const Cli r = aslpd("run " + (d / "arm.yaml").string(), d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(":[6076] (line 1065)"), std::string::npos) << r.err;
}

TEST(ConfigEdsCli, ValidatePassesNoSpeedLimitWithAWarning) {
  const fs::path d = arm_with("no-speed-limit", "nsl");
  const Cli v = aslpd("validate -q " + (d / "arm.yaml").string(), d);
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_NE(v.err.find("aslpd: warning: " + (d / "arm.yaml").string() + ":78:5: joints[0].eds: " +
                       (d / "drive.eds").string() + ": no 0x6080 (max motor speed)"),
            std::string::npos)
      << v.err;
}

TEST(ConfigEdsCli, ValidateStandardIsClean) {
  const fs::path d = arm_with("standard", "standard");
  const Cli v = aslpd("validate -q " + (d / "arm.yaml").string(), d);
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_EQ(v.err, "");
}

}  // namespace
