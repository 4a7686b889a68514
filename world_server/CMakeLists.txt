# The world core (two libraries, below) and the world_server executable (DDS shell).
find_package(box2d REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)

# swarm::run_layer: what a run is made of besides physics, in plain data (no Box2D): scenario
# loading and validation, the measures and their registry, the agent table. The agent and the
# bridge executables link it to read the resolved scenario the world publishes.
add_library(swarm_run_layer
  src/scenario/scenario.cpp
  src/run/measure.cpp
  src/measures/registry.cpp
  src/measures/social_odometry/social_odometry_measure.cpp
  src/measures/load_balancing/nss_foraging_measure.cpp
  src/measures/naming/nss_naming_measure.cpp
  src/server/agent_table.cpp
)
add_library(swarm::run_layer ALIAS swarm_run_layer)
target_include_directories(swarm_run_layer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_run_layer
  PUBLIC swarm::robot_agent swarm::comm_model
  PRIVATE yaml-cpp swarm_warnings)

# swarm::recording: recording.mcap, our MCAP writer and reader (swarm/recording/mcap.h) and the
# recording's channels, reader and CSV export (swarm/recording/mcap_recording.h); no Box2D, no DDS.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)
add_library(swarm_recording
  src/recording/mcap.cpp
  src/recording/mcap_recording.cpp
)
add_library(swarm::recording ALIAS swarm_recording)
target_include_directories(swarm_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_recording
  PUBLIC swarm::robot swarm::comm_model nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::ZSTD ZLIB::ZLIB swarm_warnings)

# swarm::world_server: the Box2D world, sensor models, the tick loop, the run outputs.
add_library(swarm_world_server
  src/physics/world.cpp
  src/run/tick_loop.cpp
  src/run/simulation.cpp
  src/run/run_recorder.cpp
  src/run/thread_pool.cpp
)
add_library(swarm::world_server ALIAS swarm_world_server)
target_include_directories(swarm_world_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Compiled into every executable that links the world core (see the file for why).
target_sources(swarm_world_server INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/physics/box2d_timer.cpp)
target_link_libraries(swarm_world_server
  PUBLIC swarm::run_layer swarm::recording Threads::Threads
  PRIVATE box2d::box2d spdlog::spdlog swarm_warnings)

# The world server executable: the DDS shell around the world core.
find_package(CLI11 REQUIRED)
# The world server as a function (swarm/server/world_server_shell.h): a world with measures of
# its own registered (a test's) links it with a main of its own.
add_library(swarm_world_server_shell STATIC src/server/world_server_shell.cpp)
add_library(swarm::world_server_shell ALIAS swarm_world_server_shell)
target_link_libraries(swarm_world_server_shell PUBLIC swarm::world_server swarm::idl
  PRIVATE CLI11::CLI11 spdlog::spdlog swarm_warnings)
add_executable(world_server src/server/world_server_main.cpp)
target_link_libraries(world_server PRIVATE swarm::world_server_shell swarm_warnings)
