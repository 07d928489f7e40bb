# The sim protocol, the virtual plant's engine and the sim backend, without a
# kernel CAN stack (the frames go through memory). Over a real vcan: tests/hil.
foreach(t test_sim_protocol test_sim_can_hal)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_studies aslpd_plant_server aslpd_hal_sim
    GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()
