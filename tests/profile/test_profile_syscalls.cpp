// The order a kill cannot check: with an LD_PRELOAD interposer recording the
// file-system calls of a real save, every save does write(PATH.tmp) ->
// fsync(PATH.tmp) -> rename(PATH.tmp, PATH) -> fsync(directory), and never
// writes the temporary file after its fsync.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Event = std::vector<std::string>;

std::vector<Event> record_save(const fs::path& dir) {
  const fs::path log = dir / "fs.log";
  fs::remove(log);
  const std::string cmd = "FSREC_LOG=" + log.string() + " LD_PRELOAD=" + FSREC_SO + " " + SAVE_ONCE + " " +
                          (dir / "order.profile").string();
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::vector<Event> out;
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    Event e;
    std::string w;
    while (ls >> w) e.push_back(w);
    if (!e.empty()) out.push_back(e);
  }
  return out;
}

TEST(ProfileSyscalls, WriteFsyncRenameFsyncDirectory) {
  const fs::path dir = fs::path(::testing::TempDir()) / "aslpd_profile_syscalls";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "order.profile").string();
  const std::string tmp = path + ".tmp";
  const std::vector<Event> ev = record_save(dir);
  ASSERT_FALSE(ev.empty()) << "the interposer recorded nothing";
  std::string trace;
  for (const Event& e : ev) {
    for (const auto& w : e) trace += w + " ";
    trace += "\n";
  }
  int saves = 0;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (!(ev[i][0] == "rename" && ev[i].size() == 3 && ev[i][1] == tmp && ev[i][2] == path)) continue;
    ++saves;
    // The temporary file's descriptor: the last open of PATH.tmp before the rename.
    std::size_t open_at = i;
    for (std::size_t j = i; j-- > 0;) {
      if (ev[j][0] == "open" && ev[j][2] == tmp) {
        open_at = j;
        break;
      }
    }
    ASSERT_LT(open_at, i) << trace;
    const std::string fd = ev[open_at][1];
    std::size_t last_write = 0, fsync_at = 0;
    for (std::size_t j = open_at + 1; j < i; ++j) {
      if (ev[j][0] == "write" && ev[j][1] == fd) {
        last_write = j;
        EXPECT_EQ(fsync_at, 0u) << "write to PATH.tmp after its fsync\n" << trace;
      }
      if (ev[j][0] == "fsync" && ev[j][1] == fd) fsync_at = j;
      if (ev[j][0] == "close" && ev[j][1] == fd) break;
    }
    EXPECT_GT(last_write, open_at) << "no write to PATH.tmp\n" << trace;
    EXPECT_GT(fsync_at, last_write) << "no fsync of PATH.tmp between its writes and the rename\n" << trace;
    // After the rename: the directory opened and fsynced, before the next save starts.
    std::string dir_fd;
    bool dir_synced = false;
    for (std::size_t j = i + 1; j < ev.size(); ++j) {
      if (ev[j][0] == "open" && ev[j][2] == tmp) break;
      if (ev[j][0] == "open" && fs::path(ev[j][2]) == dir) dir_fd = ev[j][1];
      if (ev[j][0] == "fsync" && !dir_fd.empty() && ev[j][1] == dir_fd) {
        dir_synced = true;
        break;
      }
    }
    EXPECT_TRUE(dir_synced) << "no fsync of the directory after the rename\n" << trace;
  }
  EXPECT_EQ(saves, 2) << trace;
  // The second save kept the first as PATH.prev before replacing PATH.
  bool prev_renamed = false;
  for (const Event& e : ev) {
    if (e[0] == "rename" && e.size() == 3 && e[2] == path + ".prev") prev_renamed = true;
    if (e[0] == "rename" && e.size() == 3 && e[2] == path && prev_renamed) break;
  }
  EXPECT_TRUE(prev_renamed) << trace;
}

}  // namespace
