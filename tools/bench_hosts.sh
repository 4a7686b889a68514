#!/usr/bin/env bash
# Hundreds of agents over several hosts on this machine (issue 27): makes HOSTS network
# namespaces, each with a /dev/shm of its own (a mount namespace with a tmpfs, as
# test_launch_hosts does), joined by veth pairs to a bridge in a namespace of its own, with
# `tc netem delay DELAY_MS loss LOSS%` on every host's end when DELAY_MS or LOSS is set (the
# script stops if the kernel has no netem then); spreads AGENTS agents of
# scenarios/bench/random_walk.yaml evenly over the hosts (the world server and the comm bridge on
# host 0), runs `swarm launch --hosts`, and prints the time to the first tick, ticks/s once
# running, missed commands and the agents' peak memory. With KILL > 0, KILL agents (chosen over
# all hosts by SEED) are SIGKILLed together at tick AT, and the run must lose exactly those
# robots. With PARITY=1 (and KILL=0) the run's trajectory hash must equal `swarm run`'s.
# Needs root (namespaces). Exit 0 when every check held.
#   sudo tools/bench_hosts.sh [BUILD_DIR]
# Environment: HOSTS (4), AGENTS (1000), KILL (0), AT (100), DURATION (30 s simulated),
# DOMAIN (19), SEED (1), DELAY_MS, LOSS, DEADLINE_S (the world's clock.step_deadline_s, default
# the scenario's), LAUNCH_ARGS (more words for `swarm launch`, e.g. "--lease 10"), PARITY,
# KEEP (set: keep the run directory).
set -uo pipefail
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$src/build}
hosts=${HOSTS:-4}
agents=${AGENTS:-1000}
kill_n=${KILL:-0}
at=${AT:-100}
duration=${DURATION:-30}
domain=${DOMAIN:-19}
seed=${SEED:-1}
scenario=$src/scenarios/bench/random_walk.yaml

if ((EUID != 0)); then
  echo "bench_hosts: needs root (it makes network and mount namespaces)" >&2
  exit 2
fi
if ((hosts < 1 || agents < hosts)); then
  echo "bench_hosts: HOSTS must be at least 1 and AGENTS at least HOSTS" >&2
  exit 2
fi

tag=swbh$$
dir=/run/$tag
tmp=$(mktemp -d /tmp/swarm-bench-hosts-XXXXXX)
ns() { echo "${tag}h$1"; }
cleanup() {
  for ((h = 0; h < hosts; h++)); do
    umount "$dir/h$h.mnt" 2>/dev/null
    ip netns del "$(ns "$h")" 2>/dev/null
  done
  ip netns del "${tag}sw" 2>/dev/null
  umount "$dir" 2>/dev/null
  rm -rf "$dir"
  if [[ -n ${KEEP:-} ]]; then echo "run kept in $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() {
  echo "bench_hosts: $*" >&2
  exit 1
}

# The hosts: a switch namespace with a bridge; per host a network namespace with a veth pair to
# the bridge, and a mount namespace (bound to a file on a private mount) with its own /dev/shm.
mkdir -p "$dir" && mount --bind "$dir" "$dir" && mount --make-private "$dir" || fail "cannot make $dir"
ip netns add "${tag}sw" && ip -n "${tag}sw" link add br0 type bridge &&
  ip -n "${tag}sw" link set br0 up || fail "cannot make the switch (a bridge in a namespace)"
netem=""
if [[ -n ${DELAY_MS:-}${LOSS:-} ]]; then netem="netem delay ${DELAY_MS:-0}ms loss ${LOSS:-0}%"; fi
for ((h = 0; h < hosts; h++)); do
  n=$(ns "$h")
  ip netns add "$n" && ip -n "$n" link set lo up &&
    touch "$dir/h$h.mnt" &&
    unshare --mount="$dir/h$h.mnt" --propagation private mount -t tmpfs -o size=8g tmpfs /dev/shm &&
    ip link add "${tag}v$h" type veth peer name "${tag}p$h" &&
    ip link set "${tag}v$h" netns "$n" && ip -n "$n" link set "${tag}v$h" name eth0 &&
    ip link set "${tag}p$h" netns "${tag}sw" && ip -n "${tag}sw" link set "${tag}p$h" master br0 &&
    ip -n "${tag}sw" link set "${tag}p$h" up &&
    ip -n "$n" addr add "10.214.0.$((h + 1))/24" dev eth0 && ip -n "$n" link set eth0 up ||
    fail "cannot make host $h"
  if [[ -n $netem ]]; then
    tc -n "$n" qdisc add dev eth0 root $netem || fail "no netem in this kernel ($(uname -r)): run without DELAY_MS and LOSS"
  fi
done

# The inventory: robots split into HOSTS even ranges, world and bridge on host 0.
inventory=$tmp/hosts.yaml
{
  echo "world: h0"
  echo "hosts:"
  for ((h = 0; h < hosts; h++)); do
    first=$((h * agents / hosts)) last=$(((h + 1) * agents / hosts - 1))
    echo "  - name: h$h"
    echo "    address: 10.214.0.$((h + 1))"
    echo "    reach: {prefix: \"nsenter --net=/run/netns/$(ns "$h") --mount=$dir/h$h.mnt --\"}"
    echo "    robots: \"$first-$last\""
  done
} >"$inventory"

sets=(--set "robots.count=$agents" --set "duration_s=$duration")
[[ -n ${DEADLINE_S:-} ]] && sets+=(--set "clock.step_deadline_s=$DEADLINE_S")

# tick_of, find_agents, pick_robots
source "$src/tools/bench_common.sh"

echo "bench_hosts: $agents agents over $hosts hosts (${netem:-no netem}), $duration s simulated," \
  "domain $domain, seed $seed, kill $kill_n at tick $at, launch args '${LAUNCH_ARGS:-}'; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
out=$tmp/run
start=$EPOCHREALTIME
"$build/bin/swarm" launch "$scenario" --hosts "$inventory" "${sets[@]}" --seed "$seed" \
  --domain "$domain" --out "$out" ${LAUNCH_ARGS:-} >"$tmp/launch.out" 2>&1 &
launch=$!
killed=""
if ((kill_n > 0)); then
  while kill -0 "$launch" 2>/dev/null && (($(tick_of "$out") < 0)); do sleep 0.2; done
  kill -0 "$launch" 2>/dev/null || { tail -5 "$tmp/launch.out" >&2; fail "the launch ended before its first tick"; }
  find_agents "$launch"
  killed=$(pick_robots "$agents" "$kill_n" "$seed")
  victims=()
  for k in $killed; do [[ -n ${pid_of[$k]:-} ]] && victims+=("${pid_of[$k]}"); done
  ((${#victims[@]} == kill_n)) || fail "found ${#victims[@]} of the $kill_n agents to kill"
  while kill -0 "$launch" 2>/dev/null && (($(tick_of "$out") < at)); do sleep 0.05; done
  killed_at=$(tick_of "$out")
  kill -9 "${victims[@]}" 2>/dev/null
  echo "killed $kill_n agents at tick $killed_at"
fi
wait "$launch"
rc=$?
wall=$(bc <<<"$EPOCHREALTIME - $start")
if ((rc != 0)) || [[ ! -f $out/summary.json ]]; then
  tail -5 "$tmp/launch.out" >&2
  KEEP=1
  fail "the launch exited $rc after $wall s; logs kept"
fi
python3 - "$out" "$killed" <<'EOF' || { KEEP=1; fail "checks failed"; }
import json, sys
out, killed = sys.argv[1], sorted(int(k) for k in sys.argv[2].split())
s = json.load(open(out + "/summary.json"))
l = json.load(open(out + "/launch.json"))
rss = [p["max_rss_kib"] / 1024 for n, p in l["processes"].items() if n.startswith("robot_agent_")]
first = s["time_to_first_tick_s"]
running = max(1e-9, s["wall_time_s"] - first)
print(f"joined: all {len(rss)} agents, first tick at {first:.1f} s; {s['ticks']} ticks at "
      f"{s['ticks'] / running:.1f} ticks/s; missed commands {s['missed_commands']}; agent peak RSS "
      f"mean {sum(rss) / len(rss):.1f} MiB, largest {max(rss):.1f} MiB; trajectory_hash {s['trajectory_hash']}")
lost = sorted(s.get("robots_lost", []))
ok = True
if killed:
    false_lost = sorted(set(lost) - set(killed))
    not_lost = sorted(set(killed) - set(lost))
    print(f"lost {len(lost)} robots: {len(killed) - len(not_lost)} of the {len(killed)} killed, "
          f"{len(false_lost)} never killed{' ' + str(false_lost) if false_lost else ''}")
    ok = not false_lost and not not_lost
elif lost:
    print(f"lost {len(lost)} robots with none killed: {lost}")
    ok = False
sys.exit(0 if ok else 1)
EOF
if [[ -n ${PARITY:-} ]] && ((kill_n == 0)); then
  "$build/bin/swarm" run "$scenario" "${sets[@]}" --seed "$seed" --out "$tmp/run_in_process" >/dev/null 2>&1 ||
    fail "swarm run failed"
  hash_of() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["trajectory_hash"])' "$1/summary.json"; }
  a=$(hash_of "$out") b=$(hash_of "$tmp/run_in_process")
  [[ $a == "$b" ]] || { KEEP=1; fail "parity: swarm launch $a, swarm run $b"; }
  echo "parity: swarm launch == swarm run ($a)"
fi
echo "launch wall time $wall s; load $(cut -d' ' -f1-3 /proc/loadavg)"
