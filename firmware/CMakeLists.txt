# The control core. Portable: Eigen and the HAL interface only; no OS headers,
# no exceptions, no RTTI, no heap after configure (EIGEN_NO_MALLOC makes any
# Eigen heap allocation assert in debug builds).
add_library(aslpd_firmware STATIC
  src/gain_schedule.cpp
  src/feedforward_store.cpp
  src/reference.cpp
  src/run_up_reference.cpp
  src/return_move.cpp
  src/metrics.cpp
  src/limits.cpp
  src/controller.cpp
  src/executive.cpp
  src/gain_bound.cpp
  src/q_filter.cpp
  src/learning_supervisor.cpp
  src/telemetry.cpp)
target_include_directories(aslpd_firmware PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(aslpd_firmware PUBLIC aslpd_hal_iface PRIVATE aslpd_warnings aslpd_realtime)
target_compile_definitions(aslpd_firmware PRIVATE EIGEN_NO_MALLOC)
