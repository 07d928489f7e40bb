# Configuration file (YAML) loading and validation, and the trajectory-file
# reference. Load-time code: exceptions from yaml-cpp are caught and turned
# into located diagnostics here; nothing of this runs on the tick path except
# SampledReference::sample(), which neither allocates nor throws.
find_package(yaml-cpp REQUIRED)

add_library(aslpd_config STATIC
  src/yaml_reader.cpp
  src/config_load.cpp
  src/config_check.cpp
  src/trajectory.cpp
  src/config_hash.cpp
  src/config_eds.cpp)
target_include_directories(aslpd_config PUBLIC include)
# aslpd_sim: the paper arm's nominal inertia for the real-arm gain bound (config_check.cpp);
# aslpd_eds: the joints' EDS files, checked against the configuration.
target_link_libraries(aslpd_config PUBLIC aslpd_firmware PRIVATE aslpd_sim yaml-cpp aslpd_eds
  aslpd_warnings)
# yaml-cpp's headers are not warning-clean under our flags: include them as system headers.
get_target_property(_yaml_inc yaml-cpp INTERFACE_INCLUDE_DIRECTORIES)
if(_yaml_inc)
  target_include_directories(aslpd_config SYSTEM PRIVATE ${_yaml_inc})
endif()
# GCC 12 reports false -Wrestrict errors inside std::string at -O2/-O3
# (GCC PR 105651, fixed in 13); our code has no restrict-qualified pointers.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(aslpd_config PRIVATE -Wno-restrict)
endif()
