find_package(CLI11 REQUIRED)

# The paper's studies, shared by the CLI, the tests and the benchmarks.
add_library(aslpd_studies STATIC aslpd/serial_study.cpp)
target_include_directories(aslpd_studies PUBLIC aslpd)
target_link_libraries(aslpd_studies PUBLIC aslpd_firmware aslpd_hal_inprocess aslpd_sim
  PRIVATE aslpd_warnings)

add_executable(aslpd aslpd/main.cpp aslpd/cmd_reproduce.cpp)
target_link_libraries(aslpd PRIVATE aslpd_studies CLI11::CLI11 aslpd_warnings)

if(ASLPD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(aslpd_bench bench/bench_controller.cpp)
  target_link_libraries(aslpd_bench PRIVATE aslpd_studies benchmark::benchmark aslpd_warnings)
endif()
