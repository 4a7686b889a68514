find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(swarm_catch_main OBJECT catch_main.cpp)
target_link_libraries(swarm_catch_main PUBLIC Catch2::Catch2)

# One executable per test file; tests/<dir>/**/test_*.cpp (sub-folders mirror the sources') links
# swarm::<library> (default: the folder's name). CTest sees every Catch2 test case by name,
# prefixed with the top folder.
function(swarm_add_tests dir)
  set(library ${dir})
  if(ARGC GREATER 1)
    set(library ${ARGV1})
  endif()
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/test_*.cpp)
  foreach(src IN LISTS sources)
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src} $<TARGET_OBJECTS:swarm_catch_main>)
    target_link_libraries(${name} PRIVATE Catch2::Catch2 swarm::${library} swarm_warnings)
    # Shared test helpers: #include "support/<name>.h".
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${name} PRIVATE
      SWARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SWARM_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
    # Exit code 77: the test could not run here and says why (e.g. test_multihost without root).
    # A Catch2 test case run alone exits with its number of failed test cases, 0 or 1.
    catch_discover_tests(${name} TEST_PREFIX "${dir}/" PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  endforeach()
endfunction()

# tests/robot_agent/firmware/ links swarm::firmware (the wire protocol, links, firmware loop);
# tests/robot_agent/robot/ the robot interface alone; the rest the controllers. tests/tools/ runs build/bin/swarm and links
# the world core.
swarm_add_tests(robot_agent/firmware firmware)
swarm_add_tests(robot_agent/robot robot)
swarm_add_tests(robot_agent/control robot_agent)
swarm_add_tests(robot_agent/studies robot_agent)
swarm_add_tests(comm_model)
swarm_add_tests(world_server)
swarm_add_tests(tools world_server)
swarm_add_tests(idl)

# ---- Link check (robot_agent) -------------------------------------------------------------------
# The controller library links neither Fast DDS nor Box2D: its transitive link interface (walked
# at the end of configure) and the undefined symbols of the built library are checked by
# tests/link_check.cmake. Build swarm_robot_agent before running it.
include(${CMAKE_CURRENT_SOURCE_DIR}/link_check.cmake)
swarm_add_link_check(swarm_robot_agent "robot_agent: links neither Fast DDS nor Box2D")
# The robot interface (swarm::robot) depends on no controller: neither the controllers' library
# nor a controller's symbol (the comm model and the recorder link only this).
swarm_add_link_check(swarm_robot "robot: the robot interface depends on no controller"
  "(fastrtps|fastcdr|fastdds|box2d|swarm_robot_agent|swarm::robot_agent)"
  "(eprosima::|(^|[^A-Za-z0-9_])b2[A-Z_]|swarm::[A-Za-z]*Controller|swarm::make_controller|swarm::controller_names)")
# The firmware executable, and yaml-cpp too (docs/firmware.md): it takes its configuration from
# the hello exchange, never from a scenario file.
swarm_add_link_check(robot_firmware "robot_firmware: links neither Fast DDS, Box2D nor yaml-cpp"
  "(fastrtps|fastcdr|fastdds|box2d|yaml)"
  "(eprosima::|(^|[^A-Za-z0-9_])b2[A-Z_]|YAML::)")

# The field lists: one frame through the DDS conversion, the wire codec and the controllers' copy.
target_link_libraries(test_field_lists PRIVATE swarm::idl swarm::firmware)

# Firmware in the loop: the distributed processes, robot_gateway and robot_firmware (domains 52-57;
# 23-24: two launches at once).
add_dependencies(test_firmware_in_the_loop swarm world_server comm_bridge robot_agent robot_gateway
  robot_firmware)
target_include_directories(test_firmware_in_the_loop PRIVATE ${PROJECT_SOURCE_DIR}/idl/include
  ${CMAKE_CURRENT_SOURCE_DIR}/support)

# The command-line tests run build/bin/swarm.
add_dependencies(test_cli swarm)
add_dependencies(test_scenario_fuzz swarm)

# The distributed tests start the world server, the comm bridge and agents, and swarm launch.
add_dependencies(test_distributed swarm world_server comm_bridge robot_agent)
target_include_directories(test_distributed PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)
# Study 2's parity test: the same processes, on DDS domain 43.
add_dependencies(test_study2_distributed swarm world_server comm_bridge robot_agent)
target_include_directories(test_study2_distributed PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)
# Study 3's parity test: the same processes, on DDS domain 29.
add_dependencies(test_study3_distributed swarm world_server comm_bridge robot_agent)
target_include_directories(test_study3_distributed PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)
# A participant that tries to drive a robot it never joined for (test_distributed's impostor).
find_package(CLI11 REQUIRED)
add_executable(impostor support/impostor.cpp)
target_link_libraries(impostor PRIVATE swarm::idl CLI11::CLI11 swarm_warnings)
add_dependencies(test_distributed impostor)
# DDS Security: secured launches, refused credentials and intruders (domains 49, 50, 25);
# deploy/make_security.sh.
add_dependencies(test_security swarm world_server comm_bridge robot_agent impostor)
target_include_directories(test_security PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)
# The multi-host test runs the same processes in two network namespaces of its own.
add_dependencies(test_multihost swarm world_server comm_bridge robot_agent)
target_include_directories(test_multihost PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)
# swarm launch --hosts: the inventory and the commands on each host (tools/hosts.h), and a
# launch over two network namespaces (DDS domains 20-22).
target_link_libraries(test_hosts PRIVATE swarm_launch_hosts)
add_dependencies(test_launch_hosts swarm world_server comm_bridge robot_agent)
target_include_directories(test_launch_hosts PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)
# tools/shell_words.h through /bin/sh and bash, and the job lines build/bin/swarm emits.
target_link_libraries(test_shell_words PRIVATE swarm_shell_words)
add_dependencies(test_shell_words swarm)
add_dependencies(test_experiment swarm)
# The sweep tests run build/bin/swarm; test_slurm also deploy/local_slurm.sh (Slurm on localhost).
add_dependencies(test_sweep swarm)
add_dependencies(test_slurm swarm)
# The work-around tests ask the dynamic linker about the executables.
add_dependencies(test_fastdds_workarounds world_server comm_bridge robot_agent)

# A controller and a measure that only tests know (tests/support/beacon_plugin.h), registered
# in the test process and in an agent and a world server of their own: the way a study adds
# its own, with no change to core files.
add_executable(plugin_robot_agent support/plugin_robot_agent.cpp)
target_link_libraries(plugin_robot_agent PRIVATE swarm::robot_agent_shell swarm::run_layer
  swarm_warnings)
add_executable(plugin_world_server support/plugin_world_server.cpp)
target_link_libraries(plugin_world_server PRIVATE swarm::world_server_shell swarm_warnings)
add_dependencies(test_plugins plugin_robot_agent plugin_world_server comm_bridge world_server swarm)
target_include_directories(test_plugins PRIVATE ${PROJECT_SOURCE_DIR}/idl/include
  ${CMAKE_CURRENT_SOURCE_DIR}/support)

# The recording tests run build/bin/swarm (run, export) and, when deploy/install_deps.sh has
# installed it, the MCAP reference reader (tests/mcap_reader, node).
add_dependencies(test_recording swarm)
# Bad recordings: swarm export and swarm view run as children under RLIMIT_AS.
add_dependencies(test_recording_errors swarm)

# ---- swarm view ---------------------------------------------------------------------------------
# The viewer's frame sources (tests/view/test_*.cpp), and its end-to-end tests in Debian's
# chromium driven by playwright-core (node, tests/view/view_browser_test.js): a replay, and a
# live 10-agent launch on DDS domain SWARM_VIEW_LIVE_DOMAIN (28, used by no other test; 29 is
# study 3's parity test). Skipped (exit 77, saying why) where node, chromium or node_modules/playwright-core is
# missing. Screenshots and logs: <build>/test_artefacts/view/.
swarm_add_tests(view)
add_dependencies(test_view_recording swarm world_server comm_bridge robot_agent)
set(SWARM_VIEW_ARTEFACTS ${CMAKE_BINARY_DIR}/test_artefacts/view)
set(SWARM_VIEW_LIVE_DOMAIN 28)
add_test(NAME "view/replays a recording in a browser: robots at their poses, scrubber, play"
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/view/run_browser_test.sh replay $<TARGET_FILE:swarm>
          ${PROJECT_SOURCE_DIR} ${SWARM_VIEW_ARTEFACTS})
add_test(NAME "view/follows a live 10-agent launch in a browser"
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/view/run_browser_test.sh live $<TARGET_FILE:swarm>
          ${PROJECT_SOURCE_DIR} ${SWARM_VIEW_ARTEFACTS} --domain ${SWARM_VIEW_LIVE_DOMAIN})
set_tests_properties(
  "view/replays a recording in a browser: robots at their poses, scrubber, play"
  "view/follows a live 10-agent launch in a browser"
  PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
