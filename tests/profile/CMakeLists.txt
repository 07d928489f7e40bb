# Learned profiles: file format and load refusals (unit), the kill-during-save
# test, and the system-call order recorded by an LD_PRELOAD interposer.
# test_profile interposes malloc: not for sanitizer builds (they own the allocator).
set(profile_unit_tests test_profile_kill)
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  list(APPEND profile_unit_tests test_profile)
endif()
foreach(t ${profile_unit_tests})
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE aslpd_profile GTest::gtest_main aslpd_warnings)
  gtest_discover_tests(${t} PROPERTIES LABELS unit)
endforeach()

# Interposers and sanitizers both want to own libc: not for sanitizer builds.
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_library(aslpd_fsrec MODULE fsrec.cpp)
  target_link_libraries(aslpd_fsrec PRIVATE ${CMAKE_DL_LIBS} aslpd_warnings)
  add_executable(aslpd_save_once save_once.cpp)
  target_link_libraries(aslpd_save_once PRIVATE aslpd_profile aslpd_warnings)
  add_executable(test_profile_syscalls test_profile_syscalls.cpp)
  target_link_libraries(test_profile_syscalls PRIVATE GTest::gtest_main aslpd_warnings)
  target_compile_definitions(test_profile_syscalls PRIVATE
    FSREC_SO="$<TARGET_FILE:aslpd_fsrec>" SAVE_ONCE="$<TARGET_FILE:aslpd_save_once>")
  add_dependencies(test_profile_syscalls aslpd_fsrec aslpd_save_once)
  gtest_discover_tests(test_profile_syscalls PROPERTIES LABELS unit)
endif()

# GCC 12 false -Wrestrict inside std::string (PR 105651), as in tools/profile.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  foreach(t test_profile test_profile_kill test_profile_syscalls aslpd_save_once)
    if(TARGET ${t})
      target_compile_options(${t} PRIVATE -Wno-restrict)
    endif()
  endforeach()
endif()
