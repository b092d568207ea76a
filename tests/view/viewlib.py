"""Helpers of the d3p view tests: start `d3p view PATH --port 0`, read its URL, headless
Chromium through Selenium (Debian's chromium + chromium-driver + python3-selenium)."""
import atexit
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request

CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"


def fail(msg):
    print("FAILED: " + msg, flush=True)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


class Server:
    """`d3p view PATH --port 0` as a child; .url is http://127.0.0.1:PORT (no slash; another
    127/8 address with --host)."""

    def __init__(self, d3p, path, *extra):
        self.proc = subprocess.Popen([d3p, "view", path, "--port", "0", *extra],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.t0 = time.monotonic()
        atexit.register(self.kill)  # a failing test leaves no server behind
        line = self.proc.stdout.readline()
        self.startup_s = time.monotonic() - self.t0
        m = re.match(r"d3p view: serving (.*) at (http://127\.[0-9.]+:\d+)/ \(Ctrl-C to stop\)$",
                     line.rstrip("\n"))
        if not m:
            self.proc.kill()
            fail("d3p view printed %r, stderr %r" % (line, self.proc.stderr.read()))
        self.url = m.group(2)

    def get(self, path, headers=None, timeout=10):
        """(status, content type, body bytes) of GET path."""
        req = urllib.request.Request(self.url + path, headers=headers or {})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return r.status, r.headers.get("Content-Type", ""), r.read()
        except urllib.error.HTTPError as e:
            return e.code, e.headers.get("Content-Type", ""), e.read()

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def alive(self):
        return self.proc.poll() is None

    def stop(self):
        """SIGINT, as Ctrl-C; returns (exit status, stdout rest)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            out, _ = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            fail("d3p view did not stop within 10 s of SIGINT")
        return self.proc.returncode, out


def browser():
    """Headless Chromium; fails (never skips) when it is not installed."""
    for f, pkg in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not os.path.exists(f):
            fail("%s is missing: install Debian's %s (run `make deps`)" % (f, pkg))
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        fail("python3-selenium is missing (run `make deps`)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1400,2000", "--force-color-profile=srgb"):
        opts.add_argument(a)
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)


def wait_for(driver, js, timeout=20, what="condition"):
    """Polls a JS expression until it is truthy; returns its value."""
    end = time.monotonic() + timeout
    last = None
    while time.monotonic() < end:
        try:
            last = driver.execute_script("return " + js)
        except Exception as e:  # page still loading
            last = e
        if last:
            return last
        time.sleep(0.05)
    fail("timed out waiting for %s (last %r)" % (what, last))
