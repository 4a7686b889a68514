# The `swarm` command line (build/bin/swarm).
find_package(CLI11 REQUIRED)
add_executable(swarm swarm_main.cpp)
target_link_libraries(swarm PRIVATE swarm::world_server CLI11::CLI11 swarm_warnings)
