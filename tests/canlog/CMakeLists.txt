# The candump-log reader and the CANopen decoder (tools/canlog), by hand-written candump
# lines and hand-written expected text; `aslpd decode` end to end (exit codes, --nodes, --json).
foreach(t test_candump_reader test_canopen_decode)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_canlog_decode GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()
add_executable(test_decode_cli test_decode_cli.cpp)
target_link_libraries(test_decode_cli PRIVATE GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_decode_cli PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_decode_cli aslpd)
gtest_discover_tests(test_decode_cli PROPERTIES LABELS unit)
