"""Batch backend `pool`: `--jobs N` jobs at a time on this machine, this process running jobs
itself beside N-1 worker processes.

This process runs the first job itself, which loads everything a job needs (the editor,
scipy's parts, the joint profiles, that layout's solver kernels), then forks the workers
from itself: they start warm, in milliseconds, and share its memory. A process is forked
only while it runs a single thread (BLAS is single-threaded in the editor; checked in
/proc/self/task); otherwise, and where fork is not the platform's way (macOS, Windows), the
workers come from a fork server started first thing (`prepare`) that preloads the editor
(PRELOAD), or are spawned where there is none. Workers only compute; this process writes
each job's files (`finish`).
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
from multiprocessing import forkserver

from .. import signals
from ..batch_jobs import Outcome, crashed, execute_job, prepare_job, run_here
from . import BatchRun, Finish

PRELOAD = ["sketchimo_cli.backends.pool_preload"]
"""What the fork server imports before it forks a worker (see pool_preload)."""


def prepare(jobs: int) -> None:
    """Start the fork server now (it imports the editor meanwhile) where the workers cannot
    be forked from this process."""
    if jobs > 1 and not _fork_platform() \
            and "forkserver" in multiprocessing.get_all_start_methods():
        _start_fork_server()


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
    first = queue.popleft()  # here, before the workers exist: they inherit what it loaded
    failed = finish(first, run_here(first, run.dry_run))
    if (failed and run.stop_on_failure) or not queue:
        return processes
    running: dict[Future, object] = {}
    pool = _new_pool(workers)
    stopped = False

    def collect(done) -> None:
        nonlocal stopped
        done = set(done)
        if any(_broke(f) for f in done):  # a dead worker fails every job its pool holds:
            wait(running)                 # the first `workers` of them (in submission
            broken = [f for f in running if _broke(f)]  # order) were running, the rest
            for fut in reversed(broken[workers:]):       # only waited: they run again
                queue.appendleft(running.pop(fut))
            done = set(running)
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
                    with _signals_held():  # the first submit forks the workers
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


def _broke(fut: Future) -> bool:
    return fut.done() and isinstance(fut.exception(), BrokenProcessPool)


def _new_pool(workers: int) -> ProcessPoolExecutor:
    """A pool whose workers fork from this process when it runs one thread, else from the
    preloaded fork server (started now, if it is not running yet), else spawned."""
    methods = multiprocessing.get_all_start_methods()
    if _fork_platform() and _single_threaded():
        context = multiprocessing.get_context("fork")
    elif "forkserver" in methods:
        context = _start_fork_server()
    else:
        context = multiprocessing.get_context("spawn")
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_worker_init)


def _fork_platform() -> bool:
    """Whether workers are forked from this process here (Linux, where the thread check is)."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def _single_threaded() -> bool:
    """Whether this process runs one thread, native ones (BLAS, OpenMP) included."""
    try:
        return len(os.listdir("/proc/self/task")) == 1
    except OSError:
        return False


def _start_fork_server():
    """The forkserver context, its server (preloading PRELOAD) and the resource tracker
    running; they ignore SIGINT, which is this process's to handle."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(PRELOAD)
    signals.start_fork_server()
    return context


HELD = {signal.SIGINT, signal.SIGTERM}


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM wait while workers fork: neither this process's handler (which
    raises) nor a worker's inherited copy of it may run in the middle of a fork."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _worker_init() -> None:
    """A worker leaves SIGINT to the parent (which stops it), ends on SIGTERM (the parent's
    handlers, inherited by a fork, are not its own) and keeps numerical warnings off the
    terminal, as the CLI does in its own process."""
    import warnings

    import numpy as np

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, HELD)  # forked with them held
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
