#include "aslpd/profile/profile_writer.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>

namespace aslpd::profile {

std::int64_t ProfileWriter::now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void ProfileWriter::start(std::string path, std::size_t max_doubles) {
  stop();
  path_ = std::move(path);
  // Touch every page now (assign writes them) so the loop's copy takes no faults.
  slot_samples_.assign(max_doubles, 0.0);
  work_samples_.assign(max_doubles, 0.0);
  scratch_.assign(file_bytes(max_doubles), 0);
  slot_.store(kEmpty);
  quit_.store(false);
  pending_.store(0);
  thread_ = std::thread([this] { run(); });
}

bool ProfileWriter::submit(const ProfileHeader& h, std::span<const double> samples) noexcept {
  const std::int64_t t0 = now_ns();
  submitted_.fetch_add(1, std::memory_order_relaxed);
  int s = slot_.load(std::memory_order_acquire);
  // EMPTY, or FULL with an older profile not yet taken: ours replaces it.
  const bool claimed = samples.size() <= slot_samples_.size() && (s == kEmpty || s == kFull) &&
                       slot_.compare_exchange_strong(s, kFilling, std::memory_order_acq_rel);
  if (!claimed) {
    skipped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  if (s == kEmpty) pending_.fetch_add(1, std::memory_order_acq_rel);
  slot_header_ = h;
  std::memcpy(slot_samples_.data(), samples.data(), samples.size_bytes());
  slot_count_ = samples.size();
  slot_.store(kFull, std::memory_order_release);
  wake_.release();  // never blocks: a binary semaphore already up stays up
  const std::int64_t dt = now_ns() - t0;
  std::int64_t m = max_submit_ns_.load(std::memory_order_relaxed);
  while (dt > m && !max_submit_ns_.compare_exchange_weak(m, dt)) {
  }
  return true;
}

void ProfileWriter::run() {
  for (;;) {
    wake_.acquire();
    int s = kFull;
    if (slot_.compare_exchange_strong(s, kTaken, std::memory_order_acq_rel)) {
      const ProfileHeader h = slot_header_;
      const std::size_t n = slot_count_;
      std::memcpy(work_samples_.data(), slot_samples_.data(), n * sizeof(double));
      slot_.store(kEmpty, std::memory_order_release);
      const std::int64_t t0 = now_ns();
      std::string err;
      const bool good = save_profile(path_, h, std::span<const double>(work_samples_.data(), n),
                                     scratch_, err);
      const std::int64_t dt = now_ns() - t0;
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        if (good) {
          ++stats_.saved;
          stats_.last_saved_iteration = h.iteration;
        } else {
          ++stats_.failed;
          stats_.last_error = err;
        }
        stats_.last_save_ns = dt;
        stats_.max_save_ns = std::max(stats_.max_save_ns, dt);
      }
      pending_.fetch_sub(1, std::memory_order_acq_rel);
    }
    if (quit_.load(std::memory_order_acquire) && slot_.load() != kFull) return;
  }
}

void ProfileWriter::flush() {
  while (thread_.joinable() && pending_.load(std::memory_order_acquire) > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void ProfileWriter::stop() {
  if (!thread_.joinable()) return;
  flush();
  quit_.store(true, std::memory_order_release);
  wake_.release();
  thread_.join();
}

WriterStats ProfileWriter::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  WriterStats s = stats_;
  s.submitted = submitted_.load();
  s.skipped = skipped_.load();
  s.max_submit_ns = max_submit_ns_.load();
  return s;
}

}  // namespace aslpd::profile
