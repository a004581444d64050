"""Batch backend `pool`: `--jobs N` jobs at a time on this machine, in N worker processes.

This process only hands out jobs (reading their inputs) and writes each finished job's files
(`finish`); it never loads the editor, so it forks the workers in milliseconds and answers
each one at once. A worker loads what its jobs need (the editor, scipy's parts, the joint
profiles, a layout's solver kernels) when it first needs it, while the others compute.
Jobs are handed out each spec + clip's first job first (manifest order), then longest
kind first (`_Queue`), each to the worker that was handed its spec (or its clip) before if
that one holds fewer than DEPTH jobs, else to the worker asking for one: a one-time cost (a
brush's lazy modules, a spec's or a layout's kernels) is then paid by one worker, not by
each. A worker that finishes a job starts the next one it holds at once; with nothing left
to hand out, a free worker takes a job waiting for another.

Workers are forked from this process while it runs a single thread (BLAS is single-threaded
in the editor; checked in /proc/self/task); otherwise, and where fork is not the platform's
way (macOS, Windows), they come from a fork server started first thing (`prepare`) that
preloads the editor (PRELOAD), or are spawned where there is none. A worker that dies fails
the job it was running (and only that one) and is replaced.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import multiprocessing
import os
import signal
import sys
from collections import deque
from multiprocessing import connection, forkserver
from typing import TYPE_CHECKING

from .. import signals
from . import BatchRun, Finish

if TYPE_CHECKING:  # imported on use: `prepare` forks the workers before the job modules load
    from ..batch_jobs import Outcome

PRELOAD = ["sketchimo_cli.backends.pool_preload"]
"""What the fork server imports before it forks a worker (see pool_preload)."""

class WorkerDied(Exception):
    """The worker process running a job ended before it sent the job's result."""


EDITOR = ("sketchimo_cli.job", "sketchimo_cli.pipeline", "sketchimo_cli.solve.edit")
"""What a worker imports as it starts, before its first job arrives."""

_started: list[_Worker] = []  # forked by prepare, taken by run_jobs


def prepare(jobs: int) -> None:
    """Start the workers now (up to one per CPU; they import the editor while this process
    reads the manifest), or the fork server where they cannot be forked from here."""
    if jobs <= 1:
        return
    if _fork_platform():
        if _single_threaded():
            while len(_started) < min(jobs, os.cpu_count() or 1):
                _started.append(_Worker(_started))
    elif "forkserver" in multiprocessing.get_all_start_methods():
        _start_fork_server()


def release() -> None:
    """End the workers `prepare` started that no batch took (they hold no job: at once)."""
    _stop(_started, server=False)
    _started.clear()


def run_jobs(jobs: list, run: BatchRun, finish: Finish) -> int:
    """At most `run.jobs` jobs at a time, handed out in manifest order (`_assign`); none
    handed out after a failure when stop_on_failure (those already handed out are run).
    Returns the number of worker processes."""
    from ..batch_jobs import Outcome, prepare_job

    processes = min(run.jobs, len(jobs))
    if processes <= 1:
        from . import inprocess

        release()
        return inprocess.run_jobs(jobs, run, finish)
    queue = _Queue(jobs)
    workers: list[_Worker] = []
    done: list[tuple] = []
    stopped = False
    try:
        workers += _started[:processes]
        _stop(_started[processes:], server=False)
        _started.clear()
        while len(workers) < processes:
            workers.append(_Worker(workers))
        while True:
            for k, worker in enumerate(workers):  # hand out first: no worker waits on finish
                while worker.job is None:
                    if not worker.alive:
                        if not (worker.waiting or (queue and not stopped)):
                            break  # nothing left for it: no new worker
                        workers[k] = worker = worker.replaced(workers)
                    if not worker.waiting and not stopped:
                        _assign(queue, worker, workers)
                    if not worker.waiting:
                        _steal(worker, workers)
                    if not worker.waiting:
                        break
                    job = worker.waiting.popleft()
                    data = prepare_job(job)
                    if isinstance(data, Outcome):  # unreadable input: failed before it ran
                        done.append((job, data))
                        stopped |= run.stop_on_failure
                        continue
                    try:
                        worker.start(job, run.dry_run, data)
                    except OSError:  # it died after its last job: a new one runs this
                        worker.waiting.appendleft(job)
                        worker.alive = False
            for job, outcome in done:
                if finish(job, outcome) and run.stop_on_failure:
                    stopped = True
            done = []
            busy = [w for w in workers if w.job is not None]
            if not busy:
                break
            ready = set(connection.wait([w.conn for w in busy]
                                        + [w.process.sentinel for w in busy]))
            for worker in busy:
                if ready & {worker.conn, worker.process.sentinel}:
                    job, outcome = worker.collect()
                    queue.learn(job, outcome.result.seconds)
                    done.append((job, outcome))
                    stopped |= run.stop_on_failure and _fails(job, outcome)
    except BaseException:
        _stop(workers)
        raise
    for worker in workers:  # all told first: they end at the same time
        worker.tell_end()
    for worker in workers:
        worker.close()
    return processes


def _fails(job, outcome: Outcome) -> bool:
    """Whether a finished job counts as failed (as `finish` will judge it, writing aside)."""
    result = outcome.result
    return result.failed or (job.strict and result.status == "ok" and bool(result.warnings))


DEPTH = 3
"""Jobs a worker holds at most (running + waiting) when it is handed one it is warm for."""

KEY_WEIGHTS = {"spec": 2, "clip": 1}
"""How much a worker having been handed a job's spec, and its clip, draws the job to it."""


def _keys(job) -> set[tuple[str, str]]:
    return {("spec", str(job.spec)), ("clip", str(job.clip))}


def _assign(queue: deque, free: _Worker, workers: list[_Worker]) -> None:
    """Hand out jobs in the queue's order until the free worker has one: each to the worker
    warmest for it (handed the same spec, the same clip before) that holds fewer than DEPTH
    jobs, the free worker on a tie, so a one-time cost (a brush's lazy modules, a layout's
    kernels) is paid by one worker, not by each."""
    while queue and not free.waiting:
        job = queue.popleft()
        keys = _keys(job)
        room = [w for w in workers if w is free or (w.alive and w.held() < DEPTH)]
        target = max(room, key=lambda w: (_warmth(w, keys), w is free))
        target.waiting.append(job)
        target.keys |= keys


def _warmth(worker: _Worker, keys: set[tuple[str, str]]) -> int:
    return sum(KEY_WEIGHTS[kind] for kind, name in keys if (kind, name) in worker.keys)


def _steal(free: _Worker, workers: list[_Worker]) -> None:
    """With nothing left to hand out, a free worker takes a job waiting for another (the
    one with most waiting): the last of those it is warmest for (their spec, else their clip
    handed to it before). A spec new to a worker costs it a few milliseconds (measured on
    the example specs); idling until the other finishes its running job costs half a job on
    average."""
    for holder in sorted(workers, key=lambda w: -len(w.waiting)):
        if holder is free or not holder.waiting:
            continue
        job = max(reversed(holder.waiting), key=lambda j: _warmth(free, _keys(j)))
        holder.waiting.remove(job)
        free.waiting.append(job)
        free.keys |= _keys(job)
        return


class _Queue:
    """The jobs not handed out yet, in the order they are handed out: first each spec +
    clip's first job, in manifest order (so every kind of job has run once early, and its
    one-time costs are paid early), then the remaining jobs of the kind whose jobs ran
    longest so far (mean seconds; a kind still running counts as the longest), so the
    batch ends on its shortest jobs and no worker idles long while another finishes a long
    one. The order only decides when a job runs: every job's files and its place in the
    summary are the same whatever the order."""

    SCAN = 256  # with more kinds still waiting than this, the rest in manifest order

    def __init__(self, jobs: list):
        self.kinds: dict[tuple[str, str], deque] = {}
        for job in jobs:
            self.kinds.setdefault(self.kind(job), deque()).append(job)
        self.fresh = deque(self.kinds)  # kinds none of whose jobs is handed out yet
        self.seconds: dict[tuple[str, str], list[float]] = {}
        self.left = len(jobs)

    @staticmethod
    def kind(job) -> tuple[str, str]:
        return str(job.spec), str(job.clip)

    def __len__(self) -> int:
        return self.left

    def popleft(self):
        while self.fresh:
            kind = self.fresh.popleft()
            if self.kinds[kind]:
                return self._take(kind)
        live = [k for k, waiting in self.kinds.items() if waiting]
        if len(live) > self.SCAN:
            kind = min(live, key=lambda k: self.kinds[k][0].index)
        else:
            kind = max(live, key=lambda k: (self.estimate(k), -self.kinds[k][0].index))
        return self._take(kind)

    def _take(self, kind):
        self.left -= 1
        job = self.kinds[kind].popleft()
        if not self.kinds[kind]:
            del self.kinds[kind]
        return job

    def estimate(self, kind) -> float:
        times = self.seconds.get(kind)
        return sum(times) / len(times) if times else math.inf

    def learn(self, job, seconds: float | None) -> None:
        if seconds is not None:
            self.seconds.setdefault(self.kind(job), []).append(seconds)


class _Worker:
    """One worker process and the pipe to it; `job` is the job it runs (None: free)."""

    def __init__(self, others: list[_Worker]):
        context = _context()
        self.conn, child = context.Pipe()
        # A forked worker closes the other ends it inherits (this process's ends of every
        # pipe), so it sees the end of its own pipe when this process is gone.
        close = [self.conn.fileno()] + [w.conn.fileno() for w in others if w.alive] \
            if context.get_start_method() == "fork" else []
        self.process = context.Process(target=_serve, args=(child, close), daemon=True)
        with _signals_held():
            self.process.start()
        child.close()
        self.job = None
        self.waiting: deque = deque()  # handed out to this worker, not sent yet
        self.keys: set[tuple[str, str]] = set()
        self.alive = True

    def held(self) -> int:
        return len(self.waiting) + (self.job is not None)

    def replaced(self, workers: list[_Worker]) -> _Worker:
        """A new worker in place of this dead one, handed the jobs that waited for it."""
        self.close()
        new = _Worker([w for w in workers if w is not self])
        new.waiting = self.waiting
        for job in new.waiting:
            new.keys |= _keys(job)
        return new

    def start(self, job, dry_run: bool, data: dict[str, bytes]) -> None:
        self.conn.send((job, dry_run, data))
        self.job = job
        self.keys |= _keys(job)

    def collect(self) -> tuple:
        """The job it ran and its outcome; a worker that died fails that job alone."""
        job, self.job = self.job, None
        try:
            return job, self.conn.recv()
        except (EOFError, OSError):
            self.alive = False
            self.process.join(1)
            from ..batch_jobs import crashed

            return job, crashed(job, WorkerDied())

    def tell_end(self) -> None:
        """Tell a live worker to end (once)."""
        with contextlib.suppress(OSError):
            if self.alive and not self.conn.closed:
                self.conn.send(None)
        self.alive = False

    def close(self) -> None:
        """Tell a live worker to end, and reap it."""
        self.tell_end()
        with contextlib.suppress(OSError):
            self.conn.close()
        self.process.join(5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(1)


def _serve(conn, close: list[int]) -> None:
    """A worker's life: run each job it is sent, send back its outcome; end on None."""
    for fd in close:
        with contextlib.suppress(OSError):
            os.close(fd)
    _worker_init()
    from ..batch_jobs import crashed, execute_job

    for name in EDITOR:  # a job would import them first thing
        with contextlib.suppress(Exception):
            importlib.import_module(name)
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        job, dry_run, data = task
        outcome = execute_job(job, dry_run, data)
        try:
            conn.send(outcome)
        except Exception as exc:  # a result that cannot be pickled
            conn.send(crashed(job, exc))


def _context():
    """Fork from this process when it runs one thread, else the preloaded fork server
    (started now, if it is not running yet), else spawn."""
    if _fork_platform() and _single_threaded():
        return multiprocessing.get_context("fork")
    if "forkserver" in multiprocessing.get_all_start_methods():
        return _start_fork_server()
    return multiprocessing.get_context("spawn")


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


HELD = set(signals.HANDLED)


@contextlib.contextmanager
def _signals_held():
    """SIGINT, SIGTERM and SIGHUP wait while workers fork: neither this process's handler (which
    raises) nor a worker's inherited copy of it may run in the middle of a fork."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _worker_init() -> None:
    """A worker leaves SIGINT and SIGHUP (a terminal's, sent to the whole group) to the
    parent (which stops it), ends on SIGTERM (the parent's
    handlers, inherited by a fork, are not its own) and keeps numerical warnings off the
    terminal, as the CLI does in its own process."""
    import warnings

    import numpy as np

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, HELD)  # forked with them held
    np.seterr(all="ignore")
    warnings.simplefilter("ignore", RuntimeWarning)




def _stop(workers: list[_Worker], server: bool = True) -> None:
    """Stop at once: workers terminated (and reaped), then the fork server, so no process of
    the batch outlives it."""
    for worker in workers:
        with contextlib.suppress(Exception):
            worker.process.terminate()
    for worker in workers:
        with contextlib.suppress(Exception):
            worker.process.join(2)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(1)
            worker.conn.close()
    if not server:
        return
    fork_server = forkserver._forkserver
    with contextlib.suppress(Exception):  # killed: its interpreter teardown takes ~0.5 s
        if getattr(fork_server, "_forkserver_pid", None):
            os.kill(fork_server._forkserver_pid, signal.SIGKILL)
        fork_server._stop()
