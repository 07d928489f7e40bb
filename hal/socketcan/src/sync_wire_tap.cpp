#include "aslpd/socketcan/sync_wire_tap.hpp"

#include <time.h>

namespace aslpd::socketcan {

namespace {
constexpr std::uint32_t kSyncId = 0x080;
constexpr std::int64_t kWakeNs = 20'000'000;  // how soon stop() is seen

std::int64_t read_ns(clockid_t c) noexcept {
  timespec ts{};
  ::clock_gettime(c, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// realtime - monotonic, now: a realtime read bracketed by two monotonic ones, the
// narrowest bracket of three tries. A thread preempted inside a bracket (a loaded host,
// an emulated VM) would otherwise carry its stall into the offset: seen in the VM as a
// SYNC "stamped before its deadline".
std::int64_t realtime_minus_monotonic_ns() noexcept {
  std::int64_t best_width = -1;
  std::int64_t best = 0;
  for (int i = 0; i < 3; ++i) {
    const std::int64_t a = read_ns(CLOCK_MONOTONIC);
    const std::int64_t r = read_ns(CLOCK_REALTIME);
    const std::int64_t b = read_ns(CLOCK_MONOTONIC);
    if (best_width < 0 || b - a < best_width) {
      best_width = b - a;
      best = r - (a + (b - a) / 2);
    }
  }
  return best;
}
}  // namespace

SyncWireTap::SyncWireTap(std::span<SyncStamp> ring, SocketOps& ops) noexcept : ring_(ring), socket_(ops) {}

SyncWireTap::~SyncWireTap() { stop(); }

Status SyncWireTap::start(const char* iface, OpenText* text) noexcept {
  if (running()) return Status::kAlreadyOpen;
  if (ring_.size() < 2) return Status::kInvalidFrame;  // one slot stays free (full != empty)
  static constexpr Filter kSync[] = {Filter::exact(kSyncId)};
  Options o{};
  o.filters = kSync;
  o.error_mask = 0;  // the master's socket watches the bus state; the tap times SYNCs
  o.timestamps = true;
  if (const Status s = socket_.open(iface, o, text); s != Status::kOk) return s;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
  return Status::kOk;
}

void SyncWireTap::stop() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  socket_.close();
}

void SyncWireTap::push(const SyncStamp& s) noexcept {
  const std::size_t h = head_.load(std::memory_order_relaxed);
  const std::size_t next = (h + 1) % ring_.size();
  if (next == tail_.load(std::memory_order_acquire)) {
    ring_dropped_.fetch_add(1, std::memory_order_release);
    return;
  }
  ring_[h] = s;
  head_.store(next, std::memory_order_release);
}

void SyncWireTap::run() noexcept {
  hal::CanFrame burst[kMaxBatch];
  while (!stop_.load(std::memory_order_acquire)) {
    int got = 0;
    const Status s = socket_.receive_batch(burst, kMaxBatch, socket_.ops().monotonic_ns() + kWakeNs, got);
    if (got > 0) {
      const std::int64_t offset_ns = realtime_minus_monotonic_ns();
      for (int i = 0; i < got; ++i) {
        const hal::CanFrame& f = burst[i];
        if (f.is_error() || f.id != kSyncId || f.is_extended()) continue;
        SyncStamp st{};
        st.wire_realtime_ns = f.rx_time_ns;
        st.wire_ns = f.rx_time_ns - offset_ns;
        st.len = f.len;
        st.counter = f.len >= 1 ? f.data[0] : 0;
        push(st);
        seen_.fetch_add(1, std::memory_order_release);
      }
      kernel_dropped_.store(socket_.counters().rx_dropped, std::memory_order_release);
    }
    if (s != Status::kOk && s != Status::kTimeout) {
      // The interface went away or the socket failed: nothing more to time. Back off
      // rather than spin; stop() still ends the thread.
      timespec ts{0, kWakeNs};
      ::nanosleep(&ts, nullptr);
    }
  }
}

std::size_t SyncWireTap::drain(std::span<SyncStamp> out) noexcept {
  std::size_t n = 0;
  std::size_t t = tail_.load(std::memory_order_relaxed);
  const std::size_t h = head_.load(std::memory_order_acquire);
  while (n < out.size() && t != h) {
    out[n++] = ring_[t];
    t = (t + 1) % ring_.size();
  }
  tail_.store(t, std::memory_order_release);
  return n;
}

void SyncWireTap::clear() noexcept {
  tail_.store(head_.load(std::memory_order_acquire), std::memory_order_release);
}

}  // namespace aslpd::socketcan
