find_package(CLI11 REQUIRED)

# Developer aid while a command is half-written: a regex of sources to leave
# out (e.g. "cmd_validate|cmd_run"). Empty for every normal build.
set(ASLPD_SKIP_SOURCES "" CACHE STRING "Regex of tools/aslpd sources to leave out")

# The paper's studies (aslpd/*_study.cpp), shared by the CLI, tests and benchmarks.
file(GLOB aslpd_study_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/aslpd/*_study.cpp)
if(ASLPD_SKIP_SOURCES)
  list(FILTER aslpd_study_sources EXCLUDE REGEX "${ASLPD_SKIP_SOURCES}")
endif()
add_library(aslpd_studies STATIC ${aslpd_study_sources})
target_include_directories(aslpd_studies PUBLIC aslpd)
target_link_libraries(aslpd_studies PUBLIC aslpd_firmware aslpd_hal_inprocess aslpd_hal_sim
  aslpd_hal_cia402 aslpd_virtual_drives
  aslpd_plant_server aslpd_sim PRIVATE aslpd_warnings)
if(TARGET aslpd_fivebar)
  target_link_libraries(aslpd_studies PUBLIC aslpd_fivebar)
endif()

# Rooms of later work (configuration, learned profiles, ...) register here.
foreach(room eds config profile canlog)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt AND NOT room IN_LIST ASLPD_SKIP_ROOMS)
    add_subdirectory(${room})
  endif()
endforeach()

# The production loop's set-up (real drives, real-time steps, loop policies), for `run` and
# `reproduce` and their tests.
if(TARGET aslpd_config)
  add_library(aslpd_production_loop STATIC aslpd/production_loop.cpp)
  target_include_directories(aslpd_production_loop PUBLIC aslpd)
  target_link_libraries(aslpd_production_loop PUBLIC aslpd_config aslpd_firmware aslpd_hal_posix
    PRIVATE aslpd_warnings)
endif()

# One program; every subcommand lives in its own aslpd/cmd_*.cpp.
file(GLOB aslpd_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/aslpd/cmd_*.cpp)
if(ASLPD_SKIP_SOURCES)
  list(FILTER aslpd_cmd_sources EXCLUDE REGEX "${ASLPD_SKIP_SOURCES}")
endif()
add_executable(aslpd aslpd/main.cpp ${aslpd_cmd_sources})
target_link_libraries(aslpd PRIVATE aslpd_studies CLI11::CLI11 aslpd_warnings)
target_compile_definitions(aslpd PRIVATE ASLPD_VERSION="${PROJECT_VERSION}")
# Libraries of the optional rooms, when present.
foreach(lib aslpd_config aslpd_profile aslpd_fivebar aslpd_canlog_decode aslpd_bus_emulator)
  if(TARGET ${lib})
    target_link_libraries(aslpd PRIVATE ${lib})
  endif()
endforeach()
if(TARGET aslpd_production_loop)
  target_link_libraries(aslpd PRIVATE aslpd_production_loop)
endif()

if(ASLPD_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/timing/CMakeLists.txt)
  add_subdirectory(timing)
endif()
