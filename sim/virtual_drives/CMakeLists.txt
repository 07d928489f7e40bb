# Virtual CiA 402 drives (the `aslpd plant --protocol cia402` engine). Uses only the
# plain-data CAN frame type of the HAL interface (no socket code), and sim/ physics.
add_library(aslpd_virtual_drives STATIC src/virtual_drives.cpp src/object_dictionary.cpp
  src/sdo_server.cpp src/pdo_engine.cpp src/state_machine.cpp src/physics_coupling.cpp
  src/wall_clock.cpp src/fault_reaction.cpp)
target_include_directories(aslpd_virtual_drives PUBLIC include)
target_link_libraries(aslpd_virtual_drives PUBLIC aslpd_sim aslpd_hal_iface PRIVATE aslpd_warnings)
