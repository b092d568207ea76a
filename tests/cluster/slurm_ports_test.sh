#!/usr/bin/env bash
# slurm/local.sh when its ports are taken (another slurmctld on the machine, issue 21): an
# explicit D3P_SLURM_PORT that is in use is refused saying exactly that, before any daemon starts;
# the default pair moves to a free one (the message says which). Needs root like local.sh.
#   slurm_ports_test.sh SOURCE_DIR WORK_DIR
set -uo pipefail
src=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
# A listener on a free port pair P, P+1 (bound to 0, then reported), standing in for another Slurm.
/usr/bin/python3 - > port.txt <<'PY' &
import socket, sys, time
for p in range(7101, 7999, 2):
    try:
        a = socket.socket(); a.bind(("0.0.0.0", p)); a.listen()
        b = socket.socket(); b.bind(("0.0.0.0", p + 1)); b.listen()
    except OSError:
        continue
    print(p, flush=True)
    time.sleep(60)
    sys.exit(0)
sys.exit(1)
PY
listener=$!
trap 'kill $listener 2>/dev/null' EXIT
for _ in $(seq 50); do [ -s port.txt ] && break; sleep 0.1; done
port=$(cat port.txt)
[ -n "$port" ] || { echo "FAILED: no free port pair for the listener"; exit 1; }

D3P_SLURM_STATE=$work/state D3P_SLURM_PORT=$port timeout 30 bash "$src/slurm/local.sh" start \
  > out.txt 2> err.txt
rc=$?
fail=0
[ $rc -eq 1 ] || { echo "FAILED: local.sh start on a taken port exited $rc"; fail=1; }
grep -q "error: port $port or $((port + 1)) (D3P_SLURM_PORT) is in use by another process" err.txt ||
  { echo "FAILED: the taken port is not named:"; cat err.txt; fail=1; }
[ ! -e "$work/state/munged.pid" ] || { echo "FAILED: a daemon was started"; fail=1; }
[ $fail -eq 0 ] && echo "slurm ports: 1 passed, 0 failed"
exit $fail
