// Holder: one thread, off the loop thread, that keeps the SYNC grid going between
// iterations (after the last tick of an iteration, between return moves). A CST drive
// expects SYNC without gaps: with none its RPDO event timer fires (and it stops) during the
// work between iterations. Cia402Hal::hold() hands the bus to it; prepare_iteration,
// request_safe_stop and deactivate take it back (park()).
//
// The handoff has no mutex: the owner publishes everything the holder needs, then
// `gen_` (release); the holder runs cycle(ctx, t) on the absolute grid origin + n * period
// (n = 1, 2, ...) while `want_` says hold, and says it let go of the bus by `busy_` = false
// (release), only between two cycles (a cycle boundary: never inside a SYNC / RPDO burst).
// park() asks (want_ = idle) and waits for busy_ == false, bounded, with 50 us sleeps: it is
// never called on the tick path. So exactly one thread touches the bus at any time.
//
// Costs: the thread is created at the first start() (std::thread: one heap allocation,
// between iterations only, never on the tick path) and lives until the Holder is destroyed;
// parked, it sleeps in a futex wait (std::atomic::wait). Per held cycle: the callback's cost
// (Cia402Hal: 1 SYNC, <= 1 heartbeat, n RPDO sends, the receives of the window). start(),
// park(): O(1) plus the bounded wait. Memory: ~64 bytes.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

namespace aslpd::cia402 {

class Holder {
 public:
  // One held cycle whose SYNC is due at t_slot_ns; false: stop holding (a fault: the
  // callback has put the drives in their safe stop).
  using CycleFn = bool (*)(void* ctx, std::int64_t t_slot_ns);

  Holder() = default;
  Holder(const Holder&) = delete;
  Holder& operator=(const Holder&) = delete;
  ~Holder() { shut(); }

  // Hands the bus over: cycles at origin_ns + n * period_ns from n = 1 until park().
  void start(CycleFn fn, void* ctx, std::int64_t origin_ns, std::int64_t period_ns);
  // Takes the bus back; false if the holder did not let go within timeout_ns (then the bus
  // is still the holder's: touch nothing).
  bool park(std::int64_t timeout_ns);
  // True from start() until the holder let go (park(), or a fault in a cycle).
  bool holding() const { return busy_.load(std::memory_order_acquire); }
  // The holder stopped by itself (a cycle returned false) since the last start().
  bool faulted() const { return faulted_.load(std::memory_order_acquire); }
  std::int64_t origin_ns() const { return origin_ns_.load(std::memory_order_acquire); }
  std::int64_t period_ns() const { return period_ns_; }
  std::uint64_t cycles() const { return cycles_.load(std::memory_order_acquire); }
  // Ends the thread (parks first). Idempotent.
  void shut();

 private:
  enum : int { kIdle = 0, kHold = 1, kQuit = 2 };
  void run();

  CycleFn fn_ = nullptr;
  void* ctx_ = nullptr;
  std::int64_t period_ns_ = 0;
  std::atomic<std::int64_t> origin_ns_{0};
  std::atomic<int> want_{kIdle};
  std::atomic<std::uint32_t> gen_{0};  // one per start(): the holder serves each once
  std::atomic<bool> busy_{false};
  std::atomic<bool> faulted_{false};
  std::atomic<std::uint64_t> cycles_{0};
  std::thread thread_;
};

}  // namespace aslpd::cia402
