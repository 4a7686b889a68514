# swarm::robot_agent: the robot interface (sensor frame, actuator command, robot spec) and the
# controllers. Links neither Fast DDS nor Box2D (tests/link_check proves it), so the same code
# builds for the simulator, the DDS agent and a robot's firmware.
add_library(swarm_robot_agent
  src/robot_spec.cpp
  src/navigation.cpp
  src/registry.cpp
  src/params.cpp
  src/telemetry.cpp
  src/random_walk_controller.cpp
  src/odometry.cpp
  src/social_odometry.cpp
  src/social_odometry_agent.cpp
  src/social_odometry_navigation_controller.cpp
  src/social_odometry_items_controller.cpp
  src/nss_foraging_controller.cpp
  src/naming_game.cpp
  src/nss_naming_controller.cpp
)
add_library(swarm::robot_agent ALIAS swarm_robot_agent)
target_include_directories(swarm_robot_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_robot_agent PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE swarm_warnings)

# The agent executable: the DDS backend of one robot (links Fast DDS; the library above does not).
find_package(CLI11 REQUIRED)
# The agent as a function (swarm/agent/robot_agent_shell.h): an agent with controllers of its
# own registered (a test's) links it with a main of its own.
add_library(swarm_robot_agent_shell STATIC src/robot_agent_shell.cpp)
add_library(swarm::robot_agent_shell ALIAS swarm_robot_agent_shell)
target_include_directories(swarm_robot_agent_shell PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_robot_agent_shell PUBLIC swarm::robot_agent swarm::idl
  PRIVATE CLI11::CLI11 swarm_warnings)
add_executable(robot_agent src/robot_agent_main.cpp)
target_link_libraries(robot_agent PRIVATE swarm::robot_agent_shell swarm_warnings)
