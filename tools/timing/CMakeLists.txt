# aslpd_timing: compute benchmarks, wake latency of the paced loop next to
# cyclictest, machine description (docs/timing.md). A benchmark program, so
# it builds with the other benchmarks.
if(ASLPD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  find_package(Threads REQUIRED)
  add_executable(aslpd_timing
    main.cpp
    compute_bench.cpp
    cyclictest_runner.cpp
    machine.cpp
    report.cpp
    wake_loop.cpp)
  target_link_libraries(aslpd_timing PRIVATE aslpd_studies aslpd_hal_posix benchmark::benchmark
    CLI11::CLI11 Threads::Threads aslpd_warnings)
endif()
