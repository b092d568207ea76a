#!/bin/bash
# Data-parallel D3P training under Slurm: one `d3p train` process per task, across nodes.
#
#   sbatch slurm/train.sbatch                       (edit the variables below first)
#   sbatch --nodes=4 --ntasks-per-node=8 slurm/train.sbatch
#   D3P_CONFIG=configs/tiny.yaml D3P_DATA=all.h5 D3P_RUN=runs/a sbatch slurm/train.sbatch
#
# `d3p train` finds its rank, world size and rendezvous host (the first node of the job) in
# SLURM_PROCID / SLURM_STEP_NUM_TASKS / SLURM_STEP_NODELIST; the batch size in the config is
# per task (global batch = batch x tasks). Rank 0 writes the run folder: it must be on a file
# system every node sees. The same config runs on one task or many (docs/cluster.md).
#
# Preemption and time limits: the job is requeueable. 120 s before the time limit Slurm sends
# SIGUSR1 to this script (--signal=B:USR1@120), which requeues the job; on requeue (or
# preemption, or `scontrol requeue JOBID`) Slurm stops the tasks with SIGTERM, `d3p train` saves
# a checkpoint, and the job's next run continues from RUN/checkpoint.pt with --resume.
#
#SBATCH --job-name=d3p-train
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=2
#SBATCH --cpus-per-task=1
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --signal=B:USR1@120
#SBATCH --open-mode=append
#SBATCH --output=d3p-train-%j.log
# GPU clusters: one task per GPU, e.g.
##SBATCH --gpus-per-task=1
set -euo pipefail

# ---- what users edit (or pass in the environment) ----
D3P=${D3P:-d3p}                          # the d3p binary (a path on every node)
CONFIG=${D3P_CONFIG:-configs/tiny.yaml}  # training config (docs/train.md)
DATA=${D3P_DATA:-all.h5}                 # the dataset (e.g. from slurm/ingest_array.sbatch)
RUN=${D3P_RUN:-runs/d3p-$SLURM_JOB_ID}   # run folder; keep it fixed across requeues
EXTRA=${D3P_TRAIN_ARGS:-}                # more flags, e.g. "--steps 100000 --device cuda"
# ------------------------------------------------------

# Requeue ourselves when the time limit nears (SIGUSR1 from --signal above).
trap 'echo "d3p-train: time limit near, requeueing job $SLURM_JOB_ID"; scontrol requeue "$SLURM_JOB_ID"' USR1

resume=()
if [[ -f $RUN/checkpoint.pt ]]; then
  resume=(--resume)
  echo "d3p-train: restart ${SLURM_RESTART_COUNT:-0}: resuming from $RUN/checkpoint.pt"
fi
echo "d3p-train: job $SLURM_JOB_ID, $SLURM_NTASKS tasks on $SLURM_JOB_NODELIST"
# srun in the background so that the trap can run while it trains; `wait` returns early on a
# trapped signal, so wait until srun has really finished, then exit with its status.
# shellcheck disable=SC2086
srun --kill-on-bad-exit=1 "$D3P" train --config "$CONFIG" --data "$DATA" --out "$RUN" \
  "${resume[@]}" $EXTRA &
pid=$!
wait "$pid" || true
while kill -0 "$pid" 2>/dev/null; do wait "$pid" || true; done
wait "$pid"
