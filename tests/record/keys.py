"""Key control of d3p record on a terminal: runs the recorder on a pseudo-terminal, presses
space (start), replays the teleop recording, presses Enter (stop) and q (quit).
Usage: keys.py D3P DOMAIN OUT.h5 RECORDING ARGS..."""
import os
import pty
import subprocess
import sys
import time

d3p, domain, out, recording = sys.argv[1:5]
m, s = pty.openpty()
rec = subprocess.Popen([d3p, "record", "-o", out, "--domain", domain] + sys.argv[5:],
                       stdin=s, stdout=open("keys.out", "w"), stderr=open("keys.err", "w"))
for _ in range(100):  # wait for the prompt: the terminal is in raw mode then
    if "press Enter" in open("keys.err").read():
        break
    time.sleep(0.1)
os.write(m, b" ")
subprocess.run([d3p, "replay-dds", recording, "--domain", domain, "--wait", "20"], check=True,
               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
time.sleep(0.5)
os.write(m, b"\n")
time.sleep(0.3)
os.write(m, b"q")
rc = rec.wait(timeout=60)
err = open("keys.err").read()
if rc != 0 or "episode 0 started (key)" not in err or "episode 0 stopped (key)" not in err:
    sys.exit("key control failed (exit %d):\n%s" % (rc, err))
print("keys: space started, Enter stopped, q quit")
