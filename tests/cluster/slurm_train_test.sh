#!/usr/bin/env bash
# Training through the real local Slurm (slurm/local.sh, started by the ctest fixture), tiny
# preset on a small synthetic dataset:
#   2task:   `srun -n 2 d3p train` as one job step: both ranks join (launcher slurm, world 2),
#            rank 0 logs every step and ends at the requested step count.
#   requeue: slurm/train.sbatch (2 tasks) is requeued (`scontrol requeue`) after its first
#            checkpoint; the tasks get SIGTERM and save, the job runs again, the script adds
#            --resume, the run continues from the saved step and ends at the requested step
#            count with one log row per step (none lost, none repeated).
#   slurm_train_test.sh 2task|requeue D3P SOURCE_DIR WORKDIR
set -uo pipefail
mode=$1 d3p=$2 src=$3 work=$4
eval "$("$src/slurm/local.sh" env)"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAILED: $*"; for f in "$work"/*.log; do echo "== $f"; tail -40 "$f"; done; exit 1; }
source "$src/tests/cluster/slurm_lib.sh"  # queued, wait_gone
# log_steps RUN: the step of every row of RUN/log.jsonl, space-separated
log_steps() {
  /usr/bin/python3 -c "import json, sys
print(' '.join(str(json.loads(l)['step']) for l in open(sys.argv[1] + '/log.jsonl') if l.strip()))" "$1"
}

"$d3p" synth -o data.h5 --episodes 2 --image-size 64 --seed 3 >/dev/null || fail "synth"
common=(--data "$work/data.h5" --batch-size 2 --set log_every=1 --set val_every=1000
        --set warmup_steps=1)

case $mode in
  2task)
    steps=4
    job=$(sbatch --parsable --chdir="$work" -n 2 -o "$work/train-2task-%j.log" \
          --wrap "srun --kill-on-bad-exit=1 '$d3p' train --config '$src/configs/tiny.yaml' \
                  --out '$work/run' --steps $steps ${common[*]}") || fail "sbatch"
    wait_gone "$job" 150
    state=$(scontrol show job "$job" | grep -oE 'JobState=[A-Z_]+')
    [[ $state == JobState=COMPLETED ]] || fail "job $job ended $state"
    grep -q "data-parallel: 2 ranks (slurm" train-2task-"$job".log ||
      fail "the two tasks did not train as 2 slurm ranks"
    got=$(log_steps run)
    [[ $got == "1 2 3 4" ]] || fail "log steps '$got', expected '1 2 3 4'"
    echo "slurm 2-task training: 2 ranks, steps $got"
    ;;
  requeue)
    steps=40
    job=$(D3P=$d3p D3P_CONFIG=$src/configs/tiny.yaml D3P_DATA=$work/data.h5 D3P_RUN=$work/run \
          D3P_TRAIN_ARGS="--steps $steps --batch-size 2 --set log_every=1 --set val_every=1000 \
                          --set warmup_steps=1 --set checkpoint_every=5" \
          sbatch --parsable --chdir="$work" -o "$work/train-requeue-%j.log" \
          "$src/slurm/train.sbatch") || fail "sbatch"
    for _ in $(seq 600); do
      [[ -f run/checkpoint.pt ]] && break
      queued "$job" || fail "job $job ended before a checkpoint"
      sleep 0.2
    done
    [[ -f run/checkpoint.pt ]] || { scancel "$job"; fail "no checkpoint after 120 s"; }
    scontrol requeue "$job" || fail "scontrol requeue"
    # Slurm holds a requeued job about 2 minutes (Reason=BeginTime); release it in 2 s. Not
    # at once: a launch within the second of the requeue is refused ("Job credential
    # revoked") and the task ends for good, exit 1.
    for _ in $(seq 100); do
      squeue -h -j "$job" -o %T 2>/dev/null | grep -q PENDING && break
      sleep 0.2
    done
    scontrol update jobid="$job" starttime=now+2 || fail "scontrol update starttime"
    wait_gone "$job" 240
    log=train-requeue-$job.log
    state=$(scontrol show job "$job" | grep -oE 'JobState=[A-Z_]+')
    [[ $state == JobState=COMPLETED ]] || fail "job $job ended $state"
    grep -q "restart 1: resuming from $work/run/checkpoint.pt" "$log" ||
      fail "the requeued run did not resume"
    saved=$(sed -n '1,/resuming from/p' "$log" | grep -oE 'checkpoint [^ ]+ at step [0-9]+' |
            tail -1 | grep -oE '[0-9]+$')
    [[ -n $saved && $saved -ge 5 && $saved -lt $steps ]] ||
      fail "no checkpoint step before the requeue (got '$saved')"
    # the second run trained only the remaining steps (steps_done counts this run's)
    grep -q "^$work/run: $((steps - saved)) steps, loss" "$log" ||
      fail "the resumed run did not train steps $((saved + 1))..$steps only"
    got=$(log_steps run)
    want=$(seq -s ' ' 1 $steps)
    [[ $got == "$want" ]] || fail "log steps '$got', expected 1..$steps once each"
    echo "slurm requeue: saved at step $saved before the requeue, resumed, ended at step $steps"
    ;;
  *) echo "usage: $0 2task|requeue D3P SOURCE_DIR WORKDIR" >&2; exit 2 ;;
esac
