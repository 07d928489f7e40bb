# A tiny project of someone else's: finds the installed aslpd package and runs
# one ASL-PD step with its public headers only.
cmake_minimum_required(VERSION 3.25)
project(aslpd_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(aslpd 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE aslpd::aslpd_firmware aslpd::aslpd_hal_posix)
