# `cmake --install`: the aslpd program, and the control core with the HAL
# interface and the POSIX clock as an exported CMake package, so another
# project can `find_package(aslpd)` and link aslpd::aslpd_firmware.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(TARGETS aslpd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# aslpd_warnings / aslpd_realtime are exported because the static libraries
# name them (as link-only dependencies); they carry no flags to consumers.
install(TARGETS aslpd_firmware aslpd_hal_iface aslpd_hal_posix aslpd_warnings aslpd_realtime
  EXPORT aslpdTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY firmware/include/ hal/include/ hal/posix/include/
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT aslpdTargets NAMESPACE aslpd:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aslpd)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/aslpdConfig.cmake.in [=[
@PACKAGE_INIT@
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.4 NO_MODULE)
include("${CMAKE_CURRENT_LIST_DIR}/aslpdTargets.cmake")
check_required_components(aslpd)
]=])
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/aslpdConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/aslpdConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aslpd)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/aslpdConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/aslpdConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/aslpdConfigVersion.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/aslpd)
