# swarm::world_server: scenario loading, Box2D world, sensor models, the tick loop and the run
# outputs. The world_server executable (DDS shell) is added by the distributed-run work.
find_package(box2d REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)

add_library(swarm_world_server
  src/scenario.cpp
  src/world.cpp
  src/simulation.cpp
  src/run_output.cpp
  src/thread_pool.cpp
)
add_library(swarm::world_server ALIAS swarm_world_server)
target_include_directories(swarm_world_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Compiled into every executable that links the world core (see the file for why).
target_sources(swarm_world_server INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/box2d_timer.cpp)
target_link_libraries(swarm_world_server
  PUBLIC swarm::robot_agent swarm::comm_model Threads::Threads
  PRIVATE box2d::box2d yaml-cpp spdlog::spdlog swarm_warnings)

# The world server executable: the DDS shell around the world core.
find_package(CLI11 REQUIRED)
add_executable(world_server src/world_server_main.cpp)
target_link_libraries(world_server PRIVATE swarm::world_server swarm::idl CLI11::CLI11 spdlog::spdlog
  swarm_warnings)
