cmake_minimum_required(VERSION 3.25)
project(aslpd VERSION 0.1.0 LANGUAGES CXX)

# ASL-PD joint controller: firmware (control core), hal (interface + backends),
# sim (plant physics), tools (CLI, benchmarks), tests.
# Dependency direction is enforced by target links:
#   firmware -> Eigen, aslpd_hal_iface
#   hal backends -> aslpd_hal_iface (+ sim for the in-process backend)
#   sim -> Eigen only
#   tools -> everything

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(ASLPD_BUILD_TESTS "Build the test suite" ON)
option(ASLPD_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)
# Rooms (folders) to leave out of this build tree, e.g. "config;profile" while
# they are being written. Empty for every normal build.
set(ASLPD_SKIP_ROOMS "" CACHE STRING "Rooms to leave out of the build")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

include(cmake/warnings.cmake)

add_subdirectory(hal)
add_subdirectory(firmware)
add_subdirectory(sim)
add_subdirectory(hal/inprocess)
add_subdirectory(hal/posix)
# Rooms added by later work register themselves here when present.
foreach(room sim/fivebar sim/protocol sim/plant_server sim/virtual_drives sim/bus_emulator hal/socketcan hal/sim hal/cia402)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt AND NOT room IN_LIST ASLPD_SKIP_ROOMS)
    add_subdirectory(${room})
  endif()
endforeach()
add_subdirectory(tools)

include(cmake/install.cmake)

if(ASLPD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
