# CiA 402: byte-level frame tests (frames written out by hand from CiA 301/402), the
# virtual drives' object dictionary and state machine (and their personalities), and the
# master against the virtual drives in memory (no kernel CAN); test_fault_seam: the fault-matrix rows vcan cannot produce
# (ENOBUFS, error-passive, bus-off) through the transport's SocketOps seam. Over a real vcan0:
# tests/hil/test_hil_cia402.cpp.
foreach(t test_canopen_frames test_virtual_drives test_virtual_drive_personalities test_virtual_drive_behaviours
    test_virtual_drive_twelve_nodes test_virtual_drives_wall_clock
    test_cia402_master
    test_fault_seam test_cia402_preload test_cia402_brake test_cia402_interop test_cia402_safety
    test_cia402_cycle test_cia402_holder test_cia402_rx_batch)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_studies aslpd_hal_cia402 aslpd_virtual_drives
    GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()

# Issue 20's HIL scenario 5 in memory: the master over an emulated classic CAN bus
# (sim::BusModel: exact frame times, arbitration, queueing), tests/cia402/emulated_bus.hpp.
if(TARGET aslpd_bus_emulator)  # the room may be left out (ASLPD_SKIP_ROOMS)
  add_executable(test_cia402_bus_emulated test_cia402_bus_emulated.cpp)
  target_link_libraries(test_cia402_bus_emulated PRIVATE aslpd_studies aslpd_hal_cia402
    aslpd_virtual_drives aslpd_bus_emulator GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(test_cia402_bus_emulated PROPERTIES LABELS unit)
endif()

# The personality matrix: the real-arm example against each virtual-drive personality.
add_executable(test_personality_matrix test_personality_matrix.cpp)
target_link_libraries(test_personality_matrix PRIVATE aslpd_config aslpd_studies aslpd_hal_cia402
  aslpd_virtual_drives GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_personality_matrix PRIVATE ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_personality_matrix PROPERTIES LABELS unit)
# GCC 12 false -Wrestrict inside std::string (PR 105651), as in tools/config.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(test_personality_matrix PRIVATE -Wno-restrict)
endif()
