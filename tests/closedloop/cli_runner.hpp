// Runs the aslpd program (path ASLPD_CLI, set by CMake) as a user would and
// captures its exit code and stderr. Shared by the CLI-facing tests.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace aslpd::testing_support {

struct CliResult {
  int exit_code;
  std::string err;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline CliResult run_cli(const std::string& args) {
  // One stderr file per test and process: ctest runs these in parallel.
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "_" + info->name();
  for (char& c : name) c = (c == '/') ? '_' : c;
  const std::string err_file = ::testing::TempDir() + "aslpd_cli_" + name + ".stderr";
  const std::string cmd = std::string(ASLPD_CLI) + " " + args + " >/dev/null 2>" + err_file;
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(err_file)};
}

// A scratch directory of its own per test (TempDir/<prefix><test name>), emptied.
inline std::string scratch_dir(const std::string& prefix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string d = ::testing::TempDir() + prefix + info->name();
  std::system(("rm -rf '" + d + "' && mkdir -p '" + d + "'").c_str());
  return d;
}

// Exit code, stdout and stderr of `aslpd ARGS`, through files in dir.
struct CliRun {
  int code;
  std::string out;
  std::string err;
};
inline CliRun run_cli_in(const std::string& args, const std::string& dir) {
  const std::string cmd =
      std::string(ASLPD_CLI) + " " + args + " >" + dir + "/stdout 2>" + dir + "/stderr";
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(dir + "/stdout"), slurp(dir + "/stderr")};
}

inline int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace aslpd::testing_support
