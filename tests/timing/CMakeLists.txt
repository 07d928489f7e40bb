# Telemetry (histogram, SPSC ring, recorder), the real-time set-up's report
# logic, and the recording path's zero-allocation / zero-page-fault test.
# Correctness only: no timing assertions.
find_package(Threads REQUIRED)
foreach(t test_telemetry test_rt_setup)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_firmware aslpd_hal_posix GTest::gtest_main Threads::Threads
    aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()

# Interposes malloc: not for sanitizer builds (they own the allocator).
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_executable(test_recording_no_allocation test_recording_no_allocation.cpp)
  target_link_libraries(test_recording_no_allocation PRIVATE aslpd_test_alloc_counter aslpd_firmware aslpd_hal_posix
    GTest::gtest_main Threads::Threads aslpd_warnings)
  gtest_discover_tests(test_recording_no_allocation PROPERTIES LABELS unit)
endif()

# The timing tool's CAN-path figures (bus load, max rate, order statistics) and
# its JSON. Built with the benchmarks (the tool is a benchmark program).
if(TARGET aslpd_timing_core)
  add_executable(test_can_figures test_can_figures.cpp)
  target_link_libraries(test_can_figures PRIVATE aslpd_timing_core GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(test_can_figures PROPERTIES LABELS unit)
endif()
