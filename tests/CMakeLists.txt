find_package(GTest REQUIRED)
include(GoogleTest)

# Test support: the heap-allocation counter of the zero-allocation tests
# (interposes malloc/new: not in sanitizer builds, which own the allocator).
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_library(aslpd_test_alloc_counter OBJECT support/alloc_counter.cpp)
  target_include_directories(aslpd_test_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_link_libraries(aslpd_test_alloc_counter PRIVATE aslpd_warnings)
endif()

# Unit tests of each room and closed-loop tests (label: unit / closedloop).
add_subdirectory(unit)
add_subdirectory(closedloop)
# Rooms added by later work (five-bar, SocketCAN, HIL over vcan).
foreach(room fivebar socketcan simcan bus_emulator cia402 canlog hil install config eds profile timing fuzz lint)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt AND NOT room IN_LIST ASLPD_SKIP_ROOMS)
    add_subdirectory(${room})
  endif()
endforeach()
