#!/usr/bin/env bash
# Installs every Debian 12 package swarmsim needs that is not installed yet.
# Safe to re-run: it does nothing when all packages are present. Run as root.
set -euo pipefail

packages=(
  build-essential cmake git pkg-config
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  libbox2d-dev libeigen3-dev libspdlog-dev catch2 libyaml-cpp-dev
  libcli11-dev nlohmann-json3-dev libboost-dev libzstd-dev
  g++-arm-linux-gnueabihf g++-aarch64-linux-gnu qemu-user file
  python3 python3-numpy python3-matplotlib python3-yaml
  iproute2 procps openssl libssl-dev
  libcpp-httplib-dev chromium nodejs
  slurm-wlm munge parallel
)

# The tests' node packages (package.json: playwright-core, which drives Debian's chromium in the
# viewer's browser tests), into the project's own node_modules (not committed).
install_node_packages() {
  local root
  root=$(cd "$(dirname "$0")/.." && pwd)
  # Debian's nodejs comes without npm; a Node.js from elsewhere (NodeSource) has its own.
  if ! command -v npm >/dev/null 2>&1; then
    [[ $(id -u) -eq 0 ]] || { echo "install_deps: need root to install npm" >&2; return 1; }
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends npm
  fi
  if (cd "$root" && node -e 'const p = require("./package.json");
      for (const d of Object.keys({...p.dependencies, ...p.devDependencies})) require.resolve(d + "/package.json");' \
      2>/dev/null); then
    echo "install_deps: node packages present"
  else
    echo "install_deps: npm install in $root"
    (cd "$root" && npm install --no-audit --no-fund)
  fi
  # The MCAP reference reader of tests/world_server/recording/test_recording.cpp: @mcap/core and fzstd at
  # the versions of tests/mcap_reader/package-lock.json, into tests/mcap_reader/node_modules.
  local reader="$root/tests/mcap_reader"
  if [[ -f $reader/node_modules/@mcap/core/package.json && -f $reader/node_modules/fzstd/package.json ]]; then
    echo "install_deps: the MCAP reader's node packages present"
  else
    echo "install_deps: npm ci in $reader"
    (cd "$reader" && npm ci --no-audit --no-fund)
  fi
}

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "install_deps: all ${#packages[@]} packages present"
  install_node_packages
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
if [[ $(id -u) -ne 0 ]]; then
  echo "install_deps: need root to install packages (try: sudo $0)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
install_node_packages
echo "install_deps: done"
