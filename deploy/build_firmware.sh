#!/usr/bin/env bash
# Builds robot_firmware for a robot board: deploy/build_firmware.sh armhf|arm64 [BUILD_DIR]
# (default BUILD_DIR: build-armhf / build-arm64 in the source tree). The binary is
# BUILD_DIR/bin/robot_firmware, statically linked; docs/firmware.md says how to run it under
# qemu here and how to copy it to a robot.
set -euo pipefail
arch=${1:-}
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
case "$arch" in
  armhf) triple=arm-linux-gnueabihf ;;
  arm64) triple=aarch64-linux-gnu ;;
  *) echo "usage: $0 armhf|arm64 [BUILD_DIR]" >&2; exit 2 ;;
esac
build=${2:-$src/build-$arch}
if ! command -v "$triple-g++" >/dev/null; then
  echo "build_firmware: $triple-g++ is missing (deploy/install_deps.sh installs g++-$triple)" >&2
  exit 1
fi
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$src" -B "$build" -DCMAKE_TOOLCHAIN_FILE="$src/deploy/toolchain-$arch.cmake" \
  -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
nice -n 10 cmake --build "$build" --target robot_firmware -j"${JOBS:-2}"
binary="$build/bin/robot_firmware"
"$triple-strip" "$binary"
echo "build_firmware: $binary ($(stat -c %s "$binary") bytes, stripped)"
file "$binary" 2>/dev/null || true
