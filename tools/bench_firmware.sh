#!/usr/bin/env bash
# Ticks/s of a lockstep `swarm launch` of N agents with 0, 1 and 3 of them on robot_firmware
# through robot_gateway (the relay hop's cost), host build and, where present, the armhf
# build under qemu-arm. Prints one line per configuration (median of REPEAT launches).
#   tools/bench_firmware.sh [BUILD_DIR] [ARMHF_BUILD_DIR]
# Environment: AGENTS (10), DURATION (60 s simulated), REPEAT (3), DOMAIN (57).
set -euo pipefail
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$src/build}
armhf=${2:-$src/build-armhf}
agents=${AGENTS:-10}
duration=${DURATION:-60}
repeat=${REPEAT:-3}
domain=${DOMAIN:-57}
tmp=$(mktemp -d /tmp/swarm-bench-firmware-XXXXXX)
trap 'rm -rf "$tmp"' EXIT
printf 'seed: 11\nduration_s: %s\nrobots: {count: %s, placement: {radius_m: 1.2}}\narena: {shape: circle, radius_m: 2}\n' \
  "$duration" "$agents" >"$tmp/bench.yaml"

# One configuration: firmware command ("" for none) and how many robots use it.
bench() {
  local label=$1 firmware=$2 count=$3 figures=()
  for ((i = 0; i < repeat; i++)); do
    local args=()
    for ((k = 0; k < count; k++)); do args+=(--firmware "$k=$firmware"); done
    rm -rf "$tmp/run"
    if ! "$build/bin/swarm" launch "$tmp/bench.yaml" --domain "$domain" --out "$tmp/run" \
        "${args[@]}" >/dev/null 2>"$tmp/err"; then
      echo "bench_firmware: $label: launch failed:" >&2
      cat "$tmp/err" >&2
      return 1
    fi
    figures+=("$(python3 -c '
import json, sys
s = json.load(open(sys.argv[1]))
print("%.0f %d" % (s["ticks"] / (s["wall_time_s"] - s["time_to_first_tick_s"]), s["missed_commands"]))
' "$tmp/run/summary.json")")
  done
  python3 - "$label" "${figures[@]}" <<'PY'
import sys
label, runs = sys.argv[1], [tuple(map(int, f.split())) for f in sys.argv[2:]]
ticks = sorted(r[0] for r in runs)
print(f"{label:<44} {ticks[len(ticks)//2]:>6} ticks/s  ({', '.join(str(r[0]) for r in runs)}); "
      f"missed commands {max(r[1] for r in runs)}")
PY
}

echo "firmware benchmark: $agents agents, lockstep, ${duration} s simulated, median of $repeat"
bench "0 on firmware" "" 0
bench "1 on firmware (host build)" "$build/bin/robot_firmware" 1
bench "3 on firmware (host build)" "$build/bin/robot_firmware" 3
if command -v qemu-arm >/dev/null && [[ -x $armhf/bin/robot_firmware ]]; then
  q="qemu-arm -L /usr/arm-linux-gnueabihf $armhf/bin/robot_firmware"
  bench "1 on firmware (armhf under qemu-arm)" "$q" 1
  bench "3 on firmware (armhf under qemu-arm)" "$q" 3
else
  echo "armhf under qemu: skipped (needs qemu-arm and $armhf/bin/robot_firmware: deploy/build_firmware.sh armhf)"
fi
