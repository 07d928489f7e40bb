// A raw SocketCAN socket (PF_CAN / SOCK_RAW / CAN_RAW) bound to one interface.
//
// Lifecycle: open() does all setup (socket, options, filters, bind, link checks) and may
// fail with a clear Status plus a human-readable text. After open, nothing allocates:
// send/receive work on caller-provided hal::CanFrames and on buffers inside the Socket.
// Errors are values (Status), never exceptions; this file builds with -fno-exceptions.
//
// Memory: sizeof(Socket) is about 0.6 KB (filter copy, control-message buffer, counters),
// no heap. Kernel side: the socket's receive buffer (SO_RCVBUF, default ~200 KB on Linux;
// an overflow drops frames and shows in counters().rx_dropped).
//
// Syscalls per call (happy path):
//   send:     1 send(). If the socket buffer is full (EAGAIN): +1 clock read, +1 ppoll and
//             +1 send per retry until the deadline. ENOBUFS (the interface's TX queue is full)
//             returns kTxQueueFull at once: no retry, no wait (poll(POLLOUT) would not wait
//             for TX queue space on a real CAN interface anyway).
//   receive:  1 recvmsg() when a frame is queued; otherwise +1 clock read +1 ppoll +1 recvmsg
//             per wake-up until the deadline. Error frames are decoded on the way (no syscall).
//   send_batch:    1 sendmmsg() per kMaxBatch frames; a partial result (the kernel took
//             fewer) is retried for the rest at once, EAGAIN waits as send() does (+1 clock
//             read +1 ppoll per retry until the deadline), ENOBUFS returns kTxQueueFull at
//             once with the frames before it sent. Stack: ~2.5 KB (kMaxBatch frames, iovecs
//             and mmsghdrs), no heap.
//   receive_batch: as receive() until the first frame, then 1 recvmmsg() per kMaxBatch
//             frames. Stack: ~4.7 KB (kMaxBatch frames + 128-byte control buffers, iovecs,
//             mmsghdrs), no heap.
//   open:     socket + ~8 setsockopt + 4 ioctl (index, flags, hw type, MTU) + bind.
//
// Receive timestamps: SO_TIMESTAMPNS, i.e. the kernel's CLOCK_REALTIME stamp taken when
// the frame reached the socket layer (on vcan: at send time of the peer). It arrives as a
// control message of the same recvmsg, so it costs no extra syscall (SIOCGSTAMPNS would).
// Dropped frames: SO_RXQ_OVFL, the kernel's per-socket count of frames dropped because
// the receive buffer was full, also a control message of each recvmsg. The kernel stamps
// the count on a frame when it queues it, so drops become visible with the first frame
// queued after them (not with the backlog that filled the buffer).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "aslpd/socketcan/error_frame.hpp"
#include "aslpd/socketcan/socket_ops.hpp"

namespace aslpd::socketcan {

// Result of every operation. Fixed numbers, grouped by kind.
enum class Status : std::uint8_t {
  kOk = 0,
  // open (10..29)
  kNoCanSupport = 10,      // socket(PF_CAN) failed with EAFNOSUPPORT: kernel without CONFIG_CAN / can-raw
  kNameTooLong = 11,       // interface name >= IFNAMSIZ
  kNoSuchInterface = 12,   // no interface of that name
  kInterfaceDown = 13,     // interface exists but IFF_UP is not set (ip link set <if> up)
  kPermissionDenied = 14,  // EPERM/EACCES
  kNotCanInterface = 15,   // interface exists but is not a CAN device (ARPHRD_CAN)
  kFdNotSupported = 16,    // FD requested but the interface MTU is not CANFD_MTU
  kTooManyFilters = 17,    // more than kMaxFilters filters
  kSocketError = 18,       // any other setup failure (see the open text)
  kAlreadyOpen = 19,
  // I/O (30..49)
  kNotOpen = 30,
  kTimeout = 31,           // deadline passed without a frame (receive) or buffer space (send)
  kTxQueueFull = 32,       // ENOBUFS: the interface TX queue is full; frame NOT sent (counted)
  kInvalidFrame = 33,      // bad length / id, or FD frame on a socket opened without FD
  kShortWrite = 34,        // the kernel took fewer bytes than a frame (counted)
  kShortRead = 35,         // recvmsg returned neither CAN_MTU nor CANFD_MTU bytes (counted, dropped)
  kNetworkDown = 36,       // ENETDOWN: the interface went down (or controller is bus-off on some drivers)
  kIoError = 37,           // any other errno from send/recvmsg/ppoll
};
[[nodiscard]] const char* to_string(Status s) noexcept;

// A receive filter in the kernel's sense: a frame passes when (frame_id & mask) == (id & mask)
// (inverted: !=), for frames of the same format (standard vs extended). Remote frames only
// pass a filter with remote = true. Error frames are governed by Options::error_mask instead.
struct Filter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
  bool remote = false;
  bool invert = false;
  // Exactly one standard (11-bit) id.
  [[nodiscard]] static constexpr Filter exact(std::uint32_t std_id) noexcept { return {std_id, 0x7FFu, false, false, false}; }
  [[nodiscard]] static constexpr Filter exact_extended(std::uint32_t ext_id) noexcept {
    return {ext_id, 0x1FFFFFFFu, true, false, false};
  }
};
inline constexpr std::size_t kMaxFilters = 16;
// Frames per sendmmsg()/recvmmsg(): a CiA 402 cycle of up to 15 RPDOs + SYNC in one call.
// Larger batches are cut into calls of this many (the arrays live on the caller's stack).
inline constexpr int kMaxBatch = 16;

struct Options {
  bool fd = false;                     // CAN_RAW_FD_FRAMES: send and receive FD frames too
  std::span<const Filter> filters{};   // copied at open; empty = receive every data frame
  // CAN_RAW_ERR_FILTER: which error classes (CAN_ERR_* bits) the driver reports to us.
  // Default: all. 0 = no error frames.
  std::uint32_t error_mask = 0x1FFFFFFFu;
  bool timestamps = true;              // SO_TIMESTAMPNS
  bool loopback = true;                // CAN_RAW_LOOPBACK: other local sockets see our frames
  bool receive_own = false;            // CAN_RAW_RECV_OWN_MSGS
  int receive_buffer_bytes = 0;        // SO_RCVBUF; 0 = kernel default
};

// Every counter only grows; reading them costs nothing (plain memory).
struct Counters {
  std::uint64_t tx_frames = 0;       // frames the kernel accepted
  std::uint64_t tx_queue_full = 0;   // ENOBUFS results (frame not sent)
  std::uint64_t tx_would_block = 0;  // EAGAIN seen (each retry); a send that then times out is also in tx_timeouts
  std::uint64_t tx_timeouts = 0;
  std::uint64_t tx_errors = 0;       // short writes, ENETDOWN, other errno
  std::uint64_t tx_invalid = 0;      // frames refused before the syscall (kInvalidFrame)
  std::uint64_t rx_frames = 0;       // data frames delivered to the caller
  std::uint64_t rx_error_frames = 0; // error frames delivered to the caller (also counted by kind below)
  std::uint64_t rx_dropped = 0;      // dropped by the kernel for a full receive buffer (SO_RXQ_OVFL)
  std::uint64_t rx_overflow = 0;     // controller error frames reporting RX overflow
                                     // (CAN_ERR_CRTL_RX_OVERFLOW): >= 1 frame lost in hardware each
  std::uint64_t rx_filtered = 0;     // received but not matching the current filters (queued before
                                     // set_filters() replaced them): discarded, never delivered
  std::uint64_t rx_short = 0;        // reads of a wrong size (dropped)
  std::uint64_t rx_timeouts = 0;
  std::uint64_t rx_errors = 0;       // recvmsg/ppoll errno other than EAGAIN/EINTR
  // Error frames by kind (one frame may count in several).
  std::uint64_t bus_off = 0;
  std::uint64_t error_passive = 0;
  std::uint64_t error_warning = 0;
  std::uint64_t restarted = 0;
  std::uint64_t no_ack = 0;
  std::uint64_t controller_problems = 0;
  std::uint64_t protocol_violations = 0;
  std::uint64_t lost_arbitration = 0;
  std::uint64_t bus_errors = 0;
  std::uint64_t tx_timeout_errors = 0;
  std::uint64_t transceiver_errors = 0;
};

// A human-readable open failure ("vcan0: interface is down: ip link set vcan0 up").
struct OpenText {
  std::array<char, 160> text{};
  [[nodiscard]] const char* c_str() const noexcept { return text.data(); }
};

class Socket {
 public:
  explicit Socket(SocketOps& ops = posix_socket_ops()) noexcept : ops_(&ops) {}
  ~Socket();
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  Socket(Socket&& other) noexcept;
  Socket& operator=(Socket&& other) noexcept;

  // Opens a non-blocking raw socket on `interface` (e.g. "can0", "vcan0"): checks that the
  // interface exists, is up, is CAN (and FD-capable if options.fd), sets filters and
  // options before bind (no frame slips in unfiltered). On failure the socket stays closed,
  // and `text` (if given) says what happened and what to do.
  Status open(const char* interface, const Options& options = {}, OpenText* text = nullptr) noexcept;
  void close() noexcept;
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }
  [[nodiscard]] int fd() const noexcept { return fd_; }   // for the caller's own poll sets
  [[nodiscard]] int interface_index() const noexcept { return ifindex_; }
  [[nodiscard]] bool fd_enabled() const noexcept { return fd_enabled_; }

  // Sends one frame; waits (ppoll) for socket buffer space until `deadline_ns`
  // (CLOCK_MONOTONIC, see SocketOps::monotonic_ns). kTxQueueFull returns at once.
  Status send(const hal::CanFrame& frame, std::int64_t deadline_ns) noexcept;
  // Sends without waiting at all.
  Status try_send(const hal::CanFrame& frame) noexcept;
  // Sends frames[0..count) in order with as few sendmmsg() calls as the kernel allows,
  // each frame with send()'s semantics (waits for socket buffer space until deadline_ns;
  // kTxQueueFull at once). `sent` = how many went: a prefix; on an error frames[sent] is
  // the one that failed (invalid frames are refused before any syscall of their chunk).
  Status send_batch(const hal::CanFrame* frames, int count, std::int64_t deadline_ns, int& sent) noexcept;

  // Receives the next data or error frame, waiting until `deadline_ns` (CLOCK_MONOTONIC).
  // Error frames come back with hal::can_flag::kError (decode with decode_error()); they
  // also update bus_state() and the per-kind counters. Frames not matching the current
  // filters are counted (rx_filtered) and skipped.
  Status receive(hal::CanFrame& frame, std::int64_t deadline_ns) noexcept;
  // Receives only what is already queued (kTimeout when nothing is).
  Status try_receive(hal::CanFrame& frame) noexcept;
  // Waits until deadline_ns for the first frame (as receive()), then takes what else is
  // queued, up to `max` frames, with recvmmsg(); error frames included (as receive()).
  // `got` frames are valid whatever the status: kOk (got >= 1), kTimeout (got == 0), or
  // the error that stopped the batch (frames before it are kept). Wrong-size reads are
  // counted (rx_short) and skipped, not returned, so one bad read does not lose the batch.
  Status receive_batch(hal::CanFrame* frames, int max, std::int64_t deadline_ns, int& got) noexcept;

  // Replaces the kernel filters (empty = all data frames). One setsockopt.
  Status set_filters(std::span<const Filter> filters) noexcept;

  [[nodiscard]] const Counters& counters() const noexcept { return counters_; }
  [[nodiscard]] BusState bus_state() const noexcept { return bus_state_; }
  [[nodiscard]] SocketOps& ops() const noexcept { return *ops_; }

 private:
  Status send_once(const hal::CanFrame& frame) noexcept;
  // Kernel bytes of a frame into dst (kCanFdMtu bytes room), or kInvalidFrame (counted).
  Status encode_tx(const hal::CanFrame& frame, std::byte* dst, std::size_t& size) noexcept;
  Status tx_errno(ssize_t n) noexcept;  // -errno of send/sendmmsg -> status (counted)
  Status receive_once(hal::CanFrame& frame) noexcept;   // kTimeout == nothing queued
  // One received message -> frame; delivered = false: filtered out (counted), not an error.
  Status decode_rx(const std::byte* buf, std::size_t size, int msg_flags, const std::byte* control,
                   std::size_t control_len, hal::CanFrame& out, bool& delivered) noexcept;
  Status wait_ready(short events, std::int64_t deadline_ns) noexcept;  // kOk, kTimeout, kIoError
  Status send_chunk(const hal::CanFrame* frames, int count, std::int64_t deadline_ns, int& sent) noexcept;
  int receive_chunk(hal::CanFrame* frames, int max, Status& status, bool& full) noexcept;
  bool matches_filters(std::uint32_t raw_id) const noexcept;
  void account_error(const hal::CanFrame& frame) noexcept;
  Status apply_filters(int fd, std::span<const Filter> filters) noexcept;

  SocketOps* ops_;
  int fd_ = -1;
  int ifindex_ = 0;
  bool fd_enabled_ = false;
  std::uint32_t error_mask_ = 0;
  BusState bus_state_ = BusState::kErrorActive;
  std::size_t filter_count_ = 0;
  // Kernel-encoded filters (can_id, can_mask), kept to recheck frames queued before a change.
  std::array<std::uint32_t, 2 * kMaxFilters> filters_{};
  alignas(8) std::array<std::byte, 80> frame_buf_{};    // struct canfd_frame (72 bytes)
  alignas(8) std::array<std::byte, 128> control_buf_{}; // cmsgs: timespec + u32 overflow count
  Counters counters_{};
};

}  // namespace aslpd::socketcan
