add_library(aslpd_hal_posix STATIC posix_clock.cpp rt_setup.cpp)
target_include_directories(aslpd_hal_posix PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(aslpd_hal_posix PUBLIC aslpd_hal_iface PRIVATE aslpd_warnings aslpd_realtime)
