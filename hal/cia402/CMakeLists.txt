# aslpd_hal_cia402: CANopen master subset + CiA 402 drives in CST as a hal::Hal backend.
# Depends on the HAL interface and the SocketCAN transport only.
add_library(aslpd_hal_cia402 STATIC src/canopen.cpp src/cia402_hal.cpp src/drive_checks.cpp
  src/pdo_plan.cpp src/pdo_setup.cpp src/can_bus.cpp
  src/fault_report.cpp src/drive_options.cpp src/run_watch.cpp src/brake_pdo.cpp)
target_include_directories(aslpd_hal_cia402 PUBLIC include)
target_link_libraries(aslpd_hal_cia402 PUBLIC aslpd_hal_iface aslpd_socketcan
  PRIVATE aslpd_warnings aslpd_realtime)
