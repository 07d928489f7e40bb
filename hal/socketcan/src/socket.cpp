#include "aslpd/socketcan/socket.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <linux/if_arp.h>
#include <sys/ioctl.h>

#include "socket_internal.hpp"

namespace aslpd::socketcan {

const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kNoCanSupport: return "kernel has no SocketCAN (PF_CAN/CAN_RAW)";
    case Status::kNameTooLong: return "interface name too long";
    case Status::kNoSuchInterface: return "no such interface";
    case Status::kInterfaceDown: return "interface is down";
    case Status::kPermissionDenied: return "permission denied";
    case Status::kNotCanInterface: return "not a CAN interface";
    case Status::kFdNotSupported: return "interface does not support CAN FD";
    case Status::kTooManyFilters: return "too many filters";
    case Status::kSocketError: return "socket setup failed";
    case Status::kAlreadyOpen: return "socket already open";
    case Status::kNotOpen: return "socket not open";
    case Status::kTimeout: return "timeout";
    case Status::kTxQueueFull: return "TX queue full (ENOBUFS)";
    case Status::kInvalidFrame: return "invalid frame";
    case Status::kShortWrite: return "short write";
    case Status::kShortRead: return "short read";
    case Status::kNetworkDown: return "network down";
    case Status::kIoError: return "I/O error";
  }
  return "unknown status";
}

using detail::kCanFdMtu;
using detail::kCanMtu;
using detail::to_timespec;

namespace {

__attribute__((format(printf, 2, 3))) void set_text(OpenText* t, const char* fmt, ...) noexcept {
  if (t == nullptr) return;
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(t->text.data(), t->text.size(), fmt, ap);
  va_end(ap);
}

void to_kernel(const Filter& f, std::uint32_t& can_id, std::uint32_t& can_mask) noexcept {
  const std::uint32_t idmask = f.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
  can_id = (f.id & idmask) | (f.extended ? CAN_EFF_FLAG : 0u) | (f.remote ? CAN_RTR_FLAG : 0u) |
           (f.invert ? CAN_INV_FILTER : 0u);
  can_mask = (f.mask & idmask) | CAN_EFF_FLAG | CAN_RTR_FLAG;
}

}  // namespace

Socket::~Socket() { close(); }

Socket::Socket(Socket&& o) noexcept
    : ops_(o.ops_),
      fd_(o.fd_),
      ifindex_(o.ifindex_),
      fd_enabled_(o.fd_enabled_),
      error_mask_(o.error_mask_),
      bus_state_(o.bus_state_),
      filter_count_(o.filter_count_),
      filters_(o.filters_),
      counters_(o.counters_) {
  o.fd_ = -1;
}

Socket& Socket::operator=(Socket&& o) noexcept {
  if (this != &o) {
    close();
    ops_ = o.ops_;
    fd_ = o.fd_;
    ifindex_ = o.ifindex_;
    fd_enabled_ = o.fd_enabled_;
    error_mask_ = o.error_mask_;
    bus_state_ = o.bus_state_;
    filter_count_ = o.filter_count_;
    filters_ = o.filters_;
    counters_ = o.counters_;
    o.fd_ = -1;
  }
  return *this;
}

void Socket::close() noexcept {
  if (fd_ >= 0) {
    ops_->close(fd_);
    fd_ = -1;
  }
}

Status Socket::apply_filters(int fd, std::span<const Filter> filters) noexcept {
  if (filters.size() > kMaxFilters) return Status::kTooManyFilters;
  std::array<can_filter, kMaxFilters> k{};
  std::size_t n = 0;
  if (filters.empty()) {
    k[0].can_id = 0;  // mask 0: everything passes
    k[0].can_mask = 0;
    n = 1;
  } else {
    for (const Filter& f : filters) {
      to_kernel(f, k[n].can_id, k[n].can_mask);
      ++n;
    }
  }
  const int r = ops_->setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(), static_cast<socklen_t>(n * sizeof(can_filter)));
  if (r < 0) return r == -EPERM || r == -EACCES ? Status::kPermissionDenied : Status::kSocketError;
  for (std::size_t i = 0; i < n; ++i) {
    filters_[2 * i] = k[i].can_id;
    filters_[2 * i + 1] = k[i].can_mask;
  }
  filter_count_ = n;
  return Status::kOk;
}

Status Socket::open(const char* interface, const Options& options, OpenText* text) noexcept {
  if (text != nullptr) text->text[0] = '\0';
  if (fd_ >= 0) {
    set_text(text, "%s: socket already open", interface != nullptr ? interface : "?");
    return Status::kAlreadyOpen;
  }
  if (interface == nullptr || interface[0] == '\0') {
    set_text(text, "no interface name given");
    return Status::kNoSuchInterface;
  }
  if (std::strlen(interface) >= IFNAMSIZ) {
    set_text(text, "interface name '%.40s...' is longer than IFNAMSIZ-1 (15) characters", interface);
    return Status::kNameTooLong;
  }
  if (options.filters.size() > kMaxFilters) {
    set_text(text, "%s: more than kMaxFilters (16) filters", interface);
    return Status::kTooManyFilters;
  }

  const int fd = ops_->socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (fd == -EAFNOSUPPORT || fd == -EPROTONOSUPPORT) {
      set_text(text, "%s: this kernel has no SocketCAN (socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: %s); "
               "load can and can-raw, or run under tools/vm/with-vcan.sh", interface, std::strerror(-fd));
      return Status::kNoCanSupport;
    }
    if (fd == -EPERM || fd == -EACCES) {
      set_text(text, "%s: not permitted to create a CAN raw socket (%s)", interface, std::strerror(-fd));
      return Status::kPermissionDenied;
    }
    set_text(text, "%s: socket(PF_CAN) failed: %s", interface, std::strerror(-fd));
    return Status::kSocketError;
  }

  auto fail = [&](Status s) noexcept {
    ops_->close(fd);
    return s;
  };

  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface, std::strlen(interface) + 1);
  int r = ops_->ioctl_ifreq(fd, SIOCGIFINDEX, &ifr);
  if (r < 0) {
    if (r == -ENODEV) {
      set_text(text, "%s: no such interface (vcan: ip link add dev %s type vcan; real CAN: check the driver)",
               interface, interface);
      return fail(Status::kNoSuchInterface);
    }
    set_text(text, "%s: SIOCGIFINDEX failed: %s", interface, std::strerror(-r));
    return fail(Status::kSocketError);
  }
  const int ifindex = ifr.ifr_ifindex;

  r = ops_->ioctl_ifreq(fd, SIOCGIFHWADDR, &ifr);
  if (r == 0 && ifr.ifr_hwaddr.sa_family != ARPHRD_CAN) {
    set_text(text, "%s: not a CAN interface (link type is not ARPHRD_CAN)", interface);
    return fail(Status::kNotCanInterface);
  }

  r = ops_->ioctl_ifreq(fd, SIOCGIFFLAGS, &ifr);
  if (r < 0) {
    set_text(text, "%s: SIOCGIFFLAGS failed: %s", interface, std::strerror(-r));
    return fail(Status::kSocketError);
  }
  if ((ifr.ifr_flags & IFF_UP) == 0) {
    set_text(text, "%s: interface is down: ip link set %s up (real CAN: set bitrate and restart-ms first, see docs/vcan-vm.md)",
             interface, interface);
    return fail(Status::kInterfaceDown);
  }

  if (options.fd) {
    r = ops_->ioctl_ifreq(fd, SIOCGIFMTU, &ifr);
    if (r < 0 || ifr.ifr_mtu != static_cast<int>(kCanFdMtu)) {
      set_text(text, "%s: CAN FD requested but the interface MTU is not 72 (ip link set %s mtu 72, or an FD-capable controller)",
               interface, interface);
      return fail(Status::kFdNotSupported);
    }
  }

  // Options and filters before bind: no frame arrives unfiltered.
  Status st = apply_filters(fd, options.filters);
  if (st != Status::kOk) {
    set_text(text, "%s: setting CAN_RAW_FILTER failed", interface);
    return fail(st);
  }
  auto setopt = [&](int level, int name, int value, const char* what) noexcept {
    const int rr = ops_->setsockopt(fd, level, name, &value, sizeof value);
    if (rr < 0) set_text(text, "%s: setsockopt(%s) failed", interface, what);
    return rr >= 0;
  };
  const can_err_mask_t err_mask = options.error_mask & CAN_ERR_MASK;
  if (ops_->setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0) {
    set_text(text, "%s: setsockopt(%s) failed", interface, "CAN_RAW_ERR_FILTER");
    return fail(Status::kSocketError);
  }
  if (!setopt(SOL_CAN_RAW, CAN_RAW_LOOPBACK, options.loopback ? 1 : 0, "CAN_RAW_LOOPBACK") ||
      !setopt(SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, options.receive_own ? 1 : 0, "CAN_RAW_RECV_OWN_MSGS") ||
      !setopt(SOL_SOCKET, SO_RXQ_OVFL, 1, "SO_RXQ_OVFL")) {
    return fail(Status::kSocketError);
  }
  if (options.fd && !setopt(SOL_CAN_RAW, CAN_RAW_FD_FRAMES, 1, "CAN_RAW_FD_FRAMES")) return fail(Status::kFdNotSupported);
  if (options.timestamps && !setopt(SOL_SOCKET, SO_TIMESTAMPNS, 1, "SO_TIMESTAMPNS")) return fail(Status::kSocketError);
  if (options.receive_buffer_bytes > 0 && !setopt(SOL_SOCKET, SO_RCVBUF, options.receive_buffer_bytes, "SO_RCVBUF")) {
    return fail(Status::kSocketError);
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  r = ops_->bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  if (r < 0) {
    if (r == -ENODEV) {
      set_text(text, "%s: interface vanished before bind", interface);
      return fail(Status::kNoSuchInterface);
    }
    if (r == -ENETDOWN) {
      set_text(text, "%s: interface is down: ip link set %s up", interface, interface);
      return fail(Status::kInterfaceDown);
    }
    if (r == -EPERM || r == -EACCES) {
      set_text(text, "%s: bind not permitted (%s)", interface, std::strerror(-r));
      return fail(Status::kPermissionDenied);
    }
    set_text(text, "%s: bind failed: %s", interface, std::strerror(-r));
    return fail(Status::kSocketError);
  }

  fd_ = fd;
  ifindex_ = ifindex;
  fd_enabled_ = options.fd;
  error_mask_ = err_mask;
  bus_state_ = BusState::kErrorActive;
  return Status::kOk;
}

Status Socket::set_filters(std::span<const Filter> filters) noexcept {
  if (fd_ < 0) return Status::kNotOpen;
  return apply_filters(fd_, filters);
}

bool Socket::matches_filters(std::uint32_t raw_id) const noexcept {
  // Mirrors the kernel's (net/can/af_can.c) receive-list matching.
  for (std::size_t i = 0; i < filter_count_; ++i) {
    const std::uint32_t id = filters_[2 * i];
    std::uint32_t mask = filters_[2 * i + 1];
    const bool inv = (id & CAN_INV_FILTER) != 0;
    if ((mask & CAN_EFF_FLAG) != 0 && (id & CAN_EFF_FLAG) == 0) mask &= (CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
    const bool hit = (raw_id & mask) == (id & mask);
    if (hit != inv) return true;
  }
  return false;
}

Status Socket::encode_tx(const hal::CanFrame& f, std::byte* dst, std::size_t& size) noexcept {
  const bool fd = f.is_fd();
  const bool ext = f.is_extended();
  const bool rtr = (f.flags & hal::can_flag::kRemote) != 0;
  if ((fd && !fd_enabled_) || !hal::valid_can_length(f.len, fd) || (fd && rtr) || f.is_error() ||
      f.id > (ext ? CAN_EFF_MASK : CAN_SFF_MASK)) {
    ++counters_.tx_invalid;
    return Status::kInvalidFrame;
  }
  canfd_frame k{};
  k.can_id = f.id | (ext ? CAN_EFF_FLAG : 0u) | (rtr ? CAN_RTR_FLAG : 0u);
  k.len = f.len;
  if (fd) {
    k.flags = static_cast<std::uint8_t>(((f.flags & hal::can_flag::kBrs) != 0 ? CANFD_BRS : 0) |
                                        ((f.flags & hal::can_flag::kEsi) != 0 ? CANFD_ESI : 0));
  }
  std::memcpy(k.data, f.data.data(), f.len);
  size = fd ? kCanFdMtu : kCanMtu;
  std::memcpy(dst, &k, size);
  return Status::kOk;
}

Status Socket::tx_errno(ssize_t n) noexcept {
  if (n == -ENOBUFS) {
    ++counters_.tx_queue_full;
    return Status::kTxQueueFull;
  }
  if (n == -EAGAIN || n == -EWOULDBLOCK || n == -EINTR) {
    ++counters_.tx_would_block;
    return Status::kTimeout;  // caller decides whether to wait
  }
  ++counters_.tx_errors;
  return n == -ENETDOWN ? Status::kNetworkDown : Status::kIoError;
}

Status Socket::send_once(const hal::CanFrame& f) noexcept {
  alignas(8) std::array<std::byte, kCanFdMtu> buf{};
  std::size_t size = 0;
  if (const Status s = encode_tx(f, buf.data(), size); s != Status::kOk) return s;
  const ssize_t n = ops_->send(fd_, buf.data(), size, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(size)) {
    ++counters_.tx_frames;
    return Status::kOk;
  }
  if (n >= 0) {
    ++counters_.tx_errors;
    return Status::kShortWrite;
  }
  return tx_errno(n);
}

Status Socket::try_send(const hal::CanFrame& frame) noexcept {
  if (fd_ < 0) return Status::kNotOpen;
  return send_once(frame);
}

Status Socket::send(const hal::CanFrame& frame, std::int64_t deadline_ns) noexcept {
  if (fd_ < 0) return Status::kNotOpen;
  for (;;) {
    const Status s = send_once(frame);
    if (s != Status::kTimeout) return s;
    const std::int64_t left = deadline_ns - ops_->monotonic_ns();
    if (left <= 0) {
      ++counters_.tx_timeouts;
      return Status::kTimeout;
    }
    pollfd p{fd_, POLLOUT, 0};
    const timespec ts = to_timespec(left);
    const int r = ops_->ppoll(&p, 1, &ts);
    if (r < 0 && r != -EINTR) {
      ++counters_.tx_errors;
      return Status::kIoError;
    }
  }
}

void Socket::account_error(const hal::CanFrame& f) noexcept {
  ++counters_.rx_error_frames;
  const ErrorInfo e = decode_error(f);
  if (e.bus_off) ++counters_.bus_off;
  if (e.restarted) ++counters_.restarted;
  if (e.no_ack) ++counters_.no_ack;
  if (e.controller) ++counters_.controller_problems;
  if (e.protocol) ++counters_.protocol_violations;
  if (e.lost_arbitration) ++counters_.lost_arbitration;
  if (e.bus_error) ++counters_.bus_errors;
  if (e.tx_timeout) ++counters_.tx_timeout_errors;
  if (e.transceiver) ++counters_.transceiver_errors;
  if (e.controller && (e.controller_bits & (ctrl::kRxPassive | ctrl::kTxPassive)) != 0) ++counters_.error_passive;
  if (e.controller && (e.controller_bits & (ctrl::kRxWarning | ctrl::kTxWarning)) != 0) ++counters_.error_warning;
  if (e.controller && (e.controller_bits & ctrl::kRxOverflow) != 0) ++counters_.rx_overflow;
  if (e.implies_state) bus_state_ = e.state;
}

Status Socket::try_receive(hal::CanFrame& frame) noexcept {
  if (fd_ < 0) return Status::kNotOpen;
  return receive_once(frame);
}

Status Socket::receive(hal::CanFrame& frame, std::int64_t deadline_ns) noexcept {
  if (fd_ < 0) return Status::kNotOpen;
  for (;;) {
    const Status s = receive_once(frame);
    if (s != Status::kTimeout) return s;
    const std::int64_t left = deadline_ns - ops_->monotonic_ns();
    if (left <= 0) {
      ++counters_.rx_timeouts;
      return Status::kTimeout;
    }
    pollfd p{fd_, POLLIN, 0};
    const timespec ts = to_timespec(left);
    const int r = ops_->ppoll(&p, 1, &ts);
    if (r < 0 && r != -EINTR) {
      ++counters_.rx_errors;
      return Status::kIoError;
    }
  }
}

}  // namespace aslpd::socketcan
