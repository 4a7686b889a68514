# Shell functions that the benchmark scripts share (tools/bench_mass_kill.sh,
# tools/bench_hosts.sh); sourced, not run.

# The tick in run directory $1's status file (-1 before the run).
tick_of() {
  local s
  s=$(cat "$1/status.json" 2>/dev/null) || { echo -1; return; }
  [[ $s == *'"running"'* || $s == *'"finished"'* ]] || { echo -1; return; }
  s=${s#*\"tick\":}
  echo "${s%%[,\}]*}"
}

# Fills the global array pid_of (robot id -> pid) with the robot agents that launch $1 started
# (its children whose command line has `--id K`; a prefix such as nsenter has exec'd them).
find_agents() {
  local p id
  declare -gA pid_of=()
  for p in $(pgrep -P "$1" -f robot_agent); do
    id=$(tr '\0' ' ' <"/proc/$p/cmdline" 2>/dev/null | sed -nE 's/.*--id ([0-9]+) .*/\1/p')
    [[ -n $id ]] && pid_of[$id]=$p
  done
}

# $2 robot ids of 0..$1-1, chosen by seed $3 (the same for the same seed), ascending, on one line.
pick_robots() {
  seq 0 $(($1 - 1)) | shuf -n "$2" --random-source=<(yes "$3") | sort -n | tr '\n' ' '
}
