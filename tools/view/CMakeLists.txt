# The viewer behind `swarm view`: recordings and live runs as frames (swarm::view), served to a
# plain HTML/JS page (web/, read from the source tree at run time; SWARM_VIEW_WEB overrides) by
# cpp-httplib (Debian's libcpp-httplib-dev, a compiled library: use its pkg-config flags).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(CLI11 REQUIRED)

add_library(swarm_view src/recording.cpp src/live_run.cpp src/view_server.cpp)
add_library(swarm::view ALIAS swarm_view)
target_include_directories(swarm_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_view
  PUBLIC swarm::world_server swarm::idl CLI11::CLI11
  PRIVATE PkgConfig::CPP_HTTPLIB swarm_warnings)
target_compile_definitions(swarm_view PRIVATE SWARM_VIEW_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web")
# recording.mcap through the run layer's MCAP reader, where the tree has it.
if(EXISTS ${PROJECT_SOURCE_DIR}/world_server/include/swarm/recording/mcap_recording.h)
  target_sources(swarm_view PRIVATE src/mcap_source.cpp)
  target_compile_definitions(swarm_view PUBLIC SWARM_VIEW_MCAP)  # tests check it too
endif()
