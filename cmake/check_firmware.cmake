# Build-time check of firmware/ (the control core): no OS or allocation headers,
# no banned identifiers. Run as
#   cmake -DFIRMWARE_DIR=<dir> -P cmake/check_firmware.cmake
# (the ctest test firmware.banned_identifiers, tests/lint/CMakeLists.txt).
# Comments, string and character literals are stripped first, so prose that
# mentions `new` or `std::vector` does not trigger it. Fails listing every
# file:line:what; prints what it checked when clean.
#
# System headers: only the allowlist below (freestanding-ish numerics and
# fixed-size types) and Eigen; project headers must be "aslpd/...".
# Identifiers: heap (new/delete expressions, malloc family, containers that
# allocate, smart pointers), exceptions (throw/try/catch), RTTI
# (dynamic_cast/typeid), OS and threads (std::thread/mutex/..., POSIX calls;
# read/write/open/close are left to the header allowlist: they are also member
# names here), stdio/iostreams. `= delete` (deleted functions) is allowed.
cmake_minimum_required(VERSION 3.25)

if(NOT FIRMWARE_DIR)
  message(FATAL_ERROR "check_firmware: pass -DFIRMWARE_DIR=<dir>")
endif()

set(allowed_system_headers
  array atomic algorithm bit cmath cfloat climits concepts cstddef cstdint cstring
  initializer_list limits numbers numeric span type_traits utility)

set(banned_words
  new delete malloc calloc realloc free aligned_alloc alloca posix_memalign
  throw try catch dynamic_cast typeid
  printf fprintf puts fopen fclose
  sleep usleep nanosleep clock_gettime clock_nanosleep gettimeofday
  pthread_create pthread_mutex_lock)
set(banned_std
  vector string basic_string string_view map multimap unordered_map set multiset unordered_set
  list forward_list deque queue priority_queue stack function any
  unique_ptr shared_ptr weak_ptr make_unique make_shared allocator
  thread jthread mutex recursive_mutex shared_mutex timed_mutex lock_guard unique_lock
  scoped_lock condition_variable future promise async
  cout cerr clog cin ostream istream iostream fstream ifstream ofstream stringstream
  ostringstream istringstream regex exception runtime_error logic_error bad_alloc
  filesystem)

# Replaces comments with blanks (newlines kept, so line numbers stay) and
# string/character literals with empty ones. A ' after a digit is a digit
# separator (1'000'000), not a character literal.
function(strip_cpp text out_var)
  set(rest "${text}")
  set(res "")
  while(NOT rest STREQUAL "")
    string(REGEX MATCH "^[^/\"']+" plain "${rest}")
    if(NOT plain STREQUAL "")
      string(LENGTH "${plain}" n)
      string(APPEND res "${plain}")
      string(SUBSTRING "${rest}" ${n} -1 rest)
      continue()
    endif()
    string(SUBSTRING "${rest}" 0 2 two)
    string(SUBSTRING "${rest}" 0 1 one)
    if(two STREQUAL "//")
      string(FIND "${rest}" "\n" e)
      if(e EQUAL -1)
        set(rest "")
      else()
        string(SUBSTRING "${rest}" ${e} -1 rest)
      endif()
    elseif(two STREQUAL "/*")
      string(FIND "${rest}" "*/" e)
      if(e EQUAL -1)
        message(FATAL_ERROR "check_firmware: unterminated /* comment")
      endif()
      math(EXPR e "${e} + 2")
      string(SUBSTRING "${rest}" 0 ${e} comment)
      string(REGEX REPLACE "[^\n]" "" nl "${comment}")
      string(APPEND res " ${nl}")
      string(SUBSTRING "${rest}" ${e} -1 rest)
    elseif(one STREQUAL "\"")
      string(REGEX MATCH "^\"([^\"\\\\\n]|\\\\.)*\"" lit "${rest}")
      if(lit STREQUAL "")
        set(lit "\"")  # not a literal we understand: keep the quote as code
        string(APPEND res "\"")
      elseif(res MATCHES "#[ \t]*include[ \t]*$")
        string(APPEND res "${lit}")  # the header name of an #include stays
      else()
        string(APPEND res "\"\"")
      endif()
      string(LENGTH "${lit}" n)
      string(SUBSTRING "${rest}" ${n} -1 rest)
    elseif(one STREQUAL "'")
      string(REGEX MATCH "[0-9A-Fa-f]$" digit_before "${res}")
      string(REGEX MATCH "^'([^'\\\\\n]|\\\\[^\n][^'\n]*)'" lit "${rest}")
      if(NOT digit_before STREQUAL "" OR lit STREQUAL "")
        set(lit "'")
        string(APPEND res " ")
      else()
        string(APPEND res "''")
      endif()
      string(LENGTH "${lit}" n)
      string(SUBSTRING "${rest}" ${n} -1 rest)
    else()  # a lone '/'
      string(APPEND res "/")
      string(SUBSTRING "${rest}" 1 -1 rest)
    endif()
  endwhile()
  set(${out_var} "${res}" PARENT_SCOPE)
endfunction()

set(id_before "(^|[^A-Za-z0-9_])")
set(id_after "([^A-Za-z0-9_]|$)")
file(GLOB_RECURSE sources RELATIVE "${FIRMWARE_DIR}"
  "${FIRMWARE_DIR}/*.cpp" "${FIRMWARE_DIR}/*.hpp" "${FIRMWARE_DIR}/*.h" "${FIRMWARE_DIR}/*.cc")
list(SORT sources)
set(problems "")
set(nlines 0)
foreach(rel ${sources})
  file(READ "${FIRMWARE_DIR}/${rel}" text)
  strip_cpp("${text}" code)
  # One CMake list element per line: neutralise the list syntax characters first.
  string(REPLACE ";" "<semicolon>" code "${code}")
  string(REPLACE "[" "<lb>" code "${code}")
  string(REPLACE "]" "<rb>" code "${code}")
  string(REPLACE "\\" "<bs>" code "${code}")
  string(REPLACE "\n" ";" lines "${code}")
  set(ln 0)
  foreach(line IN LISTS lines)
    math(EXPR ln "${ln} + 1")
    math(EXPR nlines "${nlines} + 1")
    if(line MATCHES "^[ \t]*#[ \t]*include[ \t]*<([^>]+)>")
      set(h "${CMAKE_MATCH_1}")
      if(NOT h IN_LIST allowed_system_headers AND NOT h MATCHES "^Eigen/")
        list(APPEND problems "firmware/${rel}:${ln}: header <${h}> is not allowed in firmware/")
      endif()
    elseif(line MATCHES "^[ \t]*#[ \t]*include[ \t]*\"([^\"]*)\"")
      if(NOT CMAKE_MATCH_1 MATCHES "^aslpd/")
        list(APPEND problems "firmware/${rel}:${ln}: include \"${CMAKE_MATCH_1}\" is not a project header")
      endif()
    elseif(line MATCHES "^[ \t]*#[ \t]*include")
      list(APPEND problems "firmware/${rel}:${ln}: unrecognised #include")
    endif()
    string(REGEX REPLACE "=[ \t]*delete" "= deleted_function" checked "${line}")
    foreach(w ${banned_words})
      if(checked MATCHES "${id_before}${w}${id_after}")
        list(APPEND problems "firmware/${rel}:${ln}: banned identifier '${w}'")
      endif()
    endforeach()
    foreach(w ${banned_std})
      if(checked MATCHES "std[ \t]*::[ \t]*${w}${id_after}")
        list(APPEND problems "firmware/${rel}:${ln}: banned identifier 'std::${w}'")
      endif()
    endforeach()
  endforeach()
endforeach()

list(LENGTH sources nfiles)
if(nfiles EQUAL 0)
  message(FATAL_ERROR "check_firmware: no sources under ${FIRMWARE_DIR}")
endif()
if(problems)
  list(LENGTH problems np)
  string(REPLACE ";" "\n" report "${problems}")
  message(FATAL_ERROR "check_firmware: ${np} problem(s) in firmware/:\n${report}")
endif()
message(STATUS "check_firmware: ${nfiles} files, ${nlines} lines of firmware/ clean")
