"""d3p view of a real study folder and of its bundle in headless Chromium: a one-cell study
(`d3p study run`, tiny preset, 4 steps, 2 eval episodes) and `d3p sim eval --video --json` saved
into the bundle; the pages show the config, the evaluation table and the episode strips exactly
as the files say.
Usage: study_bundle_test.py D3P WORK"""
import glob
import json
import os
import subprocess
import sys

from viewlib import Server, browser, check, wait_for

d3p, work = sys.argv[1], sys.argv[2]
study = work + "/study"
with open(work + "/s.yaml", "w") as fh:
    fh.write("""name: view_one
systems:
  - {name: d3p, label: D3P, preset: tiny}
tasks: [push_button]
train_seeds: [0]
demos: [2]
image_size: 32
train: {steps: 4, batch_size: 2, log_every: 1, checkpoint_every: 4, val_every: 1000, warmup_steps: 1}
eval: {episodes: 2, seed: 1000, init: [fixed], sampling_steps: 2}
""")
if not os.path.exists(study + "/cells/d3p-push_button-n2-s0/cell.json"):
    subprocess.run([d3p, "study", "run", work + "/s.yaml", "-o", study, "--jobs", "1",
                    "--threads", "1"], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
cell = json.load(open(study + "/cells/d3p-push_button-n2-s0/cell.json"))
bundle = glob.glob(study + "/runs/*/bundle")[0]
ev_path = bundle + "/eval_push_button.json"
if not os.path.exists(ev_path):
    out = subprocess.run([d3p, "sim", "eval", bundle, "--task", "push_button", "-n", "2",
                          "--steps", "2", "--threads", "1", "--json", "--video", bundle + "/video"],
                         check=True, capture_output=True, text=True).stdout
    with open(ev_path, "w") as fh:
        fh.write(out)
ev = json.load(open(ev_path))

drv = browser()
try:
    # ---- the study
    srv = Server(d3p, study)
    drv.get(srv.url + "/")
    rows = wait_for(drv, "document.querySelectorAll('#cells tbody tr').length && "
                         "[...document.querySelectorAll('#cells tbody tr')].map(r => [r.dataset.cell, "
                         "[...r.children].map(c => c.textContent), r.querySelectorAll('.strip span').length])",
                    what="cells table")
    check(len(rows) == 1 and rows[0][0] == cell["id"], "cells %r" % rows)
    texts, strip_len = rows[0][1], rows[0][2]
    fixed = cell["eval"]["fixed"]
    check(texts[1] == "D3P" and texts[2] == "push_button" and texts[5] == "done", "row %r" % texts)
    check(texts[10] == "%d / %d" % (fixed["successes"], fixed["episodes"]), "successes %r vs %r" % (texts[10], fixed))
    check(strip_len == len(fixed["success"]), "strip of %d episodes, cell has %d" % (strip_len, len(fixed["success"])))
    shown = drv.execute_script("return [...document.querySelectorAll('#cells .strip span')].map(s => s.dataset.success)")
    check(shown == [str(v).lower() for v in fixed["success"]], "strip %r vs %r" % (shown, fixed["success"]))
    check("name: view_one" in drv.find_element("id", "config").text, "study.yaml not shown")
    wait_for(drv, "[...document.images].some(i => i.src.endsWith('/api/study/report.png') && i.complete && i.naturalWidth > 100)",
             what="report.png")
    # the bundle's strips are found under runs/
    n = wait_for(drv, "document.querySelectorAll('#strips img').length", what="strips in the study")
    check(n == 2, "%d strips in the study" % n)
    drv.save_screenshot(work + "/study.png")
    srv.stop()

    # ---- the bundle
    srv = Server(d3p, bundle)
    drv.get(srv.url + "/")
    wait_for(drv, "document.querySelector('#evals tbody tr')", what="evaluation table")
    cells = drv.execute_script("return [...document.querySelectorAll('#evals tbody tr td')].map(c => c.textContent)")
    check(cells[0] == "eval_push_button.json" and cells[1] == "push_button" and cells[2] == ev["init"]
          and cells[3] == str(ev["episodes"]) and cells[4] == str(ev["successes"]), "eval row %r vs %r" % (cells, ev))
    imgs = wait_for(drv, "document.querySelectorAll('#strips img').length === 2 && "
                         "[...document.querySelectorAll('#strips img')].every(i => i.complete && i.naturalWidth > 0) && "
                         "[...document.querySelectorAll('#strips img')].map(i => [i.naturalWidth, i.naturalHeight])",
                    what="episode strips")
    files = sorted(glob.glob(bundle + "/video/*.png"))
    check(len(files) == 2, "sim eval wrote %r" % files)
    import cv2
    for f, (w, h) in zip(files, imgs):
        im = cv2.imread(f)
        check((w, h) == (im.shape[1], im.shape[0]), "%s shown as %dx%d" % (f, w, h))
    summary = drv.find_element("id", "summary").text
    b = json.load(open(bundle + "/bundle.json"))
    check(b["system"] in summary and "image_size" in summary, "bundle summary %r" % summary[:200])
    cfg = drv.find_element("id", "config").text
    check(cfg.strip() == open(bundle + "/config.yaml").read().strip(), "config.yaml shown differs")
    drv.save_screenshot(work + "/bundle.png")
    srv.stop()
finally:
    drv.quit()
print("study and bundle test: passed")
