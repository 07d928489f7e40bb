# Learned profiles on disk: file format, atomic save, load with refusals, and
# the non-real-time writer thread the loop hands profiles to.
find_package(Threads REQUIRED)
add_library(aslpd_profile STATIC
  src/profile_file.cpp
  src/profile_load.cpp
  src/profile_writer.cpp)
target_include_directories(aslpd_profile PUBLIC include)
target_link_libraries(aslpd_profile PUBLIC aslpd_hal_iface Threads::Threads PRIVATE aslpd_warnings)
# `aslpd run` paces ticks with hal/posix's PosixClock (task.pacing: paced). The
# aslpd program links this library, not hal/posix, so pass it on to that one
# consumer only (the profile tests need no clock).
target_link_libraries(aslpd_profile INTERFACE
  $<$<STREQUAL:$<TARGET_PROPERTY:NAME>,aslpd>:aslpd_hal_posix>)
# GCC 12 reports false -Wrestrict errors inside std::string at -O2/-O3
# (GCC PR 105651, fixed in 13); our code has no restrict-qualified pointers.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(aslpd_profile PRIVATE -Wno-restrict)
endif()
