// `aslpd decode` as a user runs it: a hand-written candump -L log in, the decoded lines
// (written out by hand) on stdout, malformed lines named on stderr, the exit code.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace {

struct CliRun {
  int exit_code;
  std::string out;
  std::string err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string temp(const std::string& suffix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "aslpd_decode_" + info->name() + suffix;
}

CliRun decode(const std::string& args) {
  const std::string out = temp(".out"), err = temp(".err");
  const std::string cmd = std::string(ASLPD_CLI) + " decode " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

std::string write_log(const std::string& text) {
  const std::string path = temp(".log");
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

const char* const kLog =
    "(1700000000.000001) vcan0 000#8200\n"
    "(1700000000.000002) vcan0 701#00\n"
    "(1700000000.000003) vcan0 602#4000100000000000\n"
    "(1700000000.000004) vcan0 080#\n"
    "(1700000000.000005) vcan0 282#3712\n";

TEST(DecodeCli, PrintsOneLinePerFrame) {
  const CliRun r = decode(write_log(kLog));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(
      r.out,
      "(1700000000.000001) vcan0 000#8200  NMT reset communication all nodes\n"
      "(1700000000.000002) vcan0 701#00  boot-up node 1\n"
      "(1700000000.000003) vcan0 602#4000100000000000  SDO request node 2: upload 0x1000:00 "
      "(device type)\n"
      "(1700000000.000004) vcan0 080#  SYNC\n"
      "(1700000000.000005) vcan0 282#3712  TPDO2 node 2: statusword 0x1237 (operation enabled)\n");
  EXPECT_NE(
      r.err.find("5 lines, 5 frames (5 shown, 0 filtered by --nodes), 0 malformed lines, 0 blank"),
      std::string::npos)
      << r.err;
}

TEST(DecodeCli, NodesFilterAndJson) {
  const CliRun r = decode(write_log(kLog) + " --nodes 1 --json");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(
      r.out,
      "{\"time_s\":1700000000.000001,\"iface\":\"vcan0\",\"frame\":\"000#8200\",\"id\":0,\"len\":2,"
      "\"service\":\"NMT\",\"command\":\"reset communication\",\"command_specifier\":\"0x82\","
      "\"target_node\":0,\"text\":\"NMT reset communication all nodes\"}\n"
      "{\"time_s\":1700000000.000002,\"iface\":\"vcan0\",\"frame\":\"701#00\",\"id\":1793,\"len\":"
      "1,"
      "\"service\":\"boot-up\",\"node\":1,\"state\":\"boot-up\",\"state_code\":\"0x00\",\"text\":"
      "\"boot-up node 1\"}\n"
      "{\"time_s\":1700000000.000004,\"iface\":\"vcan0\",\"frame\":\"080#\",\"id\":128,\"len\":0,"
      "\"service\":\"SYNC\",\"text\":\"SYNC\"}\n");
  EXPECT_NE(r.err.find("(3 shown, 2 filtered by --nodes)"), std::string::npos) << r.err;
}

TEST(DecodeCli, MalformedLinesAreNamedSkippedCountedAndFailTheRun) {
  const std::string log = write_log(std::string(kLog) + "(1700000000.000006) vcan0 7011#00\n" +
                                    "(1700000000.000007) vcan0 701#05\n");
  const CliRun r = decode(log);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(log + ":6:27: identifier '7011': expected 3 hex digits (standard) or 8"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.out.find("heartbeat node 1: operational\n"), std::string::npos)
      << r.out;  // the next line still decoded
  EXPECT_NE(r.err.find("7 lines, 6 frames (6 shown, 0 filtered by --nodes), 1 malformed lines"),
            std::string::npos)
      << r.err;
}

TEST(DecodeCli, UsageAndIoErrors) {
  EXPECT_EQ(decode(temp(".does-not-exist")).exit_code, 1);
  EXPECT_EQ(decode(write_log(kLog) + " --nodes 0").exit_code, 2);
  EXPECT_EQ(decode(write_log(kLog) + " --nodes 1,x").exit_code, 2);
  EXPECT_EQ(decode("").exit_code, 2);
}

}  // namespace
