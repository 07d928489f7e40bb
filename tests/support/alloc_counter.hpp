// Heap-allocation counter for the zero-allocation tests: alloc_counter.cpp
// interposes malloc, calloc, realloc and the global operator new/delete for
// the whole test binary; each call is counted while g_counting is set.
// Link the `aslpd_test_alloc_counter` object library (tests/CMakeLists.txt),
// never in a sanitizer build: the sanitizers own the allocator there.
// Every such test first shows the counter sees a known allocation, or the
// zero it asserts later would prove nothing.
#pragma once

#include <atomic>

namespace aslpd::test_support {

extern std::atomic<bool> g_counting;
extern std::atomic<long> g_allocations;

// Counts one known allocation: true when the counter saw exactly it (then g_allocations is 0
// again and counting off). The check every zero-allocation test makes first.
bool counter_sees_an_allocation();

}  // namespace aslpd::test_support
