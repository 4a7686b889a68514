#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite through CTest.
# Multi-process tests start and stop their own processes; this script cleans shared memory left
# by Fast DDS afterwards.
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install_deps.sh
deploy/build.sh
status=0
(cd build && ctest --output-on-failure -j"$(nproc)") || status=$?
if command -v fastdds >/dev/null 2>&1; then fastdds shm clean >/dev/null 2>&1 || true; fi
exit "$status"
