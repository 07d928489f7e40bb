# aslpd_timing: compute benchmarks, wake latency of the paced loop next to
# cyclictest, the CAN path next to its raw-socket floor, machine description
# (docs/timing.md). A benchmark program, so it builds with the other benchmarks.
if(ASLPD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  find_package(Threads REQUIRED)
  # The figures and their output (table, JSON), and the CAN path's computed
  # figures: a library so tests/timing can check them.
  add_library(aslpd_timing_core STATIC report.cpp can_report.cpp can_figures.cpp)
  target_include_directories(aslpd_timing_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(aslpd_timing_core PUBLIC aslpd_studies aslpd_hal_posix PRIVATE aslpd_warnings)
  add_executable(aslpd_timing
    main.cpp
    can_path.cpp
    sync_wire.cpp
    compute_bench.cpp
    cyclictest_runner.cpp
    machine.cpp
    wake_loop.cpp)
  target_link_libraries(aslpd_timing PRIVATE aslpd_timing_core aslpd_bench_common benchmark::benchmark
    CLI11::CLI11 Threads::Threads aslpd_warnings)
  target_compile_definitions(aslpd_timing PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
  add_dependencies(aslpd_timing aslpd)
endif()
