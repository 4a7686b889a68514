cmake_minimum_required(VERSION 3.22)
project(swarmsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SWARM_WERROR "Treat warnings in swarmsim code as errors" ON)
# Applied per target to our own code only (never to generated or third-party code).
add_library(swarm_warnings INTERFACE)
target_compile_options(swarm_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<BOOL:${SWARM_WERROR}>:-Werror>)

option(SWARM_FIRMWARE_ONLY "Configure only robot_firmware (the cross build, deploy/build_firmware.sh)" OFF)
if(SWARM_FIRMWARE_ONLY)
  # A cross build for a robot board (deploy/toolchain-*.cmake): the firmware's only libraries
  # are header-only, taken from the host's /usr/include through a directory of links to just
  # them (all of /usr/include would put the host's C library headers before the target's).
  set(host_headers ${CMAKE_BINARY_DIR}/host-headers)
  file(MAKE_DIRECTORY ${host_headers})
  foreach(dir nlohmann boost CLI)
    if(NOT EXISTS /usr/include/${dir})
      message(FATAL_ERROR "/usr/include/${dir} missing: run deploy/install_deps.sh")
    endif()
    file(CREATE_LINK /usr/include/${dir} ${host_headers}/${dir} SYMBOLIC)
  endforeach()
  foreach(target Eigen3::Eigen nlohmann_json::nlohmann_json Boost::headers CLI11::CLI11)
    add_library(${target} INTERFACE IMPORTED)
  endforeach()
  set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES /usr/include/eigen3)
  foreach(target nlohmann_json::nlohmann_json Boost::headers CLI11::CLI11)
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${host_headers})
  endforeach()
  add_subdirectory(robot_agent)
  return()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(robot_agent)
add_subdirectory(comm_model)
add_subdirectory(idl)
add_subdirectory(world_server)
add_subdirectory(tools)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
