#!/bin/sh
# Runs one browser test of `swarm view` (view_browser_test.js MODE ...), or exits 77 (CTest:
# skipped) saying why when node, chromium or playwright-core is missing here.
# Usage: run_browser_test.sh MODE SWARM_BIN SOURCE_DIR OUT_DIR [--domain D]
mode=$1 swarm=$2 source=$3 out=$4
shift 4
if ! command -v node >/dev/null 2>&1; then
  echo "SKIPPED: node not found (deploy/install_deps.sh installs nodejs)"; exit 77
fi
if [ ! -x /usr/bin/chromium ]; then
  echo "SKIPPED: /usr/bin/chromium not found (deploy/install_deps.sh installs chromium)"; exit 77
fi
if [ ! -d "$source/node_modules/playwright-core" ]; then
  echo "SKIPPED: playwright-core not in $source/node_modules (deploy/install_deps.sh runs npm install)"; exit 77
fi
exec node "$source/tests/view/view_browser_test.js" "$mode" --swarm "$swarm" --source "$source" --out "$out" "$@"
