# Cross build of robot_firmware for arm64 robot boards with Debian's aarch64-linux-gnu toolchain
# (g++-aarch64-linux-gnu; deploy/install_deps.sh installs it). Used by deploy/build_firmware.sh arm64:
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=deploy/toolchain-arm64.cmake
# Only the firmware is configured (SWARM_FIRMWARE_ONLY): it needs no library but the C++
# runtime, and header-only libraries (Eigen, nlohmann_json, CLI11, Boost.CRC) taken from the
# host's /usr/include. The binary is linked statically, so it runs on a board whatever its C
# library, and under qemu-aarch64 here.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(SWARM_FIRMWARE_ONLY ON CACHE BOOL "Configure only robot_firmware (cross build)" FORCE)
