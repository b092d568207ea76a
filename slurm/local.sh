#!/bin/bash
# A real single-node Slurm on 127.0.0.1 for trying the job templates in slurm/ and for the tests.
#
#   slurm/local.sh start    start munged, slurmctld and slurmd (no-op when already running)
#   slurm/local.sh stop     stop them (no-op when not running); the state folder stays
#   slurm/local.sh status   exit 0 and print the node state when running, exit 3 when not
#   slurm/local.sh env      print `export SLURM_CONF=...` for `eval "$(slurm/local.sh env)"`
#
# Everything lives in one state folder it owns (D3P_SLURM_STATE, default /tmp/d3p-slurm): its
# own munge key, munge socket, slurm.conf, spool, logs and pid files. Nothing in /etc is touched,
# so it does not disturb a system Slurm or munge. Clients (sbatch, srun, squeue) find this
# cluster through SLURM_CONF (see `env`); jobs inherit it.
#
# Needs root (slurmd launches jobs as the submitting user; munged runs as the `munge` user) and
# Debian's slurm-wlm + munge (`make deps`). Ports: D3P_SLURM_PORT (slurmctld, default 6817) and
# the next one (slurmd); when the default pair is taken (another Slurm runs), the first free
# pair above it. Facts: /work/shared/reference/verified_here.md "Slurm".
set -euo pipefail

STATE=${D3P_SLURM_STATE:-/tmp/d3p-slurm}
PORT=${D3P_SLURM_PORT:-6817}
CONF=$STATE/etc/slurm.conf
SOCKET=$STATE/munge-run/munge.socket.2
NODE=$(hostname -s)

die() { echo "slurm/local.sh: error: $*" >&2; exit 1; }

alive() {  # alive PIDFILE: the process named in PIDFILE runs
  [[ -s $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null
}

running() {
  alive "$STATE/munged.pid" && alive "$STATE/slurmctld.pid" && alive "$STATE/slurmd.pid"
}

need_tools() {
  [[ $(id -u) == 0 ]] || die "needs root (slurmd and munged are system daemons): sudo $0 $*"
  local t
  for t in munged mungekey slurmctld slurmd sinfo scontrol; do
    command -v "$t" >/dev/null || PATH=$PATH:/usr/sbin command -v "$t" >/dev/null ||
      die "$t not found: install slurm-wlm and munge (make deps)"
  done
  id munge >/dev/null 2>&1 || die "no 'munge' user: install munge (make deps)"
}

write_conf() {
  local cpus
  cpus=$(nproc)
  mkdir -p "$STATE/etc" "$STATE/ctld" "$STATE/spool" "$STATE/log"
  cat > "$CONF.partial" <<EOF
# Written by slurm/local.sh: a single-node cluster on 127.0.0.1 (state in $STATE).
ClusterName=d3plocal
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
SlurmUser=root
SlurmdUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
JobRequeue=1
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/spool
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
PlugStackConfig=$STATE/etc/plugstack.conf
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=local Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
  mv "$CONF.partial" "$CONF"
  : > "$STATE/etc/plugstack.conf"
}

start_munge() {
  alive "$STATE/munged.pid" && return 0
  # munged wants its key folder private and its socket folder executable by every client
  mkdir -p "$STATE/munge" "$STATE/munge-run"
  chown munge:munge "$STATE/munge" "$STATE/munge-run"
  chmod 0700 "$STATE/munge"
  chmod 0755 "$STATE/munge-run"
  if [[ ! -s $STATE/munge/munge.key ]]; then
    runuser -u munge -- mungekey --create --keyfile="$STATE/munge/munge.key" --bits=1024 ||
      die "mungekey failed"
  fi
  runuser -u munge -- munged --socket="$SOCKET" --key-file="$STATE/munge/munge.key" \
    --pid-file="$STATE/munge/munged.pid" --log-file="$STATE/munge/munged.log" \
    --seed-file="$STATE/munge/munged.seed" ||
    die "munged did not start; see $STATE/munge/munged.log"
  local i
  for i in $(seq 50); do
    [[ -S $SOCKET && -s $STATE/munge/munged.pid ]] && break
    sleep 0.1
  done
  cp "$STATE/munge/munged.pid" "$STATE/munged.pid"
  alive "$STATE/munged.pid" || die "munged exited; see $STATE/munge/munged.log"
}

wait_idle() {
  local i state
  for i in $(seq 100); do
    state=$(SLURM_CONF=$CONF sinfo -h -n "$NODE" -o %T 2>/dev/null | head -1 || true)
    case $state in
      idle|mixed|allocated|completing) return 0 ;;
      down*|drain*) SLURM_CONF=$CONF scontrol update nodename="$NODE" state=resume 2>/dev/null || true ;;
    esac
    sleep 0.2
  done
  die "node $NODE not ready after 20 s (state '${state:-none}'); see $STATE/log/"
}

in_use() {  # in_use PORT: something listens on 127.0.0.1:PORT
  (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

# Another Slurm (the machine's own, or a second state folder) may hold the default ports: then
# its daemons would make ours exit at start. An explicit D3P_SLURM_PORT that is taken is an
# error saying so; the default moves to the first free pair above it.
pick_ports() {
  if ! in_use "$PORT" && ! in_use $((PORT + 1)); then return 0; fi
  if [[ -n ${D3P_SLURM_PORT:-} ]]; then
    die "port $PORT or $((PORT + 1)) (D3P_SLURM_PORT) is in use by another process (another" \
        "slurmctld or slurmd?): set D3P_SLURM_PORT to a free pair"
  fi
  local p
  for p in $(seq 6819 2 6999); do
    if ! in_use "$p" && ! in_use $((p + 1)); then
      echo "slurm/local.sh: ports $PORT-$((PORT + 1)) are in use (another Slurm?); using $p-$((p + 1))"
      PORT=$p
      return 0
    fi
  done
  die "ports 6817-7000 are all in use: set D3P_SLURM_PORT to a free pair"
}

cmd_start() {
  need_tools start
  if running; then
    echo "slurm/local.sh: already running (SLURM_CONF=$CONF)"
    return 0
  fi
  mkdir -p "$STATE"
  pick_ports
  write_conf
  start_munge
  export SLURM_CONF=$CONF
  if ! alive "$STATE/slurmctld.pid"; then
    slurmctld -f "$CONF" -i || die "slurmctld did not start; see $STATE/log/slurmctld.log"
  fi
  if ! alive "$STATE/slurmd.pid"; then
    slurmd -f "$CONF" || die "slurmd did not start; see $STATE/log/slurmd.log"
  fi
  local i
  for i in $(seq 50); do
    alive "$STATE/slurmctld.pid" && alive "$STATE/slurmd.pid" && break
    sleep 0.1
  done
  running || die "daemons exited at start; see $STATE/log/ and $STATE/munge/munged.log"
  wait_idle
  echo "slurm/local.sh: started node $NODE with $(nproc) CPUs (SLURM_CONF=$CONF)"
}

stop_one() {  # stop_one PIDFILE NAME
  alive "$1" || { rm -f "$1"; return 0; }
  local pid i
  pid=$(cat "$1")
  kill "$pid" 2>/dev/null || true
  for i in $(seq 100); do
    kill -0 "$pid" 2>/dev/null || { rm -f "$1"; return 0; }
    sleep 0.1
  done
  echo "slurm/local.sh: $2 ($pid) ignored SIGTERM for 10 s; killing it" >&2
  kill -9 "$pid" 2>/dev/null || true
  rm -f "$1"
}

cmd_stop() {
  if ! alive "$STATE/slurmd.pid" && ! alive "$STATE/slurmctld.pid" && ! alive "$STATE/munged.pid"; then
    echo "slurm/local.sh: not running"
    return 0
  fi
  stop_one "$STATE/slurmd.pid" slurmd
  stop_one "$STATE/slurmctld.pid" slurmctld
  stop_one "$STATE/munged.pid" munged
  echo "slurm/local.sh: stopped"
}

cmd_status() {
  if running; then
    echo "running: node $NODE $(SLURM_CONF=$CONF sinfo -h -n "$NODE" -o '%T, %c CPUs' 2>/dev/null | head -1) (SLURM_CONF=$CONF)"
    return 0
  fi
  local d
  for d in munged slurmctld slurmd; do
    alive "$STATE/$d.pid" && echo "$d: running" || echo "$d: stopped"
  done
  return 3
}

case ${1:-} in
  start) cmd_start ;;
  stop) cmd_stop ;;
  status) cmd_status ;;
  env) echo "export SLURM_CONF=$CONF" ;;
  *) echo "usage: $0 start|stop|status|env   (state in ${STATE})" >&2; exit 2 ;;
esac
