# Cross build of robot_firmware for armhf robot boards with Debian's arm-linux-gnueabihf toolchain
# (g++-arm-linux-gnueabihf; deploy/install_deps.sh installs it). Used by deploy/build_firmware.sh armhf:
#   cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=deploy/toolchain-armhf.cmake
# Runs under qemu-arm here. The rest: deploy/toolchain-common.cmake.
set(SWARM_TRIPLET arm-linux-gnueabihf)
set(CMAKE_SYSTEM_PROCESSOR arm)
include(${CMAKE_CURRENT_LIST_DIR}/toolchain-common.cmake)
