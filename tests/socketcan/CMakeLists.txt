# Unit tests of the SocketCAN transport through the SocketOps test double (label: unit).
# They need no kernel CAN support.
add_executable(aslpd_socketcan_tests socket_test.cpp batch_test.cpp sync_latency_test.cpp sync_wire_tap_test.cpp alloc_counter.cpp)
target_link_libraries(aslpd_socketcan_tests PRIVATE aslpd_socketcan aslpd_warnings GTest::gtest_main)
# The test double builds control messages with the libc CMSG_* macros (C casts inside).
target_compile_options(aslpd_socketcan_tests PRIVATE -Wno-old-style-cast -Wno-sign-conversion -Wno-cast-align -Wno-mismatched-new-delete)
gtest_discover_tests(aslpd_socketcan_tests PROPERTIES LABELS unit)
