# Cross build of robot_firmware for arm64 robot boards with Debian's aarch64-linux-gnu toolchain
# (g++-aarch64-linux-gnu; deploy/install_deps.sh installs it). Used by deploy/build_firmware.sh arm64:
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=deploy/toolchain-arm64.cmake
# Runs under qemu-aarch64 here. The rest: deploy/toolchain-common.cmake.
set(SWARM_TRIPLET aarch64-linux-gnu)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
include(${CMAKE_CURRENT_LIST_DIR}/toolchain-common.cmake)
