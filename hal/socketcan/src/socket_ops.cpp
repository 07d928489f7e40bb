#include "aslpd/socketcan/socket_ops.hpp"

#include <cerrno>

#include <sys/ioctl.h>
#include <unistd.h>

namespace aslpd::socketcan {
namespace {
int neg(int r) noexcept { return r < 0 ? -errno : r; }
ssize_t negs(ssize_t r) noexcept { return r < 0 ? -static_cast<ssize_t>(errno) : r; }
}  // namespace

int PosixSocketOps::socket(int domain, int type, int protocol) noexcept { return neg(::socket(domain, type, protocol)); }
int PosixSocketOps::close(int fd) noexcept { return neg(::close(fd)); }
int PosixSocketOps::setsockopt(int fd, int level, int name, const void* value, socklen_t len) noexcept {
  return neg(::setsockopt(fd, level, name, value, len));
}
int PosixSocketOps::getsockopt(int fd, int level, int name, void* value, socklen_t* len) noexcept {
  return neg(::getsockopt(fd, level, name, value, len));
}
int PosixSocketOps::bind(int fd, const sockaddr* addr, socklen_t len) noexcept { return neg(::bind(fd, addr, len)); }
int PosixSocketOps::ioctl_ifreq(int fd, unsigned long request, ifreq* ifr) noexcept {
  return neg(::ioctl(fd, request, ifr));
}
int PosixSocketOps::ppoll(pollfd* fds, nfds_t nfds, const timespec* timeout) noexcept {
  return neg(::ppoll(fds, nfds, timeout, nullptr));
}
ssize_t PosixSocketOps::send(int fd, const void* buf, std::size_t len, int flags) noexcept {
  return negs(::send(fd, buf, len, flags));
}
ssize_t PosixSocketOps::recvmsg(int fd, msghdr* msg, int flags) noexcept { return negs(::recvmsg(fd, msg, flags)); }
int PosixSocketOps::sendmmsg(int fd, mmsghdr* msgs, unsigned int count, int flags) noexcept {
  return neg(::sendmmsg(fd, msgs, count, flags));
}
int PosixSocketOps::recvmmsg(int fd, mmsghdr* msgs, unsigned int count, int flags) noexcept {
  return neg(::recvmmsg(fd, msgs, count, flags, nullptr));
}
std::int64_t PosixSocketOps::monotonic_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

SocketOps& posix_socket_ops() noexcept {
  static PosixSocketOps ops;
  return ops;
}

}  // namespace aslpd::socketcan
