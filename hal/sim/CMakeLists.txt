# The sim backend: the HAL over the sim protocol to a virtual plant on CAN.
add_library(aslpd_hal_sim STATIC src/sim_can_hal.cpp src/sim_socket.cpp)
target_include_directories(aslpd_hal_sim PUBLIC include)
target_link_libraries(aslpd_hal_sim PUBLIC aslpd_hal_iface aslpd_sim_protocol aslpd_socketcan
  PRIVATE aslpd_warnings aslpd_realtime)
