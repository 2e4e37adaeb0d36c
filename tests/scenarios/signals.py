"""A CLI run signalled at a random instant of its loop, and what it had reported by then
(shared by the fault-injection tests)."""

import io
import os
import random
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROGRESS = re.compile(r"\| (\d+\.\d+)/(\d+\.\d+) sim s")


def _reported(err: io.BytesIO) -> list[float]:
    return [float(m[0]) for m in PROGRESS.findall(err.getvalue().decode(errors="replace"))]


def signal_at_random(argv: list[str], seed: int, wait: float,
                     sig: int = signal.SIGKILL) -> tuple[int, float]:
    """Start ``argv``, send ``sig`` at a random instant of its loop (after its first progress
    report, within ``wait`` s); its exit code and the last simulated time [s] it had drawn."""
    # unbuffered: each read returns what the pipe holds (a buffered read waits for 64 KiB);
    # tqdm draws every update (it reads TQDM_* defaults from the environment): its 0.1 s
    # throttle would make the last drawn time lag the run by more than an unsynced chunk holds
    env = {**os.environ, "TQDM_MININTERVAL": "0", "TQDM_MINITERS": "1"}
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            bufsize=0, env=env)
    err = io.BytesIO()

    def drain() -> None:
        while chunk := proc.stderr.read(4096):
            err.write(chunk)

    reader = threading.Thread(target=drain)
    reader.start()
    deadline = time.monotonic() + 180
    # the bar is drawn at 0 before the plant is even loaded: wait for a tick reported
    while not any(t > 0 for t in _reported(err)):
        assert proc.poll() is None, err.getvalue().decode()
        assert time.monotonic() < deadline
        time.sleep(0.02)
    time.sleep(random.Random(seed).uniform(0.0, wait))
    proc.send_signal(sig)
    code = proc.wait(timeout=120)
    reader.join(timeout=60)
    # all it drew: a drawn tick was on disk before it was drawn, whatever came after
    return code, max(_reported(err))
