"""Batch backend `pool`: `--jobs N` jobs at a time on this machine, in N worker processes.

This process only hands out jobs (reading their inputs; one a worker holds, unchanged, is not
sent again: `_Inputs`) and writes each finished job's files
(`finish`); it never loads the editor, so it forks the workers in milliseconds and answers
each one at once. A worker loads what its jobs need (the editor, scipy's parts, the joint
profiles, a layout's solver kernels) when it first needs it, while the others compute.
Jobs are handed out each spec + clip's first job first (manifest order), then longest
kind first (`_Queue`), each to the worker that was handed its spec (or its clip) before if
that one holds fewer than DEPTH jobs, else to the worker asking for one: a one-time cost (a
brush's lazy modules, a spec's or a layout's kernels) is then paid by one worker, not by
each. Each worker is sent its next job while it runs one (PREFETCH), so it starts it the
moment it finishes; with nothing left to hand out, a free worker takes a job waiting for
another. After a failure (without --keep-going) no job is started, sent ahead or not.

Workers are forked from this process while it runs a single thread (BLAS is single-threaded
in the editor; checked in /proc/self/task): the first one, once it has imported the editor,
forks the others (`_Worker(siblings=...)`, `_Sibling`). Otherwise, and where fork is not the
platform's way (macOS, Windows), they come from a fork server started first thing
(`prepare`) that preloads the editor (PRELOAD), or are spawned where there is none. A worker
that dies fails the job it was running (and only that one) and is replaced.
"""

from __future__ import annotations

import contextlib
import gc
import importlib
import math
import multiprocessing
import os
import signal
import struct
import sys
from collections import deque
from multiprocessing import connection, forkserver
from multiprocessing.reduction import ForkingPickler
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
            _start(_started, min(jobs, os.cpu_count() or 1))
    elif "forkserver" in multiprocessing.get_all_start_methods():
        _start_fork_server()


def _start(workers: list[_Worker], count: int) -> None:
    """Fork workers until there are `count`: from none, the first forks the others once it
    has imported the editor (`_Worker(siblings=...)`)."""
    if not workers and count > 1:
        first = _Worker([], siblings=count - 1)
        workers.extend([first, *first.siblings])
    while len(workers) < count:
        workers.append(_Worker(workers))


def release() -> None:
    """End the workers `prepare` started that no batch took (they hold no job: at once)."""
    _stop(_started, server=False)
    _started.clear()


def run_jobs(jobs: list, run: BatchRun, finish: Finish) -> int:
    """At most `run.jobs` jobs at a time, handed out in manifest order (`_assign`); none
    started after a failure when stop_on_failure (those running then are finished).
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
        _start(workers, processes)
        while True:
            # hand out first (no worker waits on finish): a job to each free worker, then
            # one ahead to each (manifest order across the workers, not one worker's pair)
            for ahead in (False, True):
                for k, worker in enumerate(workers):
                    while not stopped and (len(worker.sent) <= PREFETCH and _unsent(
                            queue, workers) >= processes if ahead else not worker.sent):
                        if not worker.alive:
                            if worker.sent or not (worker.waiting or queue):
                                break  # its jobs are collected first / nothing left for it
                            workers[k] = worker = worker.replaced(workers)
                        if not worker.waiting:
                            _assign(queue, worker, workers)
                        if not worker.waiting and not worker.sent:
                            _steal(worker, workers)
                        if not worker.waiting:
                            break
                        job = worker.waiting.popleft()
                        data = prepare_job(job)
                        if isinstance(data, Outcome):  # unreadable input: failed before it ran
                            done.append((job, data))
                            stopped = _halt(workers, run.stop_on_failure)
                            continue
                        worker.start(job, run, data)  # (if it died, the job waits again)
            for job, outcome in done:
                if finish(job, outcome) and run.stop_on_failure:
                    stopped = _halt(workers, True)
            done = []
            busy = [w for w in workers if w.sent]
            if not busy:
                break
            ready = _wait([w.conn for w in busy] + [w.process.sentinel for w in busy],
                          [w for w in busy if w.outbox])
            for worker in busy:
                if worker in ready:
                    worker.flush()
                if ready & {worker.conn, worker.process.sentinel}:
                    collected = worker.collect()
                    if collected is None:  # a sibling's pid, or one that never started
                        continue
                    job, outcome = collected
                    if outcome is None:  # sent ahead, not started: the batch had stopped
                        continue
                    queue.learn(job, outcome.result.seconds)
                    done.append((job, outcome))
                    stopped = _halt(workers, stopped or (run.stop_on_failure
                                                         and _fails(job, outcome)))
    except BaseException:
        _stop(workers)
        raise
    for worker in workers:  # all told first: they end at the same time
        worker.tell_end()
    for worker in workers:
        worker.close()
    return processes


def _wait(readers: list, writers: list[_Worker]) -> set:
    """The readers with something to read (or ended), and the writers whose jobs pipe
    takes more; waits until there is one."""
    if not writers:
        return set(connection.wait(readers))
    import selectors

    with selectors.DefaultSelector() as selector:
        for reader in readers:
            selector.register(reader, selectors.EVENT_READ)
        for writer in writers:
            selector.register(writer.jobs, selectors.EVENT_WRITE, writer)
        return {key.data or key.fileobj for key, _ in selector.select()}


def _fails(job, outcome: Outcome) -> bool:
    """Whether a finished job counts as failed (as `finish` will judge it, writing aside)."""
    result = outcome.result
    return result.failed or (job.strict and result.status == "ok" and bool(result.warnings))


SEND_AHEAD = os.name == "posix"
"""Whether jobs are sent ahead (PREFETCH): where a pipe's end can be made non-blocking."""

PREFETCH = 1 if SEND_AHEAD else 0
"""Jobs sent to a worker ahead of the one it runs, so that it starts the next one the moment
it sends a result (not after this process has read the result, read the next job's inputs
and sent them: 1-2 ms a job on small clips, ~10 ms on a 2 MB clip). Only while at least one
job per worker is still unsent, so no worker idles at the end while a job waits behind a
long one; a job sent ahead is not started after a failure (`_halt`)."""

PIPE_BYTES = 1 << 20
"""The size asked for each worker's pipes (Linux: at most /proc/sys/fs/pipe-max-size)."""


def _unsent(queue, workers: list[_Worker]) -> int:
    return len(queue) + sum(len(w.waiting) for w in workers)


def _halt(workers: list[_Worker], stopped: bool) -> bool:
    """Once the batch stops (a failure without --keep-going), tell each worker holding a job
    sent ahead not to start it; returns `stopped`."""
    if stopped:
        for worker in workers:
            if len(worker.sent) > 1 and not worker.told_stop:
                worker.tell_stop()
    return stopped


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
    """One worker process. Jobs go to it through a pipe this process never waits on: what
    the pipe does not take at once waits in `outbox` and is written as the worker reads
    (`flush`), so a job can be sent ahead while both sides are busy. Results come back
    through a second pipe; a third says the batch stopped. `sent`: the jobs sent whose
    result is not back yet, in order (the first one runs)."""

    def __init__(self, others: list[_Worker], siblings: int = 0):
        """A worker forked from this process; with `siblings` (fork only), it forks that
        many more itself once it has imported the editor (`_Worker.siblings`): the import,
        ~120 ms of CPU, is paid once instead of once each while this process reads the
        manifest, so every worker starts its first job ~40 ms sooner on two cores."""
        context = _context()
        if context.get_start_method() != "fork":
            siblings = 0  # (a fork server's or a spawned worker starts from its own imports)
        if siblings:
            _adopt_orphans()
        (self.conn, self.jobs, self.stop), theirs = _pipes(context)
        pending = [(_pipes(context), os.pipe()) for _ in range(siblings)]
        # A forked worker closes the other ends it inherits (this process's ends of every
        # pipe), so it sees the end of its own pipes when this process is gone.
        close = [fd for w in [self, *others] if not w.conn.closed for fd in w.ends()] + \
            [fd for ends, (life, _) in pending for fd in [c.fileno() for c in ends[0]] + [life]] \
            if context.get_start_method() == "fork" else []
        down = [(ends[1], lives[1]) for ends, lives in pending]
        self.process = context.Process(target=_serve, args=(*theirs, close, down),
                                       daemon=True)
        with _signals_held():
            self.process.start()
        for end in (*theirs, *(e for ends, _ in pending for e in ends[1])):
            end.close()
        self.siblings = []
        for (here, _), (life, write_end) in pending:
            os.close(write_end)
            self.siblings.append(_Worker._sibling(here, _Sibling(life, here[0])))
        self._state()

    @classmethod
    def _sibling(cls, here: tuple, process: _Sibling) -> _Worker:
        """The worker a first worker forks, on the pipes whose ends here are `here`."""
        worker = cls.__new__(cls)
        worker.conn, worker.jobs, worker.stop = here
        worker.process = process
        worker.siblings = []
        worker._state()
        return worker

    def _state(self) -> None:
        self.outbox: deque[list] = deque()  # [job or None, bytes not written yet]
        self.sent: deque = deque()
        self.waiting: deque = deque()  # handed out to this worker, not sent yet
        self.keys: set[tuple[str, str]] = set()
        self.alive = True
        self.told_stop = False
        self.inputs = _Inputs()  # what the worker holds (the same steps as its own copy)

    def ends(self) -> list[int]:
        """The file numbers of this process's ends of the worker's pipes."""
        return [self.conn.fileno(), self.jobs.fileno(), self.stop.fileno()]

    def held(self) -> int:
        return len(self.waiting) + len(self.sent)

    def replaced(self, workers: list[_Worker]) -> _Worker:
        """A new worker in place of this dead one, handed the jobs that waited for it."""
        self.close()
        new = _Worker([w for w in workers if w is not self])
        new.waiting = self.waiting
        for job in new.waiting:
            new.keys |= _keys(job)
        return new

    def start(self, job, run: BatchRun, data: dict[str, bytes]) -> None:
        """Send a job (written now as far as the pipe takes it); an input whose bytes are
        those the worker holds from an earlier job goes as SAME."""
        self.sent.append(job)
        self.keys |= _keys(job)
        self._send(job, (job, run.dry_run, run.stop_on_failure, self.inputs.send(job, data)))

    def _send(self, job, message) -> None:
        if not SEND_AHEAD:
            try:
                self.jobs.send(message)
            except OSError:
                self.outbox.append([job, None])
                self._lost()
            return
        payload = ForkingPickler.dumps(message)
        size = len(payload)
        header = struct.pack("!i", size) if size <= 0x7FFFFFFF else \
            struct.pack("!i", -1) + struct.pack("!Q", size)  # Connection.recv's framing
        self.outbox.append([job, memoryview(header + payload)])
        self.flush()

    def flush(self) -> None:
        """Write what waits in the outbox, as far as the pipe takes it without waiting."""
        while self.outbox:
            entry = self.outbox[0]
            try:
                written = os.write(self.jobs.fileno(), entry[1])
            except BlockingIOError:
                return
            except OSError:  # it died: its jobs not fully written go to its replacement
                self._lost()
                return
            if written == len(entry[1]):
                self.outbox.popleft()
            else:
                entry[1] = entry[1][written:]

    def _lost(self) -> None:
        """The jobs pipe is broken (the worker died): the jobs it never received wait for its
        replacement; the one it ran, if any, fails when its results pipe ends (`collect`)."""
        unread = [job for job, _ in self.outbox if job is not None]
        for job in unread:
            self.sent.remove(job)
        self.waiting.extendleft(reversed(unread))
        self.outbox.clear()
        self.alive = False

    def tell_stop(self) -> None:
        with contextlib.suppress(OSError):
            self.stop.send_bytes(b"")
        self.told_stop = True

    def collect(self) -> tuple | None:
        """The first job sent and its outcome (None: not started, the batch had stopped); a
        worker that died fails the job it was running alone, and the jobs sent after it
        wait for its replacement. None for a sibling's first word (its pid), or a sibling
        that never started (its jobs wait for a replacement)."""
        if isinstance(self.process, _Sibling) and self.process.pid is None:
            self.process.announced(wait=True)  # its first word, read now
            if self.process.lost:
                self._died()
            return None
        job = self.sent.popleft()
        try:
            return job, self.conn.recv()
        except (EOFError, OSError):
            self._died()
            self.process.join(1)
            from ..batch_jobs import crashed

            return job, crashed(job, WorkerDied())

    def _died(self) -> None:
        """The worker is gone: the jobs sent to it that it did not run wait for its
        replacement."""
        self.alive = False
        self.waiting.extendleft(reversed(self.sent))
        self.sent.clear()
        self.outbox.clear()

    def tell_end(self) -> None:
        """Tell a live worker to end (once), after what it was sent."""
        with contextlib.suppress(OSError):
            if self.alive and not self.jobs.closed:
                if SEND_AHEAD:
                    os.set_blocking(self.jobs.fileno(), True)  # the end is written whole
                self._send(None, None)
        self.alive = False

    def close(self) -> None:
        """Tell a live worker to end, and reap it."""
        self.tell_end()
        for end in (self.conn, self.jobs, self.stop):
            with contextlib.suppress(OSError):
                end.close()
        self.process.join(5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(1)


SAME = "same"
"""In a job sent to a worker, for an input whose bytes are those it holds (`_Inputs`)."""


class _Inputs:
    """The last INPUTS input files a worker was sent, by name and bytes: kept alike on both
    sides (each side steps through the same jobs in the same order), so that a clip sent again
    unchanged (32 jobs on one 2 MB clip) goes as a word instead of its bytes. The bytes are
    read for each job as before, and compared."""

    def __init__(self):
        self.held: dict[tuple[str, str], bytes] = {}

    def _keep(self, name: tuple[str, str], content: bytes) -> None:
        self.held.pop(name, None)
        self.held[name] = content
        while len(self.held) > INPUTS or sum(map(len, self.held.values())) > INPUT_BYTES:
            del self.held[next(iter(self.held))]

    def send(self, job, data: dict[str, bytes]) -> dict[str, bytes | str]:
        """The data to send (this side)."""
        sent = {}
        for key, content in data.items():
            name = (key, str(getattr(job, key)))
            sent[key] = SAME if self.held.get(name) == content else content
            self._keep(name, content)
        return sent

    def take(self, job, sent: dict[str, bytes | str]) -> dict[str, bytes]:
        """The data as it was read (the worker's side)."""
        data = {}
        for key, content in sent.items():
            name = (key, str(getattr(job, key)))
            data[key] = self.held[name] if isinstance(content, str) else content
            self._keep(name, data[key])
        return data


INPUTS, INPUT_BYTES = 4, 64 << 20
"""Input files a worker holds between jobs (the last ones sent), and their bytes at most."""


def _pipes(context) -> tuple:
    """A worker's three pipes: this process's ends (results, jobs, stop) and the worker's
    (jobs, results, stop)."""
    jobs_in, jobs = context.Pipe(duplex=False)
    conn, results_out = context.Pipe(duplex=False)
    stop_in, stop = context.Pipe(duplex=False)
    _widen(jobs)
    _widen(conn)
    if SEND_AHEAD:
        os.set_blocking(jobs.fileno(), False)
    return (conn, jobs, stop), (jobs_in, results_out, stop_in)


def _widen(connection) -> None:
    """A pipe that holds a small clip's job or result whole (1 MiB where Linux allows; else
    as it is), so that neither side waits on the other for it."""
    with contextlib.suppress(AttributeError, OSError):
        import fcntl

        fcntl.fcntl(connection.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)


class _Sibling:
    """A worker forked by the first one (`_Worker(siblings=...)`), as the pool sees it: the
    little of multiprocessing.Process it uses. `sentinel` (a pipe only the sibling holds
    open) ends when it ends; its pid is the first thing it sends on its results pipe. It
    becomes this process's child when the process that forked it ends (`_adopt_orphans`),
    and is reaped when it ends."""

    def __init__(self, life: int, results):
        self.sentinel, self._results = life, results
        self.pid: int | None = None
        self.lost = False   # the results pipe ended before the pid came: it never started
        self._ended = False

    def announced(self, wait: bool = False) -> bool:
        """Whether its pid is known (read now if it has come; `wait`: it is readable)."""
        if self.pid is None and not self.lost:
            try:
                if wait or self._results.poll():
                    self.pid = self._results.recv()
            except (EOFError, OSError):
                self.lost = True
        return self.pid is not None

    def is_alive(self) -> bool:
        return not self._ended and not self._wait(0)

    def join(self, timeout: float | None = None) -> None:
        self._wait(timeout)

    def terminate(self) -> None:
        self._signal(signal.SIGTERM)

    def kill(self) -> None:
        self._signal(signal.SIGKILL)

    def _signal(self, signum: int) -> None:
        if self.announced() and self.is_alive():  # alive: its pid is still its own
            os.kill(self.pid, signum)

    def _wait(self, timeout: float | None) -> bool:
        if not self._ended and connection.wait([self.sentinel], timeout):
            self._ended = True
            os.close(self.sentinel)
            with contextlib.suppress(OSError):  # this process's child (_adopt_orphans)
                if self.pid is not None:
                    os.waitpid(self.pid, 0)
        return self._ended


def _adopt_orphans() -> None:
    """Make this process the one a sibling is handed to when the process between it and the
    first worker ends (Linux's child subreaper), so it reaps the sibling itself as it ends:
    no process of the batch, not even an exited one waiting to be reaped by init, is left
    once the batch returns. Elsewhere init reaps it."""
    global _adopting
    with contextlib.suppress(Exception):
        import ctypes

        _adopting = ctypes.CDLL(None).prctl(36, 1, 0, 0, 0) == 0  # PR_SET_CHILD_SUBREAPER


_adopting = False


def _serve(jobs, results, stop, close: list[int], siblings: list = ()) -> None:
    """A worker's life: fork its siblings once the editor is imported, then run each job it
    is sent, in order, and send back its outcome (None for a job sent ahead once the batch
    stopped: a word on `stop`, or its own job failed); end on None."""
    for fd in close:
        with contextlib.suppress(OSError):
            os.close(fd)
    _worker_init()
    gc.disable()  # the collector would traverse the modules again and again as they load
    for name in EDITOR:  # a job would import them first thing
        with contextlib.suppress(Exception):
            importlib.import_module(name)
    gc.freeze()  # ... and after, at every full collection: they live as long as the worker
    gc.enable()
    for k, (ends, _) in enumerate(siblings):
        if _fork_sibling():
            try:  # the sibling: only its own ends stay open
                for end in [jobs, results, stop] + [c for j, (e, _) in enumerate(siblings)
                                                    if j != k for c in e]:
                    end.close()
                for j, (_, life) in enumerate(siblings):
                    if j != k:
                        os.close(life)
                ends[1].send(os.getpid())
                _run_jobs_here(*ends)
            finally:
                os._exit(0)
    for ends, life in siblings:  # (a sibling not forked ends here: the pool replaces it)
        for end in ends:
            end.close()
        os.close(life)
    _run_jobs_here(jobs, results, stop)


def _fork_sibling() -> bool:
    """Fork twice (the middle process ends at once and is reaped here), so that the sibling
    is not this worker's child: it is handed to the pool's process (`_adopt_orphans`),
    which reaps it; True in the sibling (False here, also when the fork failed)."""
    try:
        middle = os.fork()
    except OSError:
        return False
    if middle == 0:
        try:
            if os.fork() == 0:
                return True
        except BaseException:
            pass
        os._exit(0)
    os.waitpid(middle, 0)
    return False


def _run_jobs_here(jobs, results, stop) -> None:
    """Run each job sent, in order, until None or the end of the jobs pipe."""
    from ..batch_jobs import crashed, execute_job

    halted = False  # the batch stopped: no job it holds is started
    inputs = _Inputs()
    while True:
        try:
            task = jobs.recv()
        except EOFError:
            return
        if task is None:
            return
        job, dry_run, stop_on_failure, data = task
        data = inputs.take(job, data)  # (as this process's copy, run or not)
        halted = halted or stop.poll()
        if halted:
            results.send(None)
            continue
        outcome = execute_job(job, dry_run, data)
        halted = stop_on_failure and _fails(job, outcome)
        try:
            results.send(outcome)
        except Exception as exc:  # a result that cannot be pickled
            results.send(crashed(job, exc))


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
            worker.jobs.close()  # (a sibling whose pid has not come yet ends on this)
    for worker in workers:
        with contextlib.suppress(Exception):
            worker.process.join(2)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join(1)
            worker.conn.close()
    if server:
        fork_server = forkserver._forkserver
        with contextlib.suppress(Exception):  # killed: its interpreter teardown takes ~0.5 s
            if getattr(fork_server, "_forkserver_pid", None):
                os.kill(fork_server._forkserver_pid, signal.SIGKILL)
            fork_server._stop()
    if any(worker.siblings for worker in workers):  # a first worker: see _reap_adopted
        _reap_adopted()


def _reap_adopted() -> None:
    """Reap the processes this process adopted (`_adopt_orphans`) that have ended: the one
    between a first worker and its sibling when the first worker was stopped before it
    reaped it (every worker itself is reaped above, by its own handle). It reaps any ended
    child, so only once the workers stopped are all of them: stopping only spare siblings
    (`run_jobs`) must not take the exit of a kept worker from its own handle."""
    if _adopting:
        with contextlib.suppress(OSError):
            while os.waitpid(-1, os.WNOHANG)[0]:
                pass
