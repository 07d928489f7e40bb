# Configuration loading and validation (unit), and the example configuration
# against `aslpd reproduce serial` (closedloop: runs the CLI).
# test_trajectory interposes malloc: not for sanitizer builds (they own the allocator).
set(config_unit_tests test_config_validation)
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  list(APPEND config_unit_tests test_trajectory)
endif()
foreach(t ${config_unit_tests})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_config GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()

add_executable(test_example_config test_example_config.cpp)
target_link_libraries(test_example_config PRIVATE aslpd_profile GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_example_config PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_example_config aslpd)
gtest_discover_tests(test_example_config PROPERTIES LABELS unit)
# `run` for scripts (--json) and the robust-learning keys against `reproduce serial --robust`.
add_executable(test_run_cli test_run_cli.cpp)
target_link_libraries(test_run_cli PRIVATE GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_run_cli PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_run_cli aslpd)
gtest_discover_tests(test_run_cli PROPERTIES LABELS unit)

# The safety policies' keys (issue 14) -> the CiA 402 master's configuration.
add_executable(test_config_safety test_config_safety.cpp)
target_link_libraries(test_config_safety PRIVATE aslpd_config aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_config_safety PROPERTIES LABELS unit)
# The configuration file -> the CiA 402 master's configuration, in memory.
add_executable(test_config_backend test_config_backend.cpp)
target_link_libraries(test_config_backend PRIVATE aslpd_config aslpd_studies GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_config_backend PRIVATE ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_config_backend PROPERTIES LABELS unit)

# The hardware policies of `run` (issue 14): resume below the cap, the safe stop's result.
add_executable(test_safety_policy test_safety_policy.cpp)
target_link_libraries(test_safety_policy PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_safety_policy PROPERTIES LABELS unit)

# GCC 12 false -Wrestrict inside std::string (PR 105651), as in tools/config.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  foreach(t ${config_unit_tests} test_example_config test_run_cli test_config_backend
      test_safety_policy test_config_safety)
    target_compile_options(${t} PRIVATE -Wno-restrict)
  endforeach()
endif()

# The configuration against each joint's EDS (joints[i].eds), in memory and through the CLI.
add_executable(test_config_eds test_config_eds.cpp)
target_link_libraries(test_config_eds PRIVATE aslpd_config GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_config_eds PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_config_eds aslpd)
gtest_discover_tests(test_config_eds PROPERTIES LABELS unit)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(test_config_eds PRIVATE -Wno-restrict)
endif()

# The production loop's keys (issue 20) and tools/aslpd/production_loop.hpp: the real-drive
# rule on a fake sysfs, the defaults, the real-time set-up's lines and strict refusal.
if(TARGET aslpd_production_loop)
  add_executable(test_config_production test_config_production.cpp)
  target_link_libraries(test_config_production PRIVATE aslpd_production_loop GTest::gtest_main
    aslpd_warnings)
  gtest_discover_tests(test_config_production PROPERTIES LABELS unit)
endif()
# `run` with the production loop's keys: realtime lines, timing columns, JSON fields.
add_executable(test_run_production test_run_production.cpp)
target_link_libraries(test_run_production PRIVATE GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_run_production PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_run_production aslpd)
gtest_discover_tests(test_run_production PROPERTIES LABELS unit)
