# The bus emulator's room (sim/bus_emulator): the bit model against hand-derived frames and
# published bounds, and the bus (arbitration, queueing, counters) with an injected clock.
if(NOT TARGET aslpd_bus_emulator)  # the room left out (ASLPD_SKIP_ROOMS)
  return()
endif()
foreach(t test_can_bit_model test_bus_model)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_bus_emulator GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()
if(TARGET aslpd_test_alloc_counter)
  target_link_libraries(test_bus_model PRIVATE aslpd_test_alloc_counter)
  target_compile_definitions(test_bus_model PRIVATE ASLPD_COUNT_ALLOCATIONS=1)
endif()
