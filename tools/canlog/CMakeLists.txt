# aslpd_canlog: reader of can-utils `candump -L` logs (the HIL artefact) into
# hal::CanFrame records. aslpd_canlog_decode: those frames as CANopen / CiA 402
# and sim-protocol text (`aslpd decode`, docs/decode.md). Neither is on a tick path.
add_library(aslpd_canlog STATIC src/candump_reader.cpp)
target_include_directories(aslpd_canlog PUBLIC include)
target_link_libraries(aslpd_canlog PUBLIC aslpd_hal_iface PRIVATE aslpd_warnings)

add_library(aslpd_canlog_decode STATIC src/canopen_decode.cpp)
target_include_directories(aslpd_canlog_decode PUBLIC include)
target_link_libraries(aslpd_canlog_decode PUBLIC aslpd_canlog aslpd_hal_cia402 aslpd_sim_protocol
  PRIVATE aslpd_socketcan aslpd_warnings)
# GCC 12 false -Wrestrict inside std::string operator+ (PR 105651), as in tools/config.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(aslpd_canlog PRIVATE -Wno-restrict)
  target_compile_options(aslpd_canlog_decode PRIVATE -Wno-restrict)
endif()
