# Cross build of robot_firmware for armhf robot boards with Debian's arm-linux-gnueabihf toolchain
# (g++-arm-linux-gnueabihf; deploy/install_deps.sh installs it). Used by deploy/build_firmware.sh armhf:
#   cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=deploy/toolchain-armhf.cmake
# Only the firmware is configured (SWARM_FIRMWARE_ONLY): it needs no library but the C++
# runtime, and header-only libraries (Eigen, nlohmann_json, CLI11, Boost.CRC) taken from the
# host's /usr/include. The binary is linked statically, so it runs on a board whatever its C
# library, and under qemu-arm here.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-linux-gnueabihf-gcc)
set(CMAKE_CXX_COMPILER arm-linux-gnueabihf-g++)
set(CMAKE_FIND_ROOT_PATH /usr/arm-linux-gnueabihf)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(SWARM_FIRMWARE_ONLY ON CACHE BOOL "Configure only robot_firmware (cross build)" FORCE)
