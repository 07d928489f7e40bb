find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests of each room and closed-loop tests (label: unit / closedloop).
add_subdirectory(unit)
add_subdirectory(closedloop)
# Rooms added by later work (five-bar, SocketCAN, HIL over vcan).
foreach(room fivebar socketcan simcan cia402 canlog hil install config profile timing fuzz lint)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt AND NOT room IN_LIST ASLPD_SKIP_ROOMS)
    add_subdirectory(${room})
  endif()
endforeach()
