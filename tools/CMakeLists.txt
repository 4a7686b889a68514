# The `swarm` command line (build/bin/swarm).
find_package(CLI11 REQUIRED)
find_package(yaml-cpp REQUIRED)
# shell_words.h: the quoting of every word the tools write for a shell (job scripts, ssh).
add_library(swarm_shell_words STATIC shell_words.cpp)
target_include_directories(swarm_shell_words PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swarm_shell_words PRIVATE swarm_warnings)
# swarm launch --hosts: the inventory and the commands on each host (its own library for tests);
# child_process.h: the child-process spawner of launch and experiment.
add_library(swarm_launch_hosts STATIC hosts.cpp host_plan.cpp child_process.cpp)
add_library(swarm::launch_hosts ALIAS swarm_launch_hosts)
target_include_directories(swarm_launch_hosts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swarm_launch_hosts PUBLIC swarm_shell_words PRIVATE yaml-cpp swarm_warnings)
add_executable(swarm swarm_main.cpp experiment.cpp sweep.cpp launch.cpp export.cpp)
# swarm launch starts these from its own directory.
add_dependencies(swarm world_server comm_bridge robot_agent)
target_link_libraries(swarm PRIVATE swarm::world_server swarm::launch_hosts swarm_shell_words
  CLI11::CLI11 yaml-cpp swarm_warnings)
# launch --security checks every process's credentials before it starts one (OpenSSL only).
target_link_libraries(swarm PRIVATE swarm_security_check)
# launch forks its agents: robot_agent's code (run_robot_agent) is in swarm too.
target_link_libraries(swarm PRIVATE swarm::robot_agent_shell)
# `swarm view` (tools/view): the web viewer of recordings and live runs.
add_subdirectory(view)
target_link_libraries(swarm PRIVATE swarm::view)
# participant_ids.h only (header, no Fast DDS): the DDS domain range that launch and bench check.
target_include_directories(swarm PRIVATE ${PROJECT_SOURCE_DIR}/idl/include)

# `swarm plot` and `swarm render` run tools/plots/swarm_plot.py with a Python 3 that has numpy,
# matplotlib and PyYAML: the first such interpreter found here (SWARM_PYTHON overrides, at
# configure time or in the environment at run time).
set(SWARM_PYTHON "" CACHE FILEPATH "Python 3 with numpy, matplotlib and PyYAML (swarm plot)")
if(NOT SWARM_PYTHON)
  find_program(_swarm_python_path python3)
  foreach(candidate ${_swarm_python_path} /usr/bin/python3 /usr/local/bin/python3)
    execute_process(COMMAND ${candidate} -c "import numpy, matplotlib, yaml"
                    RESULT_VARIABLE _swarm_python_rc OUTPUT_QUIET ERROR_QUIET)
    if(_swarm_python_rc EQUAL 0)
      set(SWARM_PYTHON ${candidate} CACHE FILEPATH "Python 3 with numpy, matplotlib and PyYAML" FORCE)
      break()
    endif()
  endforeach()
  if(NOT SWARM_PYTHON)
    message(WARNING "No Python 3 with numpy, matplotlib and PyYAML found: swarm plot/render "
                    "will try python3 (set SWARM_PYTHON)")
  endif()
endif()
set(_swarm_python_run ${SWARM_PYTHON})
if(NOT _swarm_python_run)
  set(_swarm_python_run python3)
endif()
target_compile_definitions(swarm PRIVATE SWARM_PLOTS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/plots"
                                         SWARM_PYTHON="${_swarm_python_run}")

# build/bin/bench_recording: what recording.mcap costs (size, share of run time); figures in
# docs/performance.md.
add_executable(bench_recording bench_recording.cpp)
target_link_libraries(bench_recording PRIVATE swarm::world_server CLI11::CLI11 swarm_warnings)
