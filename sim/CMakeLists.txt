# Plant physics. Knows neither firmware/ nor any HAL backend.
add_library(aslpd_sim STATIC src/serial_arm.cpp src/measured_plant.cpp)
target_include_directories(aslpd_sim PUBLIC include)
target_link_libraries(aslpd_sim PUBLIC Eigen3::Eigen PRIVATE aslpd_warnings)
