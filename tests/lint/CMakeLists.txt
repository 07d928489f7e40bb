# Static checks of the source tree that run as tests (label: unit).
# firmware.banned_identifiers: firmware/ includes no OS or allocation headers and
# names no banned identifiers (cmake/check_firmware.cmake says which).
add_test(NAME firmware.banned_identifiers
  COMMAND ${CMAKE_COMMAND} -DFIRMWARE_DIR=${PROJECT_SOURCE_DIR}/firmware
          -P ${PROJECT_SOURCE_DIR}/cmake/check_firmware.cmake)
set_tests_properties(firmware.banned_identifiers PROPERTIES LABELS unit TIMEOUT 120)
