# HIL tests over a real vcan0 (label: hil). ctest runs them through tools/vm/with-vcan.sh:
# natively where the kernel has vcan, else in a throwaway qemu VM. They never skip: with
# neither vcan nor the VM's tools the runner (or the test) fails and says what is missing.
add_executable(aslpd_hil_vcan_roundtrip vcan_roundtrip_test.cpp)
target_link_libraries(aslpd_hil_vcan_roundtrip PRIVATE aslpd_socketcan aslpd_warnings GTest::gtest_main Threads::Threads)
find_package(Threads REQUIRED)

set(ASLPD_WITH_VCAN ${PROJECT_SOURCE_DIR}/tools/vm/with-vcan.sh)
add_test(NAME hil.vcan_roundtrip
         COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:aslpd_hil_vcan_roundtrip>)
# A first VM run downloads and unpacks the kernel (~70 MB); later runs reuse the cache.
set_tests_properties(hil.vcan_roundtrip PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")

# The batch path and the SYNC wire tap on a real socket (issue 20), through the runner.
add_executable(test_hil_sync_tap test_hil_sync_tap.cpp)
target_link_libraries(test_hil_sync_tap PRIVATE aslpd_socketcan aslpd_warnings GTest::gtest_main Threads::Threads)
add_test(NAME hil.sync_tap COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_sync_tap>)
set_tests_properties(hil.sync_tap PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")

# Controller + virtual plant process over vcan (sim protocol), through the runner.
add_executable(test_hil_sim_can test_hil_sim_can.cpp)
target_link_libraries(test_hil_sim_can PRIVATE aslpd_studies aslpd_hal_sim GTest::gtest_main
  Threads::Threads aslpd_warnings)
target_compile_definitions(test_hil_sim_can PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_hil_sim_can aslpd)
add_test(NAME hil.sim_can COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_sim_can>)
# Serial: two VMs and the lockstep pair on two cores would only slow each other down.
# Generous VM timeout: software emulation under load ran 3 ms per tick (10 min).
set_tests_properties(hil.sim_can PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")

# CiA 402 master + virtual drives (`aslpd plant --protocol cia402`) over vcan, through the runner.
add_executable(test_hil_cia402 test_hil_cia402.cpp)
target_link_libraries(test_hil_cia402 PRIVATE aslpd_studies aslpd_hal_cia402 GTest::gtest_main
  Threads::Threads aslpd_warnings)
# The candump artefact of the bus (docs/decode.md) goes to build/<preset>/artefacts, shared
# read-write with the VM (ASLPD_VM_RW; the VM sees the rest of the host read-only).
set(ASLPD_ARTEFACT_DIR ${CMAKE_BINARY_DIR}/artefacts)
file(MAKE_DIRECTORY ${ASLPD_ARTEFACT_DIR})
target_compile_definitions(test_hil_cia402 PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_ARTEFACT_DIR="${ASLPD_ARTEFACT_DIR}")
add_dependencies(test_hil_cia402 aslpd)
add_test(NAME hil.cia402 COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_cia402>)
set_tests_properties(hil.cia402 PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500;ASLPD_VM_RW=${ASLPD_ARTEFACT_DIR}")

# The fault matrix (issue 9, docs/reliability.md): one row per injected fault during
# iteration 3 of a 250 Hz serial-arm run of `aslpd reproduce serial --backend cia402`
# against `aslpd plant --protocol cia402`; a monitor socket decodes the bus by hand.
# The rows vcan cannot produce (ENOBUFS, error-passive, bus-off) are tests/cia402/test_fault_seam.
if(TARGET aslpd_profile)
  add_executable(test_fault_matrix test_fault_matrix.cpp)
  target_link_libraries(test_fault_matrix PRIVATE aslpd_socketcan aslpd_profile GTest::gtest_main
    Threads::Threads aslpd_warnings)
  target_compile_definitions(test_fault_matrix PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
  add_dependencies(test_fault_matrix aslpd)
  add_test(NAME hil.fault_matrix COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_fault_matrix>)
  set_tests_properties(hil.fault_matrix PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
    ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")
endif()

# `aslpd run CONFIG` vs `aslpd reproduce serial --backend cia402|sim-can`, each against a fresh
# virtual plant process: the same iterations.csv (drives: the example, 2 x 9 iterations at 1 kHz;
# sim-can: 2 x 3 iterations at 1 kHz).
add_executable(test_hil_run_config test_hil_run_config.cpp)
target_link_libraries(test_hil_run_config PRIVATE aslpd_socketcan GTest::gtest_main Threads::Threads
  aslpd_warnings)
target_compile_definitions(test_hil_run_config PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_hil_run_config aslpd)
add_test(NAME hil.run_config COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_run_config>)
set_tests_properties(hil.run_config PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")

# The real-arm path (issue 5): preload at enable, run-up + return move, no simulation reset.
add_executable(test_hil_cia402_real_arm test_hil_cia402_real_arm.cpp)
target_link_libraries(test_hil_cia402_real_arm PRIVATE aslpd_socketcan GTest::gtest_main
  Threads::Threads aslpd_warnings)
target_compile_definitions(test_hil_cia402_real_arm PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_hil_cia402_real_arm aslpd)
add_test(NAME hil.cia402_real_arm
         COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_cia402_real_arm>)
set_tests_properties(hil.cia402_real_arm PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")

# The personality matrix's main rows (issue 14): `aslpd run` on the real-arm example against
# virtual drives that behave as drives we did not write (`aslpd plant --personality`).
add_executable(test_hil_personalities test_hil_personalities.cpp)
target_link_libraries(test_hil_personalities PRIVATE aslpd_socketcan GTest::gtest_main
  Threads::Threads aslpd_warnings)
target_compile_definitions(test_hil_personalities PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_hil_personalities aslpd)
add_test(NAME hil.personalities COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_personalities>)
set_tests_properties(hil.personalities PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")

# The bus itself (issue 20): `aslpd bus-emulator` between vcan0 and vcan1 (with-vcan.sh makes
# both): frame time, arbitration and queueing that plain vcan has not. 25-45 s in the VM, 7-30 s
# of it boot; the CiA 402 run through the emulator is ~10 s of it.
add_executable(test_hil_bus_emulator test_hil_bus_emulator.cpp)
target_link_libraries(test_hil_bus_emulator PRIVATE aslpd_socketcan aslpd_bus_emulator GTest::gtest_main
  Threads::Threads aslpd_warnings)
target_compile_definitions(test_hil_bus_emulator PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>")
add_dependencies(test_hil_bus_emulator aslpd)
add_test(NAME hil.bus_emulator COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_bus_emulator>)
# One vCPU (as tools/hil.sh): with two, every hand-off between the emulator and the test's
# sockets waits for the guest's 4 ms timer tick (docs/timing.md).
set_tests_properties(hil.bus_emulator PROPERTIES LABELS hil TIMEOUT 600 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=500;ASLPD_VM_CPUS=1")

# Issue 20: the real master against virtual drives that live in real time (`aslpd plant
# --clock wall`): a SIGKILLed master (the drives stop the arm; its fall printed and bounded)
# and a master stalled 200 ms (the drives' watchdogs act, the master stops, nothing learned).
add_executable(test_hil_wall_clock test_hil_wall_clock.cpp)
target_link_libraries(test_hil_wall_clock PRIVATE aslpd_socketcan GTest::gtest_main
  Threads::Threads aslpd_warnings)
target_compile_definitions(test_hil_wall_clock PRIVATE ASLPD_CLI="$<TARGET_FILE:aslpd>"
  ASLPD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_hil_wall_clock aslpd)
add_test(NAME hil.wall_clock COMMAND ${ASLPD_WITH_VCAN} -- $<TARGET_FILE:test_hil_wall_clock>)
set_tests_properties(hil.wall_clock PROPERTIES LABELS hil TIMEOUT 1800 RUN_SERIAL TRUE
  ENVIRONMENT "ASLPD_VM_TIMEOUT=1500")
