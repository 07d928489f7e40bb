# aslpd_bus_emulator: the classic CAN bus itself (issue 20, docs/bus_emulator.md): the exact
# stuffed bit length of each frame, arbitration by identifier between two sides, and the
# counters of what the bus did. Pure computation on hal::CanFrame with the time passed in:
# no socket, no clock, no thread (tools/aslpd/cmd_bus_emulator.cpp wires it to two
# interfaces). Knows nothing of firmware/ or of any HAL backend's insides.
add_library(aslpd_bus_emulator STATIC src/can_bit_model.cpp src/bus_model.cpp)
add_library(aslpd::bus_emulator ALIAS aslpd_bus_emulator)
target_include_directories(aslpd_bus_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(aslpd_bus_emulator PUBLIC cxx_std_20)
target_link_libraries(aslpd_bus_emulator PUBLIC aslpd_hal_iface PRIVATE aslpd_warnings aslpd_realtime)
