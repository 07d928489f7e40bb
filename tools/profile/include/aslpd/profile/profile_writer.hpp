// Saves learned profiles on a non-real-time thread. The loop side hands over
// a profile with submit(): a copy into a slot preallocated at start(), no
// allocation, no lock, no waiting on the disk. One slot: if the writer is
// still taking the previous hand-over out of it, submit() returns false and
// counts a skip (the next iteration's profile supersedes it anyway); a
// pending profile not yet taken is overwritten by the newer one.
//
// Memory: the slot (max_doubles doubles) plus the writer's own copy and its
// encode buffer (file_bytes(max_doubles)), all allocated in start().
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <semaphore>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "aslpd/profile/profile.hpp"

namespace aslpd::profile {

struct WriterStats {
  std::int64_t submitted = 0;
  std::int64_t saved = 0;
  std::int64_t failed = 0;
  std::int64_t skipped = 0;         // slot busy at submit()
  std::int64_t max_save_ns = 0;     // encode + write + fsyncs + renames
  std::int64_t last_save_ns = 0;
  std::int64_t max_submit_ns = 0;   // loop-side cost of submit()
  std::int64_t last_saved_iteration = -1;
  std::string last_error;
};

class ProfileWriter {
 public:
  ProfileWriter() = default;
  ProfileWriter(const ProfileWriter&) = delete;
  ProfileWriter& operator=(const ProfileWriter&) = delete;
  ~ProfileWriter() { stop(); }

  // Allocates the buffers and starts the thread.
  void start(std::string path, std::size_t max_doubles);
  // Loop side. False (and counted) if the slot is busy or samples do not fit.
  bool submit(const ProfileHeader& h, std::span<const double> samples) noexcept;
  // Not for the loop: blocks until every submitted profile is on disk.
  void flush();
  void stop();
  WriterStats stats() const;

 private:
  enum Slot : int { kEmpty, kFilling, kFull, kTaken };
  void run();
  static std::int64_t now_ns();

  std::string path_;
  std::vector<double> slot_samples_;
  ProfileHeader slot_header_{};
  std::size_t slot_count_ = 0;
  std::atomic<int> slot_{kEmpty};
  std::binary_semaphore wake_{0};
  std::atomic<bool> quit_{false};
  std::atomic<std::int64_t> pending_{0};  // submitted, not yet written
  std::vector<double> work_samples_;
  std::vector<unsigned char> scratch_;
  std::thread thread_;
  mutable std::mutex stats_mutex_;  // the loop never takes it (atomics below)
  WriterStats stats_{};
  std::atomic<std::int64_t> submitted_{0};
  std::atomic<std::int64_t> skipped_{0};
  std::atomic<std::int64_t> max_submit_ns_{0};
};

}  // namespace aslpd::profile
