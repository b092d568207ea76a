#!/usr/bin/env bash
# ctest fixture for the `slurm` tests: start the local Slurm of slurm/local.sh unless it already
# runs, and at cleanup stop it only if this fixture started it.
#   slurm_fixture.sh start|stop SOURCE_DIR MARKER_FILE
# Fails (never skips) with the reason when Slurm cannot run here: not root, slurm-wlm or munge
# missing (`make deps` installs them), or a daemon that does not come up.
set -uo pipefail
what=$1 src=$2 marker=$3
local_sh=("$src/slurm/local.sh")
# The daemons need root: as another user, go through passwordless sudo (as `make deps` does).
if [[ $(id -u) != 0 ]] && command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  local_sh=(sudo -n "$src/slurm/local.sh")
fi
case $what in
  start)
    mkdir -p "$(dirname "$marker")"   # ctest may run this before any test made test-work/
    rm -f "$marker"
    if "${local_sh[@]}" status >/dev/null 2>&1; then
      echo "slurm fixture: reusing the running local Slurm"
      exit 0
    fi
    if ! "${local_sh[@]}" start; then
      echo "slurm fixture: FAILED: the slurm tests need a local Slurm: run them as root on a" \
           "machine with slurm-wlm and munge (make deps); see the error above" >&2
      exit 1
    fi
    touch "$marker" || { "${local_sh[@]}" stop; exit 1; }
    ;;
  stop)
    if [[ -e $marker ]]; then
      "${local_sh[@]}" stop
      rm -f "$marker"
    else
      echo "slurm fixture: leaving the local Slurm running (it was running before the tests)"
    fi
    ;;
  *) echo "usage: $0 start|stop SOURCE_DIR MARKER" >&2; exit 2 ;;
esac
