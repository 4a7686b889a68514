# swarm::idl: DDS types generated from swarm_types.idl at build time (into the build tree, never
# into git), the converters between them and the core structs, and the participant set-up
# shared by the world server, the comm bridge and the agents.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(spdlog REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(gen_sources ${gen_dir}/swarm_types.cxx ${gen_dir}/swarm_typesPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${gen_sources} ${gen_dir}/swarm_types.h ${gen_dir}/swarm_typesPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_dir}
  COMMAND ${FASTDDSGEN} -replace -d ${gen_dir} ${CMAKE_CURRENT_SOURCE_DIR}/swarm_types.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/swarm_types.idl
  COMMENT "fastddsgen swarm_types.idl"
  VERBATIM)

# Generated code is compiled without our warning flags.
add_library(swarm_idl_generated STATIC ${gen_sources})
target_include_directories(swarm_idl_generated SYSTEM PUBLIC ${gen_dir})
target_link_libraries(swarm_idl_generated PUBLIC fastrtps fastcdr)
set_target_properties(swarm_idl_generated PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The DDS Security credential check (swarm/idl/security_check.h): OpenSSL only, so that
# `swarm launch` can check credentials without a participant.
find_package(OpenSSL REQUIRED)
add_library(swarm_security_check STATIC src/security_check.cpp)
target_include_directories(swarm_security_check PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_security_check PUBLIC OpenSSL::Crypto PRIVATE swarm_warnings)
set_target_properties(swarm_security_check PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(swarm_idl src/convert.cpp src/participant.cpp src/kept_segments.cpp
  src/dead_owner_lock.cpp)
add_library(swarm::idl ALIAS swarm_idl)
target_include_directories(swarm_idl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(swarm_idl
  PUBLIC swarm_idl_generated swarm::run_layer spdlog::spdlog swarm_security_check
  PRIVATE swarm_warnings)
# Compiled into every executable that links swarm::idl (see the files for why).
target_sources(swarm_idl INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/fastdds_thread_id.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/fastdds_dead_owner_lock.cpp)
target_link_libraries(swarm_idl INTERFACE ${CMAKE_DL_LIBS})
