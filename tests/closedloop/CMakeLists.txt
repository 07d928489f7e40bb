add_executable(test_table1 test_table1.cpp)
target_link_libraries(test_table1 PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_table1 PROPERTIES LABELS closedloop DISCOVERY_TIMEOUT 60)

add_executable(test_cli test_cli.cpp)
target_link_libraries(test_cli PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_cli PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_cli aslpd)
gtest_discover_tests(test_cli PROPERTIES LABELS closedloop)

add_executable(test_robust_learning test_robust_learning.cpp)
target_link_libraries(test_robust_learning PRIVATE aslpd_studies GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_robust_learning PROPERTIES LABELS closedloop)
