# The HAL interface: header-only, OS-free; firmware/ and every backend use it.
add_library(aslpd_hal_iface INTERFACE)
target_include_directories(aslpd_hal_iface INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(aslpd_hal_iface INTERFACE Eigen3::Eigen)
