"""d3p view under issue 33's attacks: slow clients (slowloris) holding every worker, FIFOs named
like the files the viewer reads, files and folders swapped for symlinks out of the item between
its check and its read, and foreign Host headers on a loopback address other than 127.0.0.1.
Every case writes its own hostile input; the timeouts are hang guards, not speed assertions.
Usage: hardening_test.py D3P WORK [slowloris|fifos|swap|host ...] (default: all)"""
import json
import os
import socket
import subprocess
import sys
import threading
import time

from viewlib import Server, check, fail

d3p, work = sys.argv[1], sys.argv[2]
SECRET = b"SECRET-OUTSIDE-THE-ITEM"
outside = work + "/outside"
os.makedirs(outside)
with open(outside + "/secret.txt", "wb") as fh:
    fh.write(SECRET)
with open(outside + "/episode0_seed0_success.png", "wb") as fh:
    fh.write(SECRET)


data = work + "/x.h5"
subprocess.run([d3p, "synth", "-o", data, "--episodes", "2", "--image-size", "16"], check=True,
               stdout=subprocess.DEVNULL)


def get(srv, path):
    """GET with a hang guard: no answer within 20 s is a failure, not a traceback."""
    try:
        return srv.get(path, timeout=20)
    except OSError as e:
        fail("%s: no answer within 20 s (%r): the server hangs" % (path, e))


def connect(srv):
    host, port = srv.url[len("http://"):].split(":")
    return socket.create_connection((host, int(port)), timeout=30)


# ---------------- slowloris: 16 connections trickling a header line a second
def slowloris():
    srv = Server(d3p, data)
    stop_trickle = threading.Event()
    closed_after = {}


    def trickle(i):
        s = connect(srv)
        t0 = time.monotonic()
        try:
            s.sendall(b"GET /api/info HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            while not stop_trickle.wait(1.0) and time.monotonic() - t0 < 40:
                s.sendall(b"X-Slow-%d: %d\r\n" % (i, int(time.monotonic() - t0)))
            s.settimeout(20)
            while s.recv(4096):  # the server must close a request that is never whole
                pass
        except OSError:
            pass
        closed_after[i] = time.monotonic() - t0
        s.close()


    slow = [threading.Thread(target=trickle, args=(i,), daemon=True) for i in range(16)]
    for t in slow:
        t.start()
    time.sleep(3)  # every slow client has sent its request line and a few headers
    t = time.monotonic()
    try:
        st, _, body = srv.get("/api/episodes", timeout=20)
    except OSError as e:
        st, body = None, repr(e).encode()
    check(st == 200, "a normal request while 16 slow clients trickle: %s %r" % (st, body[:200]))
    print("normal request answered in %.2f s while 16 slow clients trickled" % (time.monotonic() - t))
    # The slow connections are closed by the server (a deadline from their first byte), not kept.
    for th in slow:
        th.join(timeout=40)
    check(len(closed_after) == 16 and max(closed_after.values()) < 35,
          "slow connections closed after %r s" % sorted(closed_after.values()))
    print("slow connections closed after %.1f..%.1f s" % (min(closed_after.values()),
                                                          max(closed_after.values())))
    # A keep-alive client pipelining two requests in one write gets both answers.
    s = connect(srv)
    s.sendall(b"GET /api/lint HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
              b"GET /api/episodes HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n")
    buf = b""
    while True:
        chunk = s.recv(65536)
        if not chunk:
            break
        buf += chunk
    s.close()
    check(buf.count(b"HTTP/1.1 200") == 2, "pipelined requests: %r" % buf[:300])
    rc, _ = srv.stop()
    check(rc == 0, "exit status %d after SIGINT" % rc)


# ---------------- FIFOs where the viewer reads files
def fifos():
    study = work + "/study"
    os.makedirs(study + "/cells/a")
    os.makedirs(study + "/cells/b")
    with open(study + "/study.yaml", "w") as fh:
        fh.write("name: s\n")
    os.mkfifo(study + "/cells/a/cell.json")
    with open(study + "/cells/b/cell.json", "w") as fh:
        fh.write('{"id": "b", "eval": {}}')
    srv = Server(d3p, study)
    st, _, body = get(srv, "/api/info")
    check(st == 200, "study with a FIFO cell.json: HTTP %d %r" % (st, body[:200]))
    cells = {c["id"]: c for c in json.loads(body)["cells"]}
    check(cells["b"]["status"] == "done", "cell b: %r" % cells["b"])
    check(cells["a"]["status"] == "refused" and "cells/a/cell.json" in cells["a"]["error"]
          and "FIFO" in cells["a"]["error"], "FIFO cell.json: %r" % cells["a"])
    os.mkfifo(study + "/report.png")
    st, _, body = get(srv, "/api/info")
    check(st == 200 and json.loads(body)["has_report_png"] is False,
          "a FIFO report.png is offered to the page: %d %r" % (st, body[:200]))
    st, _, body = get(srv, "/api/study/report.png")
    check(st == 403 and b"report.png" in body and b"FIFO" in body, "FIFO report.png: %d %r" % (st, body))
    srv.stop()
    os.remove(study + "/study.yaml")
    os.mkfifo(study + "/study.yaml")
    srv = Server(d3p, study)
    st, _, body = get(srv, "/api/info")
    check(st == 403 and b"study.yaml" in body and b"FIFO" in body, "FIFO study.yaml: %d %r" % (st, body))
    srv.stop()
    run = work + "/run"
    os.makedirs(run)
    os.mkfifo(run + "/log.jsonl")
    os.mkfifo(run + "/config.yaml")
    srv = Server(d3p, run)
    for path, name in (("/api/run/log?since=0", b"log.jsonl"), ("/api/info", b"config.yaml")):
        st, _, body = get(srv, path)
        check(st == 403 and name in body and b"FIFO" in body, "FIFO %s: %d %r" % (name, st, body))
    srv.stop()


# ---------------- files and folders swapped for symlinks out of the item while it serves them
def swap():
    study = work + "/swap"
    os.makedirs(study + "/cells/c")
    with open(study + "/study.yaml", "w") as fh:
        fh.write("name: s\n")
    INSIDE = b"\x89PNG-INSIDE"
    with open(study + "/report.png", "wb") as fh:
        fh.write(INSIDE)
    with open(study + "/cells/c/episode0_seed0_success.png", "wb") as fh:
        fh.write(INSIDE)
    # Placed before the request: a symlink inside the item leading out is refused.
    os.symlink(outside + "/episode0_seed0_success.png", study + "/cells/c/episode1_seed0_success.png")
    srv = Server(d3p, study)
    st, _, body = srv.get("/api/strip/cells/c/episode1_seed0_success.png")
    check(st == 403 and SECRET not in body, "strip linking out: %d %r" % (st, body))
    stop_swap = threading.Event()


    def swap_file():  # report.png: a regular file, then a symlink to the secret, and back
        while not stop_swap.is_set():
            with open(study + "/r.tmp", "wb") as fh:
                fh.write(INSIDE)
            os.replace(study + "/r.tmp", study + "/report.png")
            os.symlink(outside + "/secret.txt", study + "/l.tmp")
            os.replace(study + "/l.tmp", study + "/report.png")


    def swap_dir():  # cells/c: the folder, then a symlink to a folder outside, and back
        while not stop_swap.is_set():
            os.rename(study + "/cells/c", study + "/cells/c.real")
            os.symlink(outside, study + "/cells/c")
            os.remove(study + "/cells/c")
            os.rename(study + "/cells/c.real", study + "/cells/c")


    swappers = [threading.Thread(target=f, daemon=True) for f in (swap_file, swap_dir)]
    for th in swappers:
        th.start()
    seen = {}
    t0 = time.monotonic()
    while time.monotonic() - t0 < 6:
        for path in ("/api/study/report.png", "/api/strip/cells/c/episode0_seed0_success.png"):
            st, _, body = srv.get(path)
            check(SECRET not in body, "%s served the file outside the item (HTTP %d)" % (path, st))
            check(st in (200, 403, 404), "%s: HTTP %d %r" % (path, st, body[:200]))
            check(st != 200 or body == INSIDE, "%s: %r" % (path, body[:100]))
            seen[(path, st)] = seen.get((path, st), 0) + 1
    stop_swap.set()
    for th in swappers:
        th.join()
    print("swap race: %r" % sorted(seen.items()))
    check(srv.alive(), "server died")
    srv.stop()


# ---------------- --host 127.0.0.2 (loopback, not 127.0.0.1) checks the Host header too
def host():
    srv = Server(d3p, data, "--host", "127.0.0.2")
    check(srv.url.startswith("http://127.0.0.2:"), "url %s" % srv.url)
    port = srv.url.rsplit(":", 1)[1]
    for host, want in (("evil.example", 403), ("evil.example:" + port, 403),
                       ("127.0.0.2.evil.example:" + port, 403), ("127.0.0.2:" + port, 200),
                       ("localhost:" + port, 200)):
        st, _, body = srv.get("/api/info", {"Host": host})
        check(st == want, "--host 127.0.0.2, Host %s: HTTP %d, expected %d" % (host, st, want))
    srv.stop()


for name in sys.argv[3:] or ["slowloris", "fifos", "swap", "host"]:
    globals()[name]()
print("hardening test: passed")
