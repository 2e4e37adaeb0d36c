"""Where a campaign's runs execute: a local process pool, or Ray (a local one or a cluster).

Both call :func:`scenarios.campaign.worker.execute` once per run and hand each row to
``on_done`` as it arrives, so the results are the same whichever engine ran them. A worker that
is lost (killed from outside, a node gone) gives its run a ``crashed`` row; the others go on.

On a Ray cluster (``address``) the workers write the run directories themselves: the output
directory must be on a file system that every node mounts at the same path. Our packages travel
to the cluster with the job (``runtime_env.py_modules``); the cluster's Python needs the pinned
dependencies of pyproject.toml.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from scenarios.campaign.worker import RunTask, execute, failure_row, warm

__all__ = ["ENGINES", "default_workers", "run_local", "run_ray"]

ENGINES = ("local", "ray")
ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("controller", "robots", "scenarios", "wbc")

OnDone = Callable[[dict], None]


def default_workers() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def _plant(tasks: list[RunTask]) -> str:
    return "mujoco" if any('plant = "mujoco"' in t.text for t in tasks) else "linear"


def run_local(tasks: list[RunTask], workers: int, on_done: OnDone) -> float:
    """Run the tasks on a pool of ``workers`` processes (concurrent.futures); returns when the
    engine was ready (time.perf_counter; its workers start with the first runs)."""
    ready = time.perf_counter()
    if not tasks:
        return ready
    pool = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), initializer=warm,
                               initargs=(_plant(tasks),))
    try:
        futures = {pool.submit(execute, task): task for task in tasks}
        for future in as_completed(futures):
            try:
                row = future.result()
            except Exception as exc:  # the pool worker itself died: its run is lost, not the rest
                row = failure_row(futures[future], "crashed", f"worker lost ({exc!r})")
            on_done(row)
    except BaseException:  # an interrupt: drop the queued runs (a re-run resumes them)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return ready


def run_ray(tasks: list[RunTask], workers: int | None, address: str | None,
            on_done: OnDone) -> float:
    """Run the tasks as Ray tasks of one CPU each: on the cluster at ``address``, else on a
    local Ray of ``workers`` CPUs started for the campaign and shut down after it. Returns
    when Ray was ready (time.perf_counter, after ``ray.init``)."""
    import ray

    # ray.init installs its own SIGTERM handler (SystemExit) in this process: put ours back after
    previous = signal.getsignal(signal.SIGTERM)
    if address:
        ray.init(address=address, log_to_driver=False, logging_level="warning", runtime_env={
            "py_modules": [str(ROOT / p) for p in PACKAGES],
            "excludes": ["__pycache__", "*.nbi", "*.nbc"]})
    else:
        path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
        ray.init(num_cpus=workers or default_workers(), include_dashboard=False,
                 log_to_driver=False, logging_level="warning",
                 runtime_env={"env_vars": {"PYTHONPATH": path}})
    ready = time.perf_counter()
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(execute)
        pending = {remote.remote(task): task for task in tasks}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            task = pending.pop(done[0])
            try:
                row = ray.get(done[0])
            except ray.exceptions.RayError as exc:
                message = " ".join(str(exc).split())[:300]
                row = failure_row(task, "crashed", f"Ray task failed ({message})")
            on_done(row)
    finally:
        ray.shutdown()  # a local Ray stops; from a cluster, the driver disconnects
        signal.signal(signal.SIGTERM, previous)
    return ready
