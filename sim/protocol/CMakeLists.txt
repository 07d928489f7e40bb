# The sim protocol: the bus contract between hal/sim and the virtual plant.
add_library(aslpd_sim_protocol STATIC src/sim_protocol.cpp)
target_include_directories(aslpd_sim_protocol PUBLIC include)
target_link_libraries(aslpd_sim_protocol PUBLIC aslpd_hal_iface PRIVATE aslpd_warnings aslpd_realtime)
