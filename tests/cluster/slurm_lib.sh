# Shell helpers shared by the tests that submit to the local Slurm (source after defining
# fail MESSAGE, which prints the test's logs and exits 1).

# queued JOB: true while JOB (a job, or an array and its tasks) is queued or running. It asks for
# the whole queue, not `squeue -j JOB`, which prints nothing both when JOB has left and when the
# controller did not answer; a query that fails is retried (up to about 10 s).
queued() {
  local queue i
  for i in $(seq 50); do
    if queue=$(squeue -h -r -o '%F %A' 2>/dev/null); then
      awk -v j="$1" '$1 == j || $2 == j { found = 1 } END { exit !found }' <<< "$queue"
      return
    fi
    sleep 0.2
  done
  fail "squeue did not answer for 10 s"
}

# wait_gone JOB SECONDS: returns once JOB has left the queue; cancels it and fails after SECONDS.
wait_gone() {
  local i
  for i in $(seq $(($2 * 5))); do
    queued "$1" || return 0
    sleep 0.2
  done
  scancel "$1"
  fail "job $1 still queued or running after $2 s"
}
