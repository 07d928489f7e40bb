# Five-bar parallel robot of Section 4.2: kinematics, closed-chain dynamics,
# the A -> B -> C path and its joint references. Knows neither firmware/ nor
# any HAL backend; uses plant.hpp / rk4.hpp from aslpd_sim.
# Builds without exceptions being thrown anywhere, so the trajectory part can
# be sampled from the real-time loop.
add_library(aslpd_fivebar STATIC
  src/fivebar.cpp
  src/fivebar_path.cpp)
target_include_directories(aslpd_fivebar PUBLIC include)
target_link_libraries(aslpd_fivebar PUBLIC aslpd_sim Eigen3::Eigen PRIVATE aslpd_warnings)
