// LD_PRELOAD interposer recording the file-system calls of a process, one
// line each, to the file named by $FSREC_LOG: open/openat (fd and path),
// write (fd), fsync/fdatasync (fd), rename/renameat, link, close. It writes its
// log with the real write() looked up through RTLD_NEXT, so recording does
// not record itself.
#include <dlfcn.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

namespace {

using write_fn = ssize_t (*)(int, const void*, size_t);
write_fn real_write() {
  static write_fn f = reinterpret_cast<write_fn>(dlsym(RTLD_NEXT, "write"));
  return f;
}

int log_fd() {
  static int fd = -2;
  if (fd == -2) {
    using open_fn = int (*)(const char*, int, ...);
    const char* p = getenv("FSREC_LOG");
    auto o = reinterpret_cast<open_fn>(dlsym(RTLD_NEXT, "open"));
    fd = p != nullptr ? o(p, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644) : -1;
  }
  return fd;
}

bool g_in_log = false;

void record(const char* fmt, ...) {
  if (g_in_log) return;
  g_in_log = true;
  const int fd = log_fd();
  if (fd >= 0) {
    char buf[1200];
    va_list ap;
    va_start(ap, fmt);
    const int n = vsnprintf(buf, sizeof buf - 1, fmt, ap);
    va_end(ap);
    if (n > 0) {
      buf[n] = '\n';
      real_write()(fd, buf, static_cast<size_t>(n) + 1);
    }
  }
  g_in_log = false;
}

template <class F>
F next(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

}  // namespace

extern "C" {

int open(const char* path, int flags, ...) {
  mode_t mode = 0;
  if ((flags & O_CREAT) != 0) {
    va_list ap;
    va_start(ap, flags);
    mode = static_cast<mode_t>(va_arg(ap, int));
    va_end(ap);
  }
  const int fd = next<int (*)(const char*, int, ...)>("open")(path, flags, mode);
  record("open %d %s", fd, path);
  return fd;
}
int open64(const char* path, int flags, ...) {
  mode_t mode = 0;
  if ((flags & O_CREAT) != 0) {
    va_list ap;
    va_start(ap, flags);
    mode = static_cast<mode_t>(va_arg(ap, int));
    va_end(ap);
  }
  const int fd = next<int (*)(const char*, int, ...)>("open64")(path, flags, mode);
  record("open %d %s", fd, path);
  return fd;
}
int openat(int dirfd, const char* path, int flags, ...) {
  mode_t mode = 0;
  if ((flags & O_CREAT) != 0) {
    va_list ap;
    va_start(ap, flags);
    mode = static_cast<mode_t>(va_arg(ap, int));
    va_end(ap);
  }
  const int fd = next<int (*)(int, const char*, int, ...)>("openat")(dirfd, path, flags, mode);
  record("open %d %s", fd, path);
  return fd;
}
ssize_t write(int fd, const void* buf, size_t n) {
  const ssize_t r = real_write()(fd, buf, n);
  record("write %d %zd", fd, r);
  return r;
}
int fsync(int fd) {
  const int r = next<int (*)(int)>("fsync")(fd);
  record("fsync %d", fd);
  return r;
}
int fdatasync(int fd) {
  const int r = next<int (*)(int)>("fdatasync")(fd);
  record("fsync %d", fd);
  return r;
}
int rename(const char* a, const char* b) {
  const int r = next<int (*)(const char*, const char*)>("rename")(a, b);
  record("rename %s %s", a, b);
  return r;
}
int renameat(int da, const char* a, int db, const char* b) {
  const int r = next<int (*)(int, const char*, int, const char*)>("renameat")(da, a, db, b);
  record("rename %s %s", a, b);
  return r;
}
int link(const char* a, const char* b) {
  const int r = next<int (*)(const char*, const char*)>("link")(a, b);
  record("link %s %s", a, b);
  return r;
}
int close(int fd) {
  record("close %d", fd);
  return next<int (*)(int)>("close")(fd);
}

}  // extern "C"
