// SyncWireTap: when did the SYNCs go on the wire? (issue 20)
//
// A second CAN_RAW socket on the master's interface, filtered to exactly id 0x080
// (SYNC) and no error frames, with SO_TIMESTAMPNS on, read by its own thread into a
// single-producer / single-consumer ring of SyncStamps whose capacity is the caller's
// span (fixed at construction). wire_latency() (sync_latency.hpp) turns the stamps and
// the loop's deadline grid into p50 / p99 / max of (wire time - deadline).
//
// What the stamp means:
//  - vcan, or any local socket: the kernel loops a sent frame back to the other sockets
//    on the interface (CAN_RAW_LOOPBACK, on by default; CAN_RAW_RECV_OWN_MSGS only
//    matters for the sending socket itself, so this second socket needs neither). The
//    stamp is taken as the loopback copy enters the receive path, inside the sender's
//    send()/sendmmsg() syscall: it measures when the master handed SYNC to the kernel.
//  - a real controller with IFF_ECHO (every mainline CAN driver): the loopback copy is
//    the driver's echo, delivered at TX completion (can_get_echo_skb in the TX-done
//    interrupt), i.e. after the frame was on the wire and acknowledged; the stamp then
//    includes queueing in the controller and arbitration. That is the figure a drive sees.
//
// Clocks: SO_TIMESTAMPNS (and SO_TIMESTAMPING's software RX stamp alike) is CLOCK_REALTIME;
// the loop's deadlines are CLOCK_MONOTONIC. The thread converts each burst with the offset
// realtime - monotonic read right after it (two monotonic reads bracketing one realtime
// read, the narrowest of three brackets; its half-width, < 1 us natively, bounds the
// error). Per burst, so an NTP step during a run moves only the stamps after it, by the
// step, not the whole run. CLOCK_TAI or
// hardware stamps (SOF_TIMESTAMPING_RAW_HARDWARE) would need their own conversion.
//
// Costs: start() opens a socket (Socket::open) and starts one thread (std::thread: heap,
// at start only). The thread: one ppoll + one recvmmsg per burst of up to kMaxBatch
// SYNCs, nine vDSO clock reads per burst, no heap; it wakes at least every 20 ms to see
// stop(). drain(): memory copies, no syscalls, no locks (two atomics). Ring memory: the
// caller's, sizeof(SyncStamp) = 24 B per SYNC.
// One producer (the tap's thread), one consumer (whoever calls drain()).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <thread>

#include "aslpd/socketcan/socket.hpp"
#include "aslpd/socketcan/sync_latency.hpp"

namespace aslpd::socketcan {

class SyncWireTap {
 public:
  // `ring` (capacity = ring.size() stamps) must outlive the tap.
  explicit SyncWireTap(std::span<SyncStamp> ring, SocketOps& ops = posix_socket_ops()) noexcept;
  ~SyncWireTap();
  SyncWireTap(const SyncWireTap&) = delete;
  SyncWireTap& operator=(const SyncWireTap&) = delete;

  // Opens the tap's socket on `iface` and starts its thread. kOk, or the socket's status
  // (`text` says what to do); kAlreadyOpen when running; kInvalidFrame for an empty ring.
  Status start(const char* iface, OpenText* text = nullptr) noexcept;
  // Stops the thread (within ~20 ms) and closes the socket. Stamps in the ring stay.
  void stop() noexcept;
  [[nodiscard]] bool running() const noexcept { return thread_.joinable(); }

  // Moves up to out.size() stamps, oldest first, out of the ring; returns how many.
  std::size_t drain(std::span<SyncStamp> out) noexcept;
  // Throws away what is in the ring (e.g. the bring-up's SYNCs before a timed run).
  void clear() noexcept;

  [[nodiscard]] std::uint64_t seen() const noexcept { return seen_.load(std::memory_order_acquire); }
  // SYNCs lost because the ring was full (the newest is dropped) ...
  [[nodiscard]] std::uint64_t ring_dropped() const noexcept { return ring_dropped_.load(std::memory_order_acquire); }
  // ... and because the tap's socket buffer was (SO_RXQ_OVFL). Either rising makes the
  // pairing of wire_latency() unsound for that run.
  [[nodiscard]] std::uint64_t kernel_dropped() const noexcept { return kernel_dropped_.load(std::memory_order_acquire); }

 private:
  void run() noexcept;
  void push(const SyncStamp& s) noexcept;

  std::span<SyncStamp> ring_;
  Socket socket_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> head_{0};  // next write (producer)
  std::atomic<std::size_t> tail_{0};  // next read (consumer)
  std::atomic<std::uint64_t> seen_{0};
  std::atomic<std::uint64_t> ring_dropped_{0};
  std::atomic<std::uint64_t> kernel_dropped_{0};
};

}  // namespace aslpd::socketcan
