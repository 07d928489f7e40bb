# Unit tests of the five-bar room (sim/fivebar): kinematics, closed-chain
# dynamics against an independent maximal-coordinate model, energy, path.
# test_fivebar_dynamics.cpp counts allocations with tests/support's counter (interposes
# malloc and the global operator new): not for sanitizer builds (they own the allocator).
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
add_executable(test_fivebar
  test_fivebar_kinematics.cpp
  test_fivebar_dynamics.cpp
  test_fivebar_path.cpp)
target_link_libraries(test_fivebar PRIVATE GTest::gtest_main aslpd_fivebar aslpd_test_alloc_counter
  aslpd_warnings)
gtest_discover_tests(test_fivebar PROPERTIES LABELS unit)
endif()
