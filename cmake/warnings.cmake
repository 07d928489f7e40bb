# Warnings are errors for all of our own targets.
add_library(aslpd_warnings INTERFACE)
target_compile_options(aslpd_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Werror -Wshadow -Wconversion -Wsign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
  -Wnull-dereference -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)

# The real-time rooms (firmware/ and the tick path of hal/) build without
# exceptions or RTTI: a throw on the tick path is a design error, not a runtime case.
add_library(aslpd_realtime INTERFACE)
target_compile_options(aslpd_realtime INTERFACE -fno-exceptions -fno-rtti)
