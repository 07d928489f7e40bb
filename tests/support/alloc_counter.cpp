// The interposers behind alloc_counter.hpp. They forward to glibc's own
// entry points (__libc_*), so counting never recurses into itself.
#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);

namespace aslpd::test_support {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

bool counter_sees_an_allocation() {
  g_allocations = 0;
  g_counting = true;
  int* volatile probe = new int(1);  // volatile: the new/delete pair may not be elided
  g_counting = false;
  delete probe;
  const bool seen = g_allocations.load() == 1;
  g_allocations = 0;
  return seen;
}
}  // namespace aslpd::test_support

namespace {
void note() {
  using aslpd::test_support::g_allocations;
  using aslpd::test_support::g_counting;
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
}
}  // namespace

extern "C" void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  note();
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
void* operator new(std::size_t n) {
  note();
  void* p = __libc_malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
// __libc_free, not std::free: GCC flags new paired with free() as mismatched.
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
