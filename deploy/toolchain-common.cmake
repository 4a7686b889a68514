# What both robot-board cross builds share (deploy/toolchain-armhf.cmake, toolchain-arm64.cmake
# set SWARM_TRIPLET and CMAKE_SYSTEM_PROCESSOR, then include this). Only the firmware is
# configured (SWARM_FIRMWARE_ONLY): it needs no library but the C++ runtime, and header-only
# libraries (Eigen, nlohmann_json, CLI11, Boost.CRC) taken from the host's /usr/include. The
# binary is linked statically, so it runs on a board whatever its C library, and under qemu here.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_C_COMPILER ${SWARM_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${SWARM_TRIPLET}-g++)
set(CMAKE_FIND_ROOT_PATH /usr/${SWARM_TRIPLET})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(SWARM_FIRMWARE_ONLY ON CACHE BOOL "Configure only robot_firmware (cross build)" FORCE)
