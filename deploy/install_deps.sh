#!/usr/bin/env bash
# Installs every Debian 12 package swarmsim needs that is not installed yet.
# Safe to re-run: it does nothing when all packages are present. Run as root.
set -euo pipefail

packages=(
  build-essential cmake git pkg-config
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools default-jre-headless
  libbox2d-dev libeigen3-dev libspdlog-dev catch2 libyaml-cpp-dev
  libcli11-dev nlohmann-json3-dev
  python3 python3-numpy python3-matplotlib python3-yaml
  iproute2 procps
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "install_deps: all ${#packages[@]} packages present"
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
echo "install_deps: done"
