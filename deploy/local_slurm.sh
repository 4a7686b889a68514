#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for trying and testing `swarm experiment --emit
# slurm`: munged, slurmctld and slurmd of Debian's slurm-wlm and munge packages, run as root
# with every file (configuration, munge key and socket, state, spool, logs, pid files) in one
# directory of our own. Nothing system-wide is changed; the packages' own services are not used.
#
#   deploy/local_slurm.sh start [DIR]   start the three daemons (DIR default: /tmp/swarm-slurm)
#                                       and wait until the node takes jobs; prints the
#                                       `export SLURM_CONF=...` that sbatch, squeue... need
#   deploy/local_slurm.sh stop [DIR]    cancel the cluster's jobs, stop the daemons this script
#                                       started (by the pids it recorded) and remove DIR
#   deploy/local_slurm.sh status [DIR]  print the daemons' pids and sinfo
#   deploy/local_slurm.sh check         exit 0 when Slurm can start here, else 77 and why
#
# Exit codes: 0 done; 77 Slurm cannot run here (not root, packages missing: the reason is
# printed); 1 anything else (the daemons' logs are printed).
set -euo pipefail

cmd=${1:-}
dir=$(realpath -m "${2:-${SWARM_SLURM_DIR:-/tmp/swarm-slurm}}")  # the daemons need it absolute
daemons=(munged slurmctld slurmd)

usage() {
  echo "usage: $0 start|stop|status [DIR] | check" >&2
  exit 2
}

cannot() {
  echo "local_slurm: cannot start Slurm here: $*" >&2
  exit 77
}

pid_of() {  # the recorded pid of daemon $1, when that process still runs that program
  local f="$dir/$1.pid" pid
  [[ -f $f ]] || return 1
  pid=$(<"$f")
  [[ -n $pid && -d /proc/$pid ]] || return 1
  grep -q "$1" "/proc/$pid/cmdline" 2>/dev/null || return 1
  echo "$pid"
}

free_port() {  # the first TCP port from $1 on that nothing listens on
  local p=$1
  while ss -Htln "sport = :$p" | grep -q .; do p=$((p + 1)); done
  echo "$p"
}

ours() {  # DIR was made by this script (so stop and start may empty it)
  [[ -f $dir/.local_slurm ]]
}

refuse_foreign() {
  if [[ -e $dir ]] && ! ours && [[ -n $(ls -A "$dir" 2>/dev/null) ]]; then
    echo "local_slurm: $dir exists and was not made by $0: not touching it" >&2
    exit 1
  fi
}

show_logs() {
  for d in "${daemons[@]}"; do
    [[ -f $dir/$d.log ]] && { echo "--- $dir/$d.log (last lines)"; tail -n 15 "$dir/$d.log"; }
  done >&2
}

stop() {
  [[ -d $dir ]] || { echo "local_slurm: nothing to stop in $dir"; return 0; }
  refuse_foreign
  if [[ -f $dir/slurm.conf ]] && pid_of slurmctld >/dev/null; then
    # Jobs first, so that no slurmstepd outlives its slurmd.
    SLURM_CONF=$dir/slurm.conf scancel --full --quiet --user="$(id -un)" 2>/dev/null || true
    for _ in $(seq 50); do
      [[ -z $(SLURM_CONF=$dir/slurm.conf squeue -h -t R,CG,PD 2>/dev/null) ]] && break
      sleep 0.2
    done
  fi
  for d in slurmd slurmctld munged; do
    local pid
    pid=$(pid_of "$d") || continue
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do [[ -d /proc/$pid ]] || break; sleep 0.1; done
    if [[ -d /proc/$pid ]]; then
      echo "local_slurm: $d (pid $pid) ignored SIGTERM for 5 s: SIGKILL" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  done
  rm -rf "$dir"
  echo "local_slurm: stopped, $dir removed"
}

check() {
  [[ $(id -u) -eq 0 ]] || cannot "needs root (slurmd runs jobs as their users)"
  for p in munged slurmctld slurmd sbatch squeue sinfo scancel ss flock; do
    command -v "$p" >/dev/null || [[ -x /usr/sbin/$p ]] ||
      cannot "$p not found (deploy/install_deps.sh installs slurm-wlm and munge)"
  done
}

start() {
  check
  export PATH=$PATH:/usr/sbin
  if pid_of slurmctld >/dev/null; then
    echo "local_slurm: already running in $dir"
    echo "export SLURM_CONF=$dir/slurm.conf"
    return 0
  fi
  # Clusters started at the same time (two test runs) must not pick the same free ports: one
  # start at a time, until its daemons listen. The daemons do not inherit the lock (9>&-).
  exec 9>"${TMPDIR:-/tmp}/swarm-local-slurm.lock"
  flock 9
  refuse_foreign
  rm -rf "$dir"
  mkdir -p "$dir"/{state,spool}
  : >"$dir/.local_slurm"
  chmod 0700 "$dir"
  local node host ctld_port slurmd_port cpus memory
  node=$(hostname -s)
  cpus=$(nproc)
  memory=$(awk '/MemTotal/ {print int($2 / 1024 / 2)}' /proc/meminfo)  # half, in MB
  ctld_port=$(free_port 16817)
  slurmd_port=$(free_port $((ctld_port + 1)))

  # munge: a key of our own, a socket of our own.
  dd if=/dev/urandom of="$dir/munge.key" bs=1 count=1024 status=none
  chmod 0400 "$dir/munge.key"
  setsid munged --foreground --force --socket="$dir/munge.socket" --key-file="$dir/munge.key" \
    --pid-file="$dir/munged.pidfile" --log-file="$dir/munged.log" \
    --seed-file="$dir/munged.seed" </dev/null >>"$dir/munged.log" 2>&1 9>&- &
  echo $! >"$dir/munged.pid"
  for _ in $(seq 50); do [[ -S $dir/munge.socket ]] && break; sleep 0.1; done
  [[ -S $dir/munge.socket ]] || { show_logs; stop >/dev/null; echo "local_slurm: munged did not start" >&2; exit 1; }

  cat >"$dir/slurm.conf" <<EOF
# Written by deploy/local_slurm.sh: one node, this machine, everything under $dir.
ClusterName=swarmsim-local
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge.socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pidfile
SlurmdPidFile=$dir/slurmd.pidfile
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
PlugStackConfig=$dir/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=600
KillWait=5
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=local Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
  : >"$dir/plugstack.conf"

  setsid slurmctld -D -i -f "$dir/slurm.conf" </dev/null >>"$dir/slurmctld.log" 2>&1 9>&- &
  echo $! >"$dir/slurmctld.pid"
  setsid slurmd -D -f "$dir/slurm.conf" -N "$node" </dev/null >>"$dir/slurmd.log" 2>&1 9>&- &
  echo $! >"$dir/slurmd.pid"

  export SLURM_CONF=$dir/slurm.conf
  for _ in $(seq 150); do
    local state
    state=$(sinfo -h -n "$node" -o %T 2>/dev/null || true)
    if [[ $state == idle* || $state == mixed* || $state == allocated* ]]; then
      echo "local_slurm: node $node ($cpus CPUs) up; controller on port $ctld_port; pids" \
        "munged $(<"$dir/munged.pid") slurmctld $(<"$dir/slurmctld.pid")" \
        "slurmd $(<"$dir/slurmd.pid")"
      echo "export SLURM_CONF=$dir/slurm.conf"
      exec 9>&-
      return 0
    fi
    for d in "${daemons[@]}"; do
      pid_of "$d" >/dev/null || { show_logs; stop >/dev/null; echo "local_slurm: $d exited" >&2; exit 1; }
    done
    sleep 0.2
  done
  show_logs
  stop >/dev/null
  echo "local_slurm: the node did not come up in 30 s" >&2
  exit 1
}

status() {
  for d in "${daemons[@]}"; do
    if pid=$(pid_of "$d"); then echo "$d: pid $pid"; else echo "$d: not running"; fi
  done
  [[ -f $dir/slurm.conf ]] && SLURM_CONF=$dir/slurm.conf sinfo || true
}

case $cmd in
  start) start ;;
  stop) stop ;;
  status) status ;;
  check) check && echo "local_slurm: Slurm can start here" ;;
  *) usage ;;
esac
