# Fuzzing of every decoder of outside input that exists today (docs/reliability.md).
#  - fuzz_<target>: libFuzzer targets, only when the compiler is clang
#    (-fsanitize=fuzzer,address,undefined; runtimes from libclang-rt-14-dev).
#    tools/fuzz.sh builds them in build/fuzz and runs each for a bounded time.
#  - fuzz_replay_<target>: the same target code as a plain gtest (label unit)
#    in every build, replaying corpus/<target>/ (the seeds) and
#    regressions/<target>/ (inputs that once crashed it).
#  - aslpd_fuzz_seeds: regenerates corpus/ from real frames and files (not built by default);
#    the CANopen targets' seeds come from the HIL candump artefact (docs/decode.md).
set(ASLPD_FUZZ_TARGETS plant_server sim_can_hal socketcan_error config trajectory profile
  cia402_master virtual_drives canlog)
set(fuzz_libs_plant_server aslpd_plant_server aslpd_sim_protocol)
set(fuzz_libs_sim_can_hal aslpd_hal_sim aslpd_plant_server aslpd_sim_protocol)
set(fuzz_libs_socketcan_error aslpd_socketcan aslpd_sim_protocol)
set(fuzz_libs_config aslpd_config aslpd_sim_protocol)
set(fuzz_libs_trajectory aslpd_config aslpd_sim_protocol)
set(fuzz_libs_profile aslpd_profile aslpd_sim_protocol)
set(fuzz_libs_cia402_master aslpd_hal_cia402 aslpd_virtual_drives aslpd_sim_protocol)
set(fuzz_libs_virtual_drives aslpd_virtual_drives aslpd_sim_protocol)
set(fuzz_libs_canlog aslpd_canlog_decode aslpd_sim_protocol)

foreach(t ${ASLPD_FUZZ_TARGETS})
  add_executable(fuzz_replay_${t} fuzz_${t}.cpp fuzz_replay_main.cpp)
  target_link_libraries(fuzz_replay_${t} PRIVATE ${fuzz_libs_${t}} GTest::gtest_main aslpd_warnings)
  target_compile_definitions(fuzz_replay_${t} PRIVATE ASLPD_FUZZ_TARGET="${t}"
    ASLPD_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_test(NAME fuzz.replay.${t} COMMAND fuzz_replay_${t})
  set_tests_properties(fuzz.replay.${t} PROPERTIES LABELS unit TIMEOUT 120)
endforeach()
# GCC 12 false -Wrestrict inside std::string (PR 105651), as in tools/config.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  foreach(t config trajectory profile canlog)
    target_compile_options(fuzz_replay_${t} PRIVATE -Wno-restrict)
  endforeach()
endif()

add_executable(aslpd_fuzz_seeds EXCLUDE_FROM_ALL make_seeds.cpp)
target_link_libraries(aslpd_fuzz_seeds PRIVATE aslpd_plant_server aslpd_sim_protocol aslpd_socketcan
  aslpd_profile aslpd_canlog aslpd_warnings)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(aslpd_fuzz_seeds PRIVATE -Wno-restrict)
endif()

if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  # The libraries under test get coverage instrumentation when the whole tree is
  # configured with -fsanitize=fuzzer-no-link,address,undefined (tools/fuzz.sh does);
  # the targets add libFuzzer's main.
  add_custom_target(aslpd_fuzz_all)
  foreach(t ${ASLPD_FUZZ_TARGETS})
    add_executable(fuzz_${t} EXCLUDE_FROM_ALL fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE ${fuzz_libs_${t}} aslpd_warnings)
    # vptr: the real-time rooms have no RTTI (-fno-rtti), which that check needs.
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined
      -fno-sanitize=vptr -fno-sanitize-recover=all)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    add_dependencies(aslpd_fuzz_all fuzz_${t})
  endforeach()
endif()
