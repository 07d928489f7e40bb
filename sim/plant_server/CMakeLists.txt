# The virtual plant's protocol engine (the process loop is `aslpd plant`).
add_library(aslpd_plant_server STATIC src/plant_server.cpp)
target_include_directories(aslpd_plant_server PUBLIC include)
target_link_libraries(aslpd_plant_server PUBLIC aslpd_sim aslpd_sim_protocol aslpd_fivebar
  PRIVATE aslpd_warnings)
