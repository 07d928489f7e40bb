# Benchmarks (not tests) and the pieces aslpd_timing shares with them:
# step_rig.hpp (the controller-step set-up) and vcan_floor (the raw-socket
# floors of the CAN path).
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
add_library(aslpd_bench_common STATIC vcan_floor.cpp)
target_include_directories(aslpd_bench_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(aslpd_bench_common PUBLIC aslpd_firmware aslpd_hal_sim aslpd_hal_cia402
  aslpd_sim_protocol Threads::Threads PRIVATE aslpd_warnings)

add_executable(aslpd_bench bench_controller.cpp)
target_link_libraries(aslpd_bench PRIVATE aslpd_studies aslpd_bench_common benchmark::benchmark aslpd_warnings)
# Lockstep over vcan next to the raw socket floor (run it under tools/vm/with-vcan.sh).
add_executable(aslpd_vcan_bench vcan_bench.cpp)
target_link_libraries(aslpd_vcan_bench PRIVATE aslpd_studies aslpd_bench_common CLI11::CLI11 aslpd_warnings)
target_compile_definitions(aslpd_vcan_bench PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(aslpd_vcan_bench aslpd)
# Where they were before this folder had its own CMakeLists (README commands).
set_target_properties(aslpd_bench aslpd_vcan_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/..)
