# CiA 402: byte-level frame tests (frames written out by hand from CiA 301/402), the
# virtual drives' object dictionary and state machine, and the master against the virtual
# drives in memory (no kernel CAN); test_fault_seam: the fault-matrix rows vcan cannot produce
# (ENOBUFS, error-passive, bus-off) through the transport's SocketOps seam. Over a real vcan0:
# tests/hil/test_hil_cia402.cpp.
foreach(t test_canopen_frames test_virtual_drives test_cia402_master test_fault_seam
    test_cia402_preload test_cia402_brake test_cia402_interop)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_studies aslpd_hal_cia402 aslpd_virtual_drives
    GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()
