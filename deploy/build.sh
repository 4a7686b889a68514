#!/usr/bin/env bash
# Configures and builds swarmsim into build/ (Release with debug info). Usage: deploy/build.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j"$(nproc)"
