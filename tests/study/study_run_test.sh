#!/usr/bin/env bash
# `d3p study` end to end on a two-cell study (tiny D3P and tiny DP*, push_button, 3 demos at
# 32 px, 40 training steps, 2 eval episodes per init with 2 sampling steps):
#   - bad study files fail with one line `error: FILE: KEY: ...`;
#   - a cell stopped by SIGTERM mid-training leaves a checkpoint and no cell.json, and the next
#     `study run` resumes it from that step (log rows once each, "resuming" in its log);
#   - `study run --jobs 2` finishes both cells; rerunning runs nothing; deleting one cell.json
#     reruns that cell alone; another study into the same DIR is refused;
#   - `study report --json` fields are checked against scipy (Wilson, exact McNemar).
#   study_run_test.sh D3P WORKDIR
set -uo pipefail
d3p=$1 work=$2
py=/usr/bin/python3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAILED: $*"; for f in "$work"/out/cells/*/cell.log; do echo "== $f"; tail -20 "$f"; done; exit 1; }

cat > two.yaml <<'EOF'
name: two_cell
systems:
  - {name: d3p, label: D3P, preset: tiny}
  - {name: dp_star, label: "DP*", preset: tiny_dp_star}
tasks: [push_button]
train_seeds: [0]
demos: [3]
demo_noise: {push_button: 0.02}
image_size: 32
train: {steps: 40, batch_size: 4, log_every: 5, checkpoint_every: 5, val_every: 1000,
        warmup_steps: 2, lr: 1.0e-3}
eval: {episodes: 2, seed: 1000, init: [fixed, random], sampling_steps: 2}
EOF

# ---- strict validation: one line naming the file and the key
expect_error() {  # expect_error PATTERN YAML_SED_EXPR
  sed "$2" two.yaml > bad.yaml
  out=$("$d3p" study run bad.yaml -o bad 2>&1); rc=$?
  [[ $rc == 1 ]] || fail "bad study ($2): exit $rc, expected 1"
  [[ $(printf '%s\n' "$out" | wc -l) == 1 ]] || fail "bad study ($2): not one line: $out"
  [[ $out == error:*bad.yaml*"$1"* ]] || fail "bad study ($2): '$out' lacks '$1'"
}
expect_error "systems[1].preset: unknown preset 'nope'" 's/tiny_dp_star/nope/'
expect_error "tasks[0]: unknown task 'lift'" 's/\[push_button\]/[lift]/'
expect_error "eval.colour: unknown key" 's/episodes: 2,/colour: 2,/'
expect_error "unknown key" 's/^demos:/demoz:/'
expect_error "lr" 's/lr: 1.0e-3/lr: fast/'
expect_error "image_size" 's/image_size: 32/image_size: 40/'
expect_error "demo_noise.push_button: must be in 0..0.05 m" 's/push_button: 0.02/push_button: 0.5/'
expect_error "demo_noise.lift: not one of the study's tasks" 's/{push_button: 0.02}/{lift: 0.01}/'
[[ ! -e bad ]] || fail "a refused study created its folder"
echo "validation: ok"

# ---- a cell stopped mid-training (SIGTERM, as a Slurm requeue) keeps its checkpoint
mkdir -p out && cp two.yaml out/study.yaml
"$d3p" study cell out --index 0 --threads 1 > cell0.log 2>&1 &
pid=$!
ck() { compgen -G "out/runs/push_button_n3_s0_*/run/checkpoint.pt"; }
for _ in $(seq 600); do ck >/dev/null && break; kill -0 $pid 2>/dev/null || break; sleep 0.1; done
ck >/dev/null || fail "no checkpoint from cell 0: $(tail -5 cell0.log)"
# demo_noise: the cached demos are DART demos, named for it, with the noise in their provenance
demo=out/demos/push_button_n3_s0_noise20mm.h5
[[ -f $demo ]] || fail "no $demo: $(ls out/demos)"
HDF5_PLUGIN_PATH=$(dirname "$d3p")/../hdf5-plugins $py -c "
import h5py, json, sys
p = json.loads(h5py.File(sys.argv[1], 'r')['meta/provenance'][0])
assert p['options']['noise_m'] == 0.02, p['options']
" "$demo" || fail "provenance of $demo"
"$d3p" study report out --json > running.json || fail "report while a cell runs"
kill -TERM $pid
wait $pid; rc=$?
[[ $rc == 130 ]] || fail "cell 0 after SIGTERM: exit $rc, expected 130: $(tail -5 cell0.log)"
[[ ! -f out/cells/d3p-push_button-n3-s0/cell.json ]] || fail "a stopped cell wrote cell.json"
stopped=$(grep -o 'checkpoint.pt at step [0-9]*' cell0.log | tail -1)
echo "stopped cell 0: $stopped"
"$d3p" study report out --json > progress.json || fail "report of an unfinished study"
$py - <<'EOF' || fail "progress of the unfinished study"
import json
p = json.load(open("progress.json"))["progress"]
assert p["cells"] == 2 and p["done"] == 0, p
assert p["summary"].startswith("0/2 cells done"), p
r = json.load(open("running.json"))["progress"]
assert r["running_cells"] == ["d3p-push_button-n3-s0"], r
assert r["summary"] == "0/2 cells done, 1 running", r
EOF

# ---- `study run` stopped by SIGTERM with a cell still pending: the running cell saves, the run
# exits 130 at once (it used to wait for the pending cells forever), and a stop is no FAILED
"$d3p" study run two.yaml -o out --jobs 1 --threads 1 > run0.txt 2> run0.err &
pid=$!
for _ in $(seq 600); do
  grep -q "resuming" out/cells/d3p-push_button-n3-s0/cell.log 2>/dev/null && break
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
kill -TERM $pid
for _ in $(seq 300); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
if kill -0 $pid 2>/dev/null; then
  kill -KILL $pid
  fail "study run still running 30 s after SIGTERM: $(cat run0.err)"
fi
wait $pid; rc=$?
[[ $rc == 130 ]] || fail "study run after SIGTERM: exit $rc, expected 130: $(cat run0.err)"
if [[ ! -f out/cells/d3p-push_button-n3-s0/cell.json ]]; then
  grep -q "stopped d3p-push_button-n3-s0" run0.err || fail "no 'stopped' line: $(cat run0.err)"
  ! grep -q FAILED run0.err || fail "a stopped cell reads as FAILED: $(cat run0.err)"
fi
! grep -q "start dp_star" run0.err || fail "a stopped run started a pending cell: $(cat run0.err)"
echo "stopped run: ok"

# ---- plan: the grid without running it; with -o, each cell's state (cell 0 stopped mid-way)
"$d3p" study plan two.yaml -o out --json > plan0.json || fail "study plan -o out"
"$d3p" study plan two.yaml > plan_text.txt || fail "study plan (text)"
grep -q "2 cells, 2 trainings (80 steps in all), 1 demo file, 8 eval episodes" plan_text.txt ||
  fail "plan text: $(cat plan_text.txt)"
$py - <<'EOF' || fail "plan0.json"
import json, re
p = json.load(open("plan0.json"))
assert (p["cells"], p["trainings"], p["train_steps"], p["demo_files"], p["eval_episodes"]) == \
    (2, 2, 80, 1, 8), p
c0, c1 = p["cell_list"]
assert (c0["id"], c1["id"]) == ("d3p-push_button-n3-s0", "dp_star-push_button-n3-s0"), p
assert c0["demo_file"].endswith("/out/demos/push_button_n3_s0_noise20mm.h5"), c0
assert c0["eval"] == {"horizon": 4, "aggregation": "authors", "branches": "auto",
                      "sampling_steps": 2}, c0
if c0["state"] == "started":  # the stopped cell: a checkpoint, its log's last step
    m = re.fullmatch(r"trained (\d+)/40 steps", c0["detail"])
    assert m and 5 <= int(m.group(1)) < 40, c0
else:
    assert c0["state"] == "done", c0
assert c1["state"] == "to run" and "detail" not in c1, c1
EOF
echo "plan: ok"

# ---- run: resumes cell 0, runs cell 1, reports
"$d3p" study run two.yaml -o out --jobs 2 --threads 1 > run1.txt 2> run1.err || fail "study run: $(cat run1.err)"
grep -q "2/2 cells done" run1.txt || fail "report after run: $(cat run1.txt)"
grep -q "resuming" out/cells/d3p-push_button-n3-s0/cell.log || fail "cell 0 did not resume"
$py - <<'EOF' || fail "cell 0 log after resume"
import json
run = json.load(open("out/cells/d3p-push_button-n3-s0/cell.json"))["train_dir"]
steps = [json.loads(l)["step"] for l in open(run + "/run/log.jsonl") if l.strip()]
assert steps == list(range(5, 41, 5)), steps
EOF
for c in out/cells/*/cell.json; do [[ -f $c ]] || fail "missing $c"; done
echo "run + resume: ok"
# plan names the very run folders and demo file the cells used, and their counts
"$d3p" study plan two.yaml -o out --json > plan1.json || fail "study plan after run"
$py - <<'EOF' || fail "plan1.json"
import json
for c in json.load(open("plan1.json"))["cell_list"]:
    j = json.load(open(f"out/cells/{c['id']}/cell.json"))
    assert c["state"] == "done", c
    assert c["train_dir"] == j["train_dir"] and c["demo_file"] == j["demo_file"], (c, j)
    want = ", ".join(f"{m} {e['successes']}/{e['episodes']}" for m, e in j["eval"].items())
    assert c["detail"] == want, (c["detail"], want)
EOF

# ---- a finished study reruns nothing; a deleted cell.json reruns that cell alone
before=$(stat -c %Y out/cells/*/cell.json | tr '\n' ' ')
"$d3p" study run two.yaml -o out --threads 1 > run2.txt 2> run2.err || fail "second run: $(cat run2.err)"
grep -q "2 done, 0 to run" run2.err || fail "second run ran cells: $(cat run2.err)"
[[ $(stat -c %Y out/cells/*/cell.json | tr '\n' ' ') == "$before" ]] || fail "cell.json rewritten"
# ... and finds its training under the name an older d3p gave it: a config without the keys
# added since hashes differently, but reads back as the same training (no retraining).
tdir=$($py -c "import json; print(json.load(open('out/cells/dp_star-push_button-n3-s0/cell.json'))['train_dir'])")
old_dir=${tdir%_*}_00000000deadbeef
mv "$tdir" "$old_dir"
grep -v "^lstm_" "$old_dir/run/config.yaml" > cfg.tmp && mv cfg.tmp "$old_dir/run/config.yaml"
rm out/cells/dp_star-push_button-n3-s0/cell.json out/cells/dp_star-push_button-n3-s0/cell.log
"$d3p" study run two.yaml -o out --threads 1 > run3.txt 2> run3.err || fail "third run: $(cat run3.err)"
grep -q "1 done, 1 to run" run3.err || fail "third run: $(cat run3.err)"
grep -q "start dp_star-push_button" run3.err || fail "cell 1 did not rerun"
! grep -q "start d3p-push_button" run3.err || fail "cell 0 reran"
! grep -q "train: tiny_dp_star" out/cells/dp_star-push_button-n3-s0/cell.log ||
  fail "the older run was trained again: $(cat out/cells/dp_star-push_button-n3-s0/cell.log)"
[[ ! -e $tdir ]] || fail "a second run folder $tdir next to $old_dir"
grep -q "_00000000deadbeef" out/cells/dp_star-push_button-n3-s0/cell.json || fail "cell.json names another run"
echo "skip finished cells, reuse an older d3p's run: ok"

# ---- the same study with other comments and layout is the same study (nothing reruns) ...
{ echo "# a comment added after the study began"; sed 's/^demos: \[3\]/demos:   [ 3 ]/' two.yaml; } > edited.yaml
"$d3p" study run edited.yaml -o out --threads 1 > run4.txt 2> run4.err || fail "edited comments: $(cat run4.err)"
grep -q "2 done, 0 to run" run4.err || fail "edited comments: $(cat run4.err)"
cmp -s edited.yaml out/study.yaml || fail "the folder did not keep the newest text"
# ---- ... but another study into the same folder is refused
sed 's/name: two_cell/name: other/' two.yaml > other.yaml
out=$("$d3p" study run other.yaml -o out 2>&1); rc=$?
[[ $rc == 1 && $out == error:*"holds a different study"* ]] || fail "other study: $rc $out"

# ---- the report: JSON fields against scipy; CSV, Markdown, PNG
"$d3p" study report out --json > report.json || fail "report --json"
$py - <<'EOF' || fail "report.json"
import json, math
from scipy.stats import binomtest
r = json.load(open("report.json"))
assert r["study"] == "two_cell" and r["progress"]["done"] == 2 and r["progress"]["running"] == 0
assert [s["name"] for s in r["systems"]] == ["d3p", "dp_star"]
assert r["tasks"] == ["push_button"] and r["inits"] == ["fixed", "random"]
cells = {}
for sid in ["d3p", "dp_star"]:
    cells[sid] = json.load(open(f"out/cells/{sid}-push_button-n3-s0/cell.json"))
for s in r["systems"]:
    c = cells[s["name"]]
    assert c["train"]["steps"] == 40 and c["train"]["seconds"] > 0
    assert c["mean_query_ms"] > 0 and s["mean_query_ms"] > 0 and s["train_seconds"] > 0
    # what the eval ran, resolved against the bundle: h rows of the l-row chunk, the study's K
    ep = c["eval_policy"]
    assert (ep["horizon"], ep["sampling_steps"], ep["aggregation"]) == (4, 2, "authors"), ep
    assert ep["branches"] == {"d3p": "dual", "dp_star": "fused"}[s["name"]], ep
    assert ep["chunk"] >= ep["horizon"], ep
    for row in s["results"]:
        e = c["eval"][row["init"]]
        assert e["seeds"] == [1000, 1001], e["seeds"]
        assert row["episodes"] == 2 and row["successes"] == sum(e["success"])
        k, n = row["successes"], row["episodes"]
        ci = binomtest(k, n).proportion_ci(method="wilson")
        assert abs(row["ci95"][0] - ci.low) < 1e-9 and abs(row["ci95"][1] - ci.high) < 1e-9
        assert abs(e["ci95"][0] - ci.low) < 1e-9
    rates = [x["success_rate"] for x in s["results"] if x["init"] == "fixed"]
    assert abs(s["mean"]["fixed"] - sum(rates) / len(rates)) < 1e-12
(p,) = r["pairs"]
b = c_ = 0
for init in ["fixed", "random"]:
    for sa, sb in zip(cells["d3p"]["eval"][init]["success"], cells["dp_star"]["eval"][init]["success"]):
        b += sa and not sb
        c_ += sb and not sa
assert (p["a"], p["b"], p["a_only"], p["b_only"], p["episodes"]) == ("d3p", "dp_star", b, c_, 4), p
want = binomtest(b, b + c_, 0.5).pvalue if b + c_ else 1.0
assert abs(p["p_value"] - want) < 1e-12, (p, want)
png = open(r["png"], "rb").read(8)
assert png == b"\x89PNG\r\n\x1a\n", png
print("report:", [(s["label"], [x["successes"] for x in s["results"]]) for s in r["systems"]],
      "McNemar p", p["p_value"])
EOF
"$d3p" study report out --csv > report.csv || fail "report --csv"
[[ $(grep -c '^cell_group,' report.csv) == 4 && $(grep -c '^pair,' report.csv) == 1 ]] ||
  fail "report.csv rows: $(cat report.csv)"
"$d3p" study report out --md | grep -q '^| D3P' || fail "report --md"
echo "study end to end: ok"

# ---- systems that differ only in eval options share one training run
cat > shared.yaml <<'EOF2'
name: shared
systems:
  - {name: d3p, preset: tiny}
  - {name: rp_aggr, label: "rp. Aggr.", preset: tiny, eval: {aggregation: lowest_loss}}
tasks: [push_button]
train_seeds: [0]
demos: [3]
image_size: 32
train: {steps: 6, batch_size: 2, val_every: 1000, warmup_steps: 1}
eval: {episodes: 1, init: [fixed], sampling_steps: 2}
EOF2
"$d3p" study run shared.yaml -o shared --jobs 2 --threads 1 > shared.txt 2> shared.err ||
  fail "shared study: $(cat shared.err)"
[[ $(ls shared/runs | grep -vc '\.lock$') == 1 ]] || fail "shared runs: $(ls shared/runs)"
grep -q "rp. Aggr." shared.txt || fail "shared report: $(cat shared.txt)"
echo "shared training: ok"
