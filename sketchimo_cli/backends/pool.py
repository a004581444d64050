"""Batch backend `pool`: `--jobs N` jobs at a time on this machine, this process running jobs
itself beside N-1 worker processes.

The workers are forked from a fork server started first thing, which imports the editor
(and what a job loads on first use) while this process imports it too and starts on the
first jobs: nothing waits on a fresh interpreter's imports. They are never forked from this
process, which may run threads by then. Spawned where there is no fork server. Workers only
compute; this process writes each job's files (`finish`).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import forkserver, resource_tracker

from .. import signals
from ..batch_jobs import Outcome, crashed, execute_job, prepare_job, run_here
from . import BatchRun, Finish

PRELOAD = ["sketchimo_cli.backends.pool_preload"]
"""What the fork server imports before it forks a worker (see pool_preload)."""


def run_jobs(jobs: list, run: BatchRun, finish: Finish) -> int:
    """At most `run.jobs` jobs at a time, started in manifest order; none started after a
    failure when stop_on_failure (those already handed out are finished). A pool whose
    worker died is replaced. Returns the number of processes that ran jobs."""
    processes = min(run.jobs, len(jobs))
    if processes <= 1:
        from . import inprocess

        return inprocess.run_jobs(jobs, run, finish)
    workers = processes - 1
    ahead = workers + 1  # one job waits for each worker's next turn: none idles on us
    queue = deque(jobs)
    running: dict[Future, object] = {}
    pool = _new_pool(workers)
    stopped = False

    def collect(done) -> None:
        nonlocal stopped
        for fut in sorted(done, key=lambda f: running[f].index):
            job = running.pop(fut)
            try:
                outcome = fut.result()
            except Exception as exc:  # BrokenProcessPool, or an unpicklable result
                outcome = crashed(job, exc)
            if finish(job, outcome) and run.stop_on_failure:
                stopped = True

    try:
        while True:
            broken = False
            while not stopped and queue and len(running) < ahead:
                job = queue.popleft()
                data = prepare_job(job)
                if isinstance(data, Outcome):  # unreadable input: failed before it ran
                    stopped = finish(job, data) and run.stop_on_failure
                    continue
                try:
                    running[pool.submit(execute_job, job, run.dry_run, data)] = job
                except BrokenProcessPool:
                    queue.appendleft(job)
                    broken = True
                    break
            collect(wait(running, timeout=0).done if running else ())
            if not stopped and queue and not broken:  # this process takes the next job
                job = queue.popleft()
                stopped = finish(job, run_here(job, run.dry_run)) and run.stop_on_failure
                continue
            if not running:
                if stopped or not queue:
                    break
                pool.shutdown(wait=True)  # broken: start over with a fresh pool
                pool = _new_pool(workers)
                continue
            collect(wait(running, return_when=FIRST_COMPLETED).done)
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return processes


def _new_pool(workers: int) -> ProcessPoolExecutor:
    """A pool whose workers fork from the preloaded fork server (started now, if it is not
    running yet), or spawned interpreters where there is none."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(PRELOAD)
        with signals.children_ignore_sigint(), _helpers_quiet():
            forkserver.ensure_running()
            resource_tracker.ensure_running()
    else:
        context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_worker_init)


@contextlib.contextmanager
def _helpers_quiet():
    """The fork server and the resource tracker start with -W flags that keep their warnings
    (semaphores cleaned up after a batch was stopped by a signal) off the terminal."""
    flag = "ignore:::multiprocessing.resource_tracker"
    sys.warnoptions.append(flag)
    try:
        yield
    finally:
        sys.warnoptions.remove(flag)


def _worker_init() -> None:
    """A worker leaves SIGINT to the parent (which stops it) and keeps numerical warnings
    off the terminal, as the CLI does in its own process."""
    import warnings

    import numpy as np

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    np.seterr(all="ignore")
    warnings.simplefilter("ignore", RuntimeWarning)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop at once: workers terminated (and reaped), then the fork server, so no process of
    the batch outlives it."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(2)
            if proc.is_alive():
                proc.kill()
                proc.join(1)
    server = forkserver._forkserver
    with contextlib.suppress(Exception):  # killed: its interpreter teardown takes ~0.5 s
        if getattr(server, "_forkserver_pid", None):
            os.kill(server._forkserver_pid, signal.SIGKILL)
        server._stop()
    # the resource tracker ends by itself once this process exits (no worker holds its pipe
    # any more); stopping it here would unlink semaphores the pool's finalizers still own
