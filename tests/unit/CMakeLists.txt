set(unit_tests
  test_gain_schedule
  test_feedforward_store
  test_controller
  test_reference
  test_executive
  test_inprocess_hal
  test_serial_arm
  test_posix_clock
  test_q_filter
  test_gain_bound
  test_learning_supervisor
  test_measured_plant
  test_run_up_reference)
foreach(t ${unit_tests})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_firmware aslpd_hal_inprocess aslpd_hal_posix aslpd_sim
    GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()

# Interposes malloc: not for sanitizer builds (they own the allocator).
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_executable(test_no_allocation test_no_allocation.cpp)
  target_link_libraries(test_no_allocation PRIVATE aslpd_studies aslpd_test_alloc_counter GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(test_no_allocation PROPERTIES LABELS unit)
endif()
