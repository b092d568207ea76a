"""d3p view of a training run folder in headless Chromium: the test writes log.jsonl itself and
appends to it while the page is open; every logged key gets a curve, the curves follow the file
(a half-written last line waits for its end), and a rewritten log starts over.
Usage: run_live_test.py D3P WORK"""
import json
import os
import sys
import time

from viewlib import Server, browser, check, wait_for

d3p, work = sys.argv[1], sys.argv[2]
run = work + "/run"
os.makedirs(run, exist_ok=True)
with open(run + "/config.yaml", "w") as fh:
    fh.write("preset: tiny\nsteps: 100\n")


def row(step):
    r = {"step": step, "loss": 2.0 / step, "diffusion": 1.5 / step, "lr": 1e-4 * step,
         "step_s": 0.05}
    if step % 5 == 0:
        r["val_loss"] = 3.0 / step
    return json.dumps(r) + "\n"


with open(run + "/log.jsonl", "w") as fh:
    fh.write("".join(row(s) for s in range(1, 6)))
srv = Server(d3p, run)
drv = browser()
try:
    def state():
        return drv.execute_script(
            "const o = {rows: document.getElementById('run-rows').textContent, charts: {}};"
            "for (const c of document.querySelectorAll('.chart[data-key]'))"
            "  o.charts[c.dataset.key] = [c.dataset.points, c.dataset.lastX, c.dataset.lastValues];"
            "return o;")

    def wait_rows(n):
        wait_for(drv, "document.getElementById('run-rows') && "
                      "document.getElementById('run-rows').textContent === '%d'" % n,
                 what="%d logged rows" % n)

    drv.get(srv.url + "/")
    wait_rows(5)
    s = state()
    check(sorted(s["charts"]) == ["diffusion", "loss", "lr", "step_s", "val_loss"],
          "curves %r" % sorted(s["charts"]))
    check(s["charts"]["loss"][:2] == ["5", "5"], "loss curve %r" % s["charts"]["loss"])
    check(s["charts"]["val_loss"][:2] == ["1", "5"], "val curve %r" % s["charts"]["val_loss"])
    cfg = drv.find_element("id", "config").text
    check("preset: tiny" in cfg, "config shown: %r" % cfg)
    # Training goes on: three more rows, the last one written in two halves.
    with open(run + "/log.jsonl", "a") as fh:
        fh.write(row(6) + row(7))
        half = row(8)
        fh.write(half[:10])
    wait_rows(7)
    time.sleep(1.5)
    check(state()["rows"] == "7", "a half-written line was read")
    with open(run + "/log.jsonl", "a") as fh:
        fh.write(half[10:])
    wait_rows(8)
    s = state()
    check(s["charts"]["loss"][1] == "8", "loss curve ends at step %r" % s["charts"]["loss"][1])
    check(abs(json.loads(s["charts"]["loss"][2])[0] - 2.0 / 8) < 1e-12, "last loss %r" % s["charts"]["loss"])
    check(abs(json.loads(s["charts"]["lr"][2])[0] - 8e-4) < 1e-12, "last lr %r" % s["charts"]["lr"])
    drv.save_screenshot(work + "/run.png")
    # A new run rewrites the log: the page starts over.
    with open(run + "/log.jsonl", "w") as fh:
        fh.write(row(1) + row(2))
    wait_rows(2)
    check(state()["charts"]["loss"][1] == "2", "after the rewrite: %r" % state()["charts"]["loss"])
finally:
    drv.quit()
rc, _ = srv.stop()
check(rc == 0, "exit status %d" % rc)
print("run live test: passed")
