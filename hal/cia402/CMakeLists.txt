# aslpd_hal_cia402: CANopen master subset + CiA 402 drives in CST as a hal::Hal backend.
# The master runs over the HAL interface's CAN seam (hal::CanBus); aslpd_socketcan is
# linked for socket_options() (the master's SocketCAN settings) only.
# The master: cia402_hal.cpp is the coordinator; link, nmt_supervisor, sdo_client,
# drive_power and safe_stop are its rooms (include/aslpd/cia402/master/).
add_library(aslpd_hal_cia402 STATIC src/canopen.cpp src/cia402_hal.cpp src/fault_text.cpp
  src/link.cpp src/nmt_supervisor.cpp src/sdo_client.cpp src/drive_power.cpp src/safe_stop.cpp
  src/drive_checks.cpp src/drive_setup.cpp src/pdo_plan.cpp src/pdo_setup.cpp src/socket_options.cpp
  src/fault_report.cpp src/drive_options.cpp src/run_watch.cpp src/brake_pdo.cpp
  src/cycle.cpp src/holder.cpp)
target_include_directories(aslpd_hal_cia402 PUBLIC include)
find_package(Threads REQUIRED)  # the holder thread (master/holder.hpp)
target_link_libraries(aslpd_hal_cia402 PUBLIC aslpd_hal_iface aslpd_socketcan Threads::Threads
  PRIVATE aslpd_warnings aslpd_realtime)
