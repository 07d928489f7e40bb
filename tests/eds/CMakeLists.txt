# EDS import: the parser on snippets, and the personality EDS files against the virtual
# drives they describe (two artefacts written separately, checked against each other).
add_executable(test_eds_parse test_eds_parse.cpp)
target_link_libraries(test_eds_parse PRIVATE aslpd_eds GTest::gtest_main aslpd_warnings)
gtest_discover_tests(test_eds_parse PROPERTIES LABELS unit)

add_executable(test_eds_personalities test_eds_personalities.cpp)
target_link_libraries(test_eds_personalities PRIVATE aslpd_eds aslpd_virtual_drives
  GTest::gtest_main aslpd_warnings)
target_compile_definitions(test_eds_personalities PRIVATE ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_eds_personalities PROPERTIES LABELS unit)

if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  foreach(t test_eds_parse test_eds_personalities)
    target_compile_options(${t} PRIVATE -Wno-restrict)
  endforeach()
endif()
