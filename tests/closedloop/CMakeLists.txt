add_executable(test_table1 test_table1.cpp)
target_link_libraries(test_table1 PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_table1 PROPERTIES LABELS closedloop DISCOVERY_TIMEOUT 60)

add_executable(test_cli test_cli.cpp)
target_link_libraries(test_cli PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_cli PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_cli aslpd)
gtest_discover_tests(test_cli PROPERTIES LABELS closedloop)

add_executable(test_fivebar_study test_fivebar_study.cpp)
target_link_libraries(test_fivebar_study PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
# The allocation count interposes malloc (tests/support): not in sanitizer builds (they own
# the allocator; the counter library does not exist there).
if(TARGET aslpd_test_alloc_counter)
  target_link_libraries(test_fivebar_study PRIVATE aslpd_test_alloc_counter)
  target_compile_definitions(test_fivebar_study PRIVATE ASLPD_COUNT_ALLOCATIONS=1)
endif()
gtest_discover_tests(test_fivebar_study PROPERTIES LABELS closedloop DISCOVERY_TIMEOUT 60)

add_executable(test_report test_report.cpp)
target_link_libraries(test_report PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_report PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_report aslpd)
gtest_discover_tests(test_report PROPERTIES LABELS closedloop DISCOVERY_TIMEOUT 60)

add_executable(test_robust_learning test_robust_learning.cpp)
target_link_libraries(test_robust_learning PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_robust_learning PROPERTIES LABELS closedloop)

# A real arm between iterations (issue 5): return move, its timeout, run-up + return loop.
add_executable(test_return_move test_return_move.cpp)
target_link_libraries(test_return_move PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_return_move PROPERTIES LABELS closedloop)

# The production loop's policies in the executive (issue 20): overruns and max_overruns (not
# committed), the stale-sample hold, Hal::hold() / next_cycle_ns(), no allocation.
add_executable(test_production_loop test_production_loop.cpp)
target_link_libraries(test_production_loop PRIVATE aslpd_firmware aslpd_hal_inprocess aslpd_sim
  GTest::gtest_main aslpd_warnings)
if(TARGET aslpd_test_alloc_counter)
  target_link_libraries(test_production_loop PRIVATE aslpd_test_alloc_counter)
  target_compile_definitions(test_production_loop PRIVATE ASLPD_COUNT_ALLOCATIONS=1)
endif()
gtest_discover_tests(test_production_loop PROPERTIES LABELS closedloop)
