# swarm::robot (src/robot/): the robot interface — sensor frame, actuator command, robot spec,
# telemetry, geometry, seeded random streams. No controller: the comm model and the recorder
# link this, not the controllers (tests/link_check proves it).
add_library(swarm_robot
  src/robot/robot_spec.cpp
  src/robot/telemetry.cpp
  src/robot/types.cpp
)
add_library(swarm::robot ALIAS swarm_robot)
target_include_directories(swarm_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_robot PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE swarm_warnings)

# swarm::robot_agent: the controllers over the robot interface — src/control/ (navigation,
# odometry, parameters, the random walk, the social odometry core, nest interactions) and
# src/studies/<study>/ (each study's controllers; src/studies/registry.cpp names them). Links
# neither Fast DDS nor Box2D (tests/link_check proves it), so the same code builds for the
# simulator, the DDS agent and a robot's firmware.
add_library(swarm_robot_agent
  src/control/navigation.cpp
  src/control/params.cpp
  src/control/random_walk_controller.cpp
  src/control/odometry.cpp
  src/control/social_odometry.cpp
  src/control/nest_interactions.cpp
  src/studies/registry.cpp
  src/studies/social_odometry/social_odometry_agent.cpp
  src/studies/social_odometry/social_odometry_navigation_controller.cpp
  src/studies/social_odometry/social_odometry_items_controller.cpp
  src/studies/load_balancing/nss_foraging_controller.cpp
  src/studies/naming/naming_game.cpp
  src/studies/naming/nss_naming_controller.cpp
)
add_library(swarm::robot_agent ALIAS swarm_robot_agent)
target_link_libraries(swarm_robot_agent PUBLIC swarm::robot PRIVATE swarm_warnings)

# swarm::firmware and robot_firmware (below) are all a cross build for a robot board needs.
if(NOT SWARM_FIRMWARE_ONLY)
# The agent executable: the DDS backend of one robot (links Fast DDS; the library above does not).
find_package(CLI11 REQUIRED)
# The agent as a function (swarm/agent/robot_agent_shell.h): an agent with controllers of its
# own registered (a test's) links it with a main of its own.
add_library(swarm_robot_agent_shell STATIC src/agent/robot_agent_shell.cpp)
add_library(swarm::robot_agent_shell ALIAS swarm_robot_agent_shell)
target_include_directories(swarm_robot_agent_shell PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_robot_agent_shell PUBLIC swarm::robot_agent swarm::idl
  PRIVATE CLI11::CLI11 swarm_warnings)
add_executable(robot_agent src/agent/robot_agent_main.cpp)
target_link_libraries(robot_agent PRIVATE swarm::robot_agent_shell swarm_warnings)
endif()

# swarm::firmware: the robot side of a hardware-in-the-loop run, with no host-only dependency
# (no Fast DDS, Box2D or yaml-cpp; tests/link_check proves it for robot_firmware): the wire
# protocol (docs/firmware.md), its serial/pty/UDP carriers, the firmware loop and the hardware
# layer's backends. CRC-32 from Boost.CRC (header-only, so the ARM cross build needs no ARM
# library of it).
if(NOT SWARM_FIRMWARE_ONLY)
  find_package(Boost 1.74 REQUIRED)
endif()
add_library(swarm_firmware
  src/firmware/wire.cpp
  src/firmware/link.cpp
  src/firmware/link_session.cpp
  src/firmware/firmware.cpp
  src/firmware/hardware.cpp
)
add_library(swarm::firmware ALIAS swarm_firmware)
target_include_directories(swarm_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_firmware PUBLIC swarm::robot_agent PRIVATE Boost::headers swarm_warnings)

# The firmware executable: the controllers over the hardware layer. CLI11 is header-only.
add_executable(robot_firmware src/firmware/robot_firmware_main.cpp)
target_link_libraries(robot_firmware PRIVATE swarm::firmware CLI11::CLI11 swarm_warnings)

# The gateway: robot K's place in a distributed run (the agent shell), relayed to a firmware.
if(NOT SWARM_FIRMWARE_ONLY)
  add_executable(robot_gateway src/agent/robot_gateway_main.cpp)
  target_link_libraries(robot_gateway PRIVATE swarm::robot_agent_shell swarm::firmware CLI11::CLI11
    swarm_warnings)
endif()
