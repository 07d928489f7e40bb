# EDS (CiA 306 electronic data sheet) import: the drive vendor's description of its object
# dictionary, read with Debian's libinih (inih). Config-time code, never on the tick path.
find_package(PkgConfig REQUIRED)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)

add_library(aslpd_eds STATIC src/eds.cpp)
target_include_directories(aslpd_eds PUBLIC include)
target_link_libraries(aslpd_eds PRIVATE PkgConfig::INIH aslpd_warnings)
# GCC 12 false -Wrestrict inside std::string (PR 105651), as in tools/config.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(aslpd_eds PRIVATE -Wno-restrict)
endif()
