#!/usr/bin/env bash
# Robots declared lost that were never killed (issue 14, defect 1): RUNS times, a `swarm launch`
# of AGENTS agents of scenarios/random_walk.yaml, KILL of them SIGKILLed together once the world
# is at tick AT; counts the robots in summary.json's robots_lost that were not killed (false
# losses, which must be 0), the world's own stalls it logged, the shared-memory locks that
# processes took over from dead holders, and the longest pause of the world's tick as its status
# file showed it (polled every 20 ms or so: on a loaded machine the poller's own delays count). Prints one line per run, then the totals with the load average.
#   tools/bench_mass_kill.sh [BUILD_DIR]
# Environment: RUNS (10), AGENTS (50), KILL (10), AT (150), DURATION (60 s simulated),
# DOMAIN (48), KEEP (set: keep the run directories).
set -uo pipefail
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${1:-$src/build}
runs=${RUNS:-10}
agents=${AGENTS:-50}
kill_n=${KILL:-10}
at=${AT:-150}
duration=${DURATION:-60}
domain=${DOMAIN:-48}
tmp=$(mktemp -d /tmp/swarm-bench-mass-kill-XXXXXX)
[[ -n ${KEEP:-} ]] && echo "runs kept in $tmp" || trap 'rm -rf "$tmp"' EXIT

# tick_of, find_agents, pick_robots
source "$src/tools/bench_common.sh"

now_us() { echo $((${EPOCHREALTIME/./})); }

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
total_false=0 runs_false=0 total_stalls=0 total_taken=0 failed=0 worst_gap_us=0
echo "mass kill: $runs runs, $agents agents, $kill_n killed at once at tick $at, domain $domain"
for ((i = 0; i < runs; i++)); do
  out=$tmp/run$i
  "$build/bin/swarm" launch "$src/scenarios/random_walk.yaml" --set "robots.count=$agents" \
    --set "duration_s=$duration" --seed $((100 + i)) --domain "$domain" --out "$out" \
    >"$tmp/launch$i.out" 2>&1 &
  launch=$!
  # Once the run is on, every agent runs: the launch's agents by robot id, and KILL of them,
  # chosen by the run's number (found before the tick, so that the kill comes at it).
  while kill -0 "$launch" 2>/dev/null && (($(tick_of "$out") < 0)); do sleep 0.05; done
  find_agents "$launch"
  killed=$(pick_robots "$agents" "$kill_n" "$i")
  victims=()
  for k in $killed; do [[ -n ${pid_of[$k]:-} ]] && victims+=("${pid_of[$k]}"); done
  while kill -0 "$launch" 2>/dev/null && (($(tick_of "$out") < at)); do sleep 0.02; done
  killed_at=$(tick_of "$out")
  ((${#victims[@]} == kill_n)) || echo "run $i: found ${#victims[@]} of the $kill_n agents to kill" >&2
  kill -9 "${victims[@]}" 2>/dev/null
  unset pid_of
  # The longest time the status file's tick stood still, until the run ends.
  last=-2 since=$(now_us) gap=0
  while kill -0 "$launch" 2>/dev/null; do
    t=$(tick_of "$out") now=$(now_us)
    if [[ $t != "$last" ]]; then last=$t since=$now; fi
    ((now - since > gap)) && gap=$((now - since))
    sleep 0.05
  done
  wait "$launch"
  rc=$?
  ((gap > worst_gap_us)) && worst_gap_us=$gap
  if ! lost=$(python3 -c 'import json,sys; print(" ".join(map(str, json.load(open(sys.argv[1]))["robots_lost"])))' \
    "$out/summary.json" 2>"$tmp/summary$i.err"); then
    echo "run $i: no summary.json ($(head -c 200 "$tmp/summary$i.err"))" >&2
    rc=99
  fi
  # Killed agents whose robots were not declared lost (the run must have noticed each).
  missed=$(comm -23 <(tr ' ' '\n' <<<"$killed" | grep . | sort) <(tr ' ' '\n' <<<"$lost" | grep . | sort) | wc -l)
  ((missed > 0)) && echo "run $i: $missed killed robots were not declared lost" >&2 && rc=98
  false_lost=$(comm -13 <(tr ' ' '\n' <<<"$killed" | grep . | sort) <(tr ' ' '\n' <<<"$lost" | grep . | sort) | wc -l)
  stalls=$(grep -c "stuck for\|was held up" "$out/logs/world_server.log" 2>/dev/null)
  taken=$(cat "$out"/logs/*.log 2>/dev/null | grep -c "took over a shared-memory lock")
  total_taken=$((total_taken + taken))
  ((rc != 0)) && failed=$((failed + 1))
  total_false=$((total_false + false_lost))
  ((false_lost > 0)) && runs_false=$((runs_false + 1))
  total_stalls=$((total_stalls + stalls))
  printf 'run %2d: exit %d, killed at tick %s [%s], lost %d, false losses %d, world stalls %d, locks taken over %d, longest tick pause %.1f s\n' \
    "$i" "$rc" "$killed_at" "${killed% }" "$(wc -w <<<"$lost")" "$false_lost" "$stalls" "$taken" "$(bc <<<"scale=1; $gap / 1000000")"
done
printf 'total: %d false losses in %d of %d runs (%d killed each); %d launches failed; %d world stalls logged; %d shared-memory locks of dead processes taken over; longest tick pause %.1f s; load average %s before, %s after (%d cores)\n' \
  "$total_false" "$runs_false" "$runs" "$kill_n" "$failed" "$total_stalls" "$total_taken" \
  "$(bc <<<"scale=1; $worst_gap_us / 1000000")" "$load_before" "$(cut -d' ' -f1-3 /proc/loadavg)" "$(nproc)"
((total_false == 0 && failed == 0))
