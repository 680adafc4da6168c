"""Ctrl-C during a long simulation stops it promptly with KeyboardInterrupt."""

import signal
import subprocess
import sys
import time

from sigint import default_sigint

SCRIPT = """
import sys, time
import context_discovery as cd
world = cd.RoomsWorld()
print("ready", flush=True)
t0 = time.perf_counter()
try:
    cd.simulate(world, 400_000_000, seed=0)   # ~4 s of walking and 4.4 GB: never finishes
except KeyboardInterrupt:
    print(f"interrupted {time.perf_counter() - t0:.3f}", flush=True)
    sys.exit(0)
print("finished", flush=True)
sys.exit(1)
"""


def test_sigint_interrupts_simulate_within_a_second():
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=default_sigint,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(0.3)  # let the walk get going
    sent = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    waited = time.perf_counter() - sent
    assert proc.returncode == 0, (out, err)
    assert out.startswith("interrupted"), (out, err)
    assert waited < 1.0 + 0.5  # 1 s target; the margin covers the interpreter's exit
