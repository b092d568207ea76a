# Shell helpers shared by the tests that submit to the local Slurm (source after defining
# fail MESSAGE, which prints the test's logs and exits 1).

# wait_gone JOB SECONDS: returns once JOB has left the queue; cancels it and fails after SECONDS.
wait_gone() {
  local i
  for i in $(seq $(($2 * 5))); do
    [[ -z $(squeue -h -j "$1" 2>/dev/null) ]] && return 0
    sleep 0.2
  done
  scancel "$1"
  fail "job $1 still queued or running after $2 s"
}
