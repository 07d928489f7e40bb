// A scripted stand-in for the kernel behind aslpd::socketcan::SocketOps.
// Frames handed to the socket are built here from the kernel's own structs and
// constants (<linux/can.h>, <linux/can/error.h>), not with the transport's encoder,
// and control messages are built with the libc CMSG_* macros, independently of the
// transport's own cmsg walking.
#pragma once

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <deque>
#include <map>
#include <string>
#include <vector>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <linux/if_arp.h>
#include <sys/ioctl.h>

#include "aslpd/socketcan/socket_ops.hpp"

namespace aslpd::socketcan::test {

struct FakeInterface {
  int index = 7;
  bool up = true;
  unsigned short hw_type = ARPHRD_CAN;
  int mtu = static_cast<int>(CANFD_MTU);
};

struct RxItem {
  int error = 0;                 // -errno to return instead of data
  std::vector<std::uint8_t> bytes;
  bool has_time = false;
  timespec time{};
  bool has_drops = false;
  std::uint32_t drops = 0;
  std::int64_t ready_at_ns = 0;  // the item is only readable from this fake time on
};

struct SockOpt {
  int level;
  int name;
  std::vector<std::uint8_t> value;
};

class FakeSocketOps final : public SocketOps {
 public:
  FakeSocketOps() {
    sent.reserve(64);
    polls.reserve(64);
    calls.reserve(256);
  }

  // --- configuration
  std::map<std::string, FakeInterface> interfaces{{"vcan0", FakeInterface{}}};
  int socket_result = 3;  // fd, or -errno
  int bind_result = 0;
  std::deque<ssize_t> send_script;  // results of successive send() calls; empty = whole frame accepted
  std::deque<RxItem> rx;
  std::int64_t now = 1'000'000'000;

  // --- observations
  std::vector<SockOpt> sockopts;
  std::vector<std::vector<std::uint8_t>> sent;  // bytes the kernel accepted
  struct Poll {
    short events;
    std::int64_t timeout_ns;
  };
  std::vector<Poll> polls;
  std::vector<std::string> calls;  // syscall names in order (reserved: no allocation for short names)
  int open_fds = 0;
  bool record = true;  // false: observe nothing (no allocation inside calls)
  void note(const char* name) {
    if (record) calls.emplace_back(name);
  }
  int bound_ifindex = -1;

  // --- helpers to script received frames, built from the kernel's layout
  static RxItem classic(canid_t id, std::initializer_list<std::uint8_t> data) {
    can_frame f{};
    f.can_id = id;
    f.len = static_cast<std::uint8_t>(data.size());
    std::copy(data.begin(), data.end(), f.data);
    RxItem it;
    it.bytes.resize(sizeof f);
    std::memcpy(it.bytes.data(), &f, sizeof f);
    return it;
  }
  static RxItem fd(canid_t id, std::uint8_t len, std::uint8_t fill, std::uint8_t fd_flags = 0) {
    canfd_frame f{};
    f.can_id = id;
    f.len = len;
    f.flags = fd_flags;
    std::memset(f.data, fill, len);
    RxItem it;
    it.bytes.resize(sizeof f);
    std::memcpy(it.bytes.data(), &f, sizeof f);
    return it;
  }
  // An error frame exactly as a driver builds it (alloc_can_err_skb: id CAN_ERR_FLAG|class, len CAN_ERR_DLC).
  static RxItem error(canid_t classes, std::array<std::uint8_t, 8> data) {
    can_frame f{};
    f.can_id = CAN_ERR_FLAG | classes;
    f.len = CAN_ERR_DLC;
    std::memcpy(f.data, data.data(), 8);
    RxItem it;
    it.bytes.resize(sizeof f);
    std::memcpy(it.bytes.data(), &f, sizeof f);
    return it;
  }

  const SockOpt* find_opt(int level, int name) const {
    for (const auto& o : sockopts)
      if (o.level == level && o.name == name) return &o;
    return nullptr;
  }

  // --- SocketOps
  int socket(int domain, int type, int protocol) noexcept override {
    note("socket");
    if (domain != PF_CAN || (type & SOCK_RAW) == 0 || protocol != CAN_RAW) return -EINVAL;
    if (socket_result >= 0) ++open_fds;
    return socket_result;
  }
  int close(int) noexcept override {
    note("close");
    --open_fds;
    return 0;
  }
  int setsockopt(int, int level, int name, const void* value, socklen_t len) noexcept override {
    note("setsockopt");
    SockOpt o{level, name, std::vector<std::uint8_t>(len)};
    if (len > 0) std::memcpy(o.value.data(), value, len);
    sockopts.push_back(std::move(o));
    return 0;
  }
  int getsockopt(int, int, int, void*, socklen_t*) noexcept override { return -ENOPROTOOPT; }
  int bind(int, const sockaddr* addr, socklen_t len) noexcept override {
    note("bind");
    if (len != sizeof(sockaddr_can)) return -EINVAL;
    sockaddr_can a{};
    std::memcpy(&a, addr, sizeof a);
    if (a.can_family != AF_CAN) return -EINVAL;
    bound_ifindex = a.can_ifindex;
    return bind_result;
  }
  int ioctl_ifreq(int, unsigned long request, ifreq* ifr) noexcept override {
    note("ioctl");
    auto it = interfaces.find(ifr->ifr_name);
    if (it == interfaces.end()) return -ENODEV;
    const FakeInterface& i = it->second;
    switch (request) {
      case SIOCGIFINDEX: ifr->ifr_ifindex = i.index; return 0;
      case SIOCGIFFLAGS: ifr->ifr_flags = static_cast<short>(i.up ? (IFF_UP | IFF_RUNNING | IFF_NOARP) : IFF_NOARP); return 0;
      case SIOCGIFHWADDR: ifr->ifr_hwaddr.sa_family = i.hw_type; return 0;
      case SIOCGIFMTU: ifr->ifr_mtu = i.mtu; return 0;
      default: return -EINVAL;
    }
  }
  int ppoll(pollfd* fds, nfds_t, const timespec* timeout) noexcept override {
    note("ppoll");
    const std::int64_t t = timeout == nullptr ? -1 : timeout->tv_sec * 1'000'000'000LL + timeout->tv_nsec;
    if (record) polls.push_back({fds[0].events, t});
    // Readable data that becomes ready before the timeout wakes us early.
    if ((fds[0].events & POLLIN) != 0 && !rx.empty() && (t < 0 || rx.front().ready_at_ns <= now + t)) {
      if (rx.front().ready_at_ns > now) now = rx.front().ready_at_ns;
      fds[0].revents = POLLIN;
      return 1;
    }
    if ((fds[0].events & POLLOUT) != 0) {  // pretend space frees up after 100 us
      now += 100'000;
      fds[0].revents = POLLOUT;
      return 1;
    }
    now += t;
    fds[0].revents = 0;
    return 0;
  }
  ssize_t send(int, const void* buf, std::size_t len, int) noexcept override {
    note("send");
    ssize_t r = static_cast<ssize_t>(len);
    if (!send_script.empty()) {
      r = send_script.front();
      send_script.pop_front();
    }
    if (record && r == static_cast<ssize_t>(len)) {
      std::vector<std::uint8_t> b(len);
      std::memcpy(b.data(), buf, len);
      sent.push_back(std::move(b));
    }
    return r;
  }
  ssize_t recvmsg(int, msghdr* msg, int) noexcept override {
    note("recvmsg");
    if (rx.empty() || rx.front().ready_at_ns > now) return -EAGAIN;
    RxItem it = std::move(rx.front());
    rx.pop_front();
    if (it.error != 0) return it.error;
    const std::size_t cap = msg->msg_iov[0].iov_len;
    const std::size_t n = std::min(cap, it.bytes.size());
    std::memcpy(msg->msg_iov[0].iov_base, it.bytes.data(), n);
    msg->msg_flags = it.bytes.size() > cap ? MSG_TRUNC : 0;
    // Control messages, built with the libc macros.
    std::size_t used = 0;
    cmsghdr* c = CMSG_FIRSTHDR(msg);
    if (it.has_time && c != nullptr) {
      c->cmsg_level = SOL_SOCKET;
      c->cmsg_type = SO_TIMESTAMPNS;
      c->cmsg_len = CMSG_LEN(sizeof(timespec));
      std::memcpy(CMSG_DATA(c), &it.time, sizeof(timespec));
      used += CMSG_SPACE(sizeof(timespec));
      c = CMSG_NXTHDR(msg, c);
    }
    if (it.has_drops && c != nullptr) {
      c->cmsg_level = SOL_SOCKET;
      c->cmsg_type = SO_RXQ_OVFL;
      c->cmsg_len = CMSG_LEN(sizeof(std::uint32_t));
      std::memcpy(CMSG_DATA(c), &it.drops, sizeof(std::uint32_t));
      used += CMSG_SPACE(sizeof(std::uint32_t));
    }
    msg->msg_controllen = used;
    return static_cast<ssize_t>(it.bytes.size() > cap ? cap : it.bytes.size());
  }
  std::int64_t monotonic_ns() noexcept override { return now; }
};

}  // namespace aslpd::socketcan::test
