# swarm::comm_model: the pure message-routing model (range, bearing, occlusion, collisions).
add_library(swarm_comm_model src/comm_model.cpp)
add_library(swarm::comm_model ALIAS swarm_comm_model)
target_include_directories(swarm_comm_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_comm_model PUBLIC swarm::robot PRIVATE swarm_warnings)

# The comm bridge executable: the DDS shell around the comm model.
find_package(CLI11 REQUIRED)
add_executable(comm_bridge src/comm_bridge_main.cpp)
target_link_libraries(comm_bridge PRIVATE swarm::comm_model swarm::idl CLI11::CLI11 swarm_warnings)
