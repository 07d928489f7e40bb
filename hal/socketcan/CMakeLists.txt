# aslpd_socketcan: raw SocketCAN transport (PF_CAN / CAN_RAW) and SocketCanBus, the
# hal::CanBus seam over it. Depends on the HAL interface only (the frame type and the
# seam), nothing of firmware/ or the other backends; all syscalls go through the
# SocketOps seam.
add_library(aslpd_socketcan STATIC
  src/error_frame.cpp
  src/socket.cpp
  src/socket_can_bus.cpp
  src/socket_ops.cpp
  src/socket_rx.cpp
  src/socket_batch.cpp
  src/sync_latency.cpp
  src/sync_wire_tap.cpp)
add_library(aslpd::socketcan ALIAS aslpd_socketcan)
target_include_directories(aslpd_socketcan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(aslpd_socketcan PUBLIC cxx_std_20)
find_package(Threads REQUIRED)  # SyncWireTap's reader thread
target_link_libraries(aslpd_socketcan PUBLIC aslpd_hal_iface Threads::Threads PRIVATE aslpd_warnings aslpd_realtime)
