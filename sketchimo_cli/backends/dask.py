"""Batch backend `dask`: Dask's distributed scheduler (`sketchimo batch --scheduler ...`).

`--scheduler local[:N]` starts a cluster of N single-threaded worker processes on this
machine (listening on 127.0.0.1 only); `tcp://HOST:PORT` or the path of a scheduler file
(`dask scheduler --scheduler-file F`) uses a running cluster; `--backend dask` alone is
`local:JOBS`. Each job is one task running `batch_jobs.execute_job`, the job runner of every
backend: its inputs are read here and sent as bytes, its outputs come back as text and are
written here, one all-or-nothing set per job, so the workers need no shared file system, and
the files are byte-identical to the local pool's. A worker lost mid-job is the scheduler's
business: the task runs again elsewhere (up to `distributed.scheduler.allowed-failures`
times, then the job is an error). Solver kernels are cached per worker process (and on its
disk, see `sketchimo warm`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import secrets

from .. import signals
from ..errors import InputError
from . import BatchRun, Finish

LOOPBACK = "127.0.0.1"
CONNECT_TIMEOUT_S = 20
CLOSE_TIMEOUT_S = 30  # then the worker processes end with us (they watch their parent)


def parse_scheduler(text: str) -> tuple[str, object]:
    """("local", workers), ("address", "tcp://...") or ("file", path); InputError if none."""
    value = text.strip()
    if value == "local" or value.startswith("local:"):
        count = value.partition(":")[2] or str(os.cpu_count() or 1)
        if not (count.isascii() and count.isdigit()) or int(count) < 1:
            raise InputError("--scheduler", f"local:N needs a whole number of workers >= 1, "
                             f"got '{count}'")
        return "local", int(count)
    if "://" in value:
        _check_address(value)
        return "address", value
    if os.path.isfile(value):
        _scheduler_file_address(value)
        return "file", value
    raise InputError("--scheduler", f"'{text}' is not local[:N], a scheduler address "
                     "(tcp://HOST:PORT) or an existing scheduler file")


def _check_address(address: str) -> None:
    """InputError for an address no scheduler can have (a port outside 1-65535, no host, a
    dotted number that is no IP address), before Dask spends its connect timeout on it."""
    import ipaddress
    from urllib.parse import urlsplit

    parts = urlsplit(address)
    try:
        port = parts.port
    except ValueError:
        port = 0
    if port == 0 or (port is None and parts.netloc.endswith(":")):
        raise InputError("--scheduler", f"'{address}': the port must be a whole number 1-65535")
    host = parts.hostname
    if not host:
        raise InputError("--scheduler", f"'{address}' names no host (tcp://HOST:PORT)")
    if host.replace(".", "").isdigit():
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise InputError("--scheduler", f"'{address}': '{host}' is not an IP address") \
                from None


def _scheduler_file_address(path: str) -> str:
    """The address in a scheduler file (`dask scheduler --scheduler-file`), or InputError
    (Dask fails on another file with an AssertionError or a TypeError)."""
    import json

    try:
        with open(path, "rb") as fh:
            info = json.loads(fh.read(1 << 20))
    except (OSError, ValueError) as exc:
        info, why = None, f": {exc}"
    else:
        why = ""
    address = info.get("address") if isinstance(info, dict) else None
    if not isinstance(address, str) or "://" not in address:
        raise InputError("--scheduler", f"'{path}' is not a Dask scheduler file (JSON naming "
                         f"the scheduler's address){why}")
    return address


FORKSERVER_PRELOAD = ["distributed", "sketchimo_cli.dask_worker", "sketchimo_cli.api",
                      "sketchimo_cli.batch_jobs"]


@contextlib.contextmanager
def _fork_from_a_preloaded_server():
    """Worker processes forked from a fork server that has imported Dask and the editor (as
    the local pool's are), not spawned interpreters that import both again: a local cluster
    starts in about a second, not several. Spawned where there is no fork server."""
    import multiprocessing

    import dask

    if "forkserver" not in multiprocessing.get_all_start_methods():
        yield
        return
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        from distributed.utils import get_mp_context

        get_mp_context().set_forkserver_preload(FORKSERVER_PRELOAD)  # after Dask's own
        signals.start_fork_server()  # here, SIGINT held: Dask would start it unprotected
        yield


def local_cluster(workers: int):
    """A LocalCluster of `workers` single-threaded worker processes, every port (scheduler,
    workers, their HTTP endpoints) on 127.0.0.1, no dashboard, silent logs: its processes
    are ours, a lost one reaches the client as a job error, and while the cluster closes
    (Ctrl-C, a signal) a worker's heartbeat to the closed scheduler logs a traceback at
    ERROR."""
    distributed = _import_distributed()
    return distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host=LOOPBACK,
        dashboard_address=None, silence_logs=logging.CRITICAL,
        scheduler_kwargs={"dashboard": False, "dashboard_address": f"{LOOPBACK}:0"},
        preload=["sketchimo_cli.dask_worker"])


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler", "needs Dask: pip install 'sketchimo-cli[dask]'") \
            from None
    return distributed


@contextlib.contextmanager
def connect(scheduler: str, most_workers: int | None = None):
    """A distributed.Client for the scheduler text (a local cluster is closed, its worker
    processes ended, when the block ends, however it ends; it has at most `most_workers`
    workers, as the pool has no more processes than jobs)."""
    kind, value = parse_scheduler(scheduler)
    if kind == "local" and most_workers is not None:  # as the pool: no more than the jobs
        value = min(value, max(1, most_workers))
    distributed = _import_distributed()
    with contextlib.ExitStack() as stack:
        import dask

        # Each task carries its job's input bytes (so no shared file system is needed): a
        # large clip is expected, not a mistake worth a warning on stderr.
        stack.enter_context(dask.config.set(
            {"distributed.admin.large-graph-warning-threshold": "64GiB",
             # the statistical profiler samples the running job's stack every 10 ms: on a
             # busy machine that slows our jobs, and nobody reads it
             "distributed.worker.profile.enabled": False}))
        for name in QUIET_LOGGERS:
            stack.callback(logging.getLogger(name).setLevel, logging.getLogger(name).level)
        _set_levels(logging.ERROR)
        try:
            if kind == "local":
                stack.enter_context(_fork_from_a_preloaded_server())
                cluster = local_cluster(value)
                stack.callback(_close_within_bound, cluster)
                client = distributed.Client(cluster)
            elif kind == "address":
                client = distributed.Client(value, timeout=CONNECT_TIMEOUT_S)
            else:
                client = distributed.Client(scheduler_file=value, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError("--scheduler", f"cannot reach the Dask scheduler '{scheduler}': "
                             f"{exc}") from None
        stack.callback(_close_within_bound, client)
        # however the run ends, nothing Dask logs while it shuts down concerns the user
        stack.callback(_set_levels, logging.CRITICAL)
        yield client


QUIET_LOGGERS = ("distributed", "tornado", "asyncio")


def _set_levels(level: int) -> None:
    for name in QUIET_LOGGERS:
        logging.getLogger(name).setLevel(level)


def _close_within_bound(resource) -> None:
    """Close a Client or cluster, giving up after CLOSE_TIMEOUT_S (a loaded machine, a
    scheduler gone): the outputs are written by then, and our worker processes end when
    this process does."""
    with contextlib.suppress(Exception):
        resource.close(timeout=CLOSE_TIMEOUT_S)


def worker_count(client) -> int:
    return max(1, len(client.scheduler_info().get("workers", {})))


def run_jobs(jobs: list, run: BatchRun, finish: Finish) -> int:
    """Run the jobs on the cluster; `finish(job, outcome)` is called here as each one ends
    (returns True when the job failed). Jobs are submitted in manifest order, a few per
    worker thread ahead, none after a failure when stop_on_failure (those running then are
    finished). Returns the number of workers."""
    from ..batch_jobs import Outcome, crashed, execute_job, prepare_job

    scheduler = run.scheduler if run.scheduler is not None else f"local:{run.jobs}"
    dry_run, stop_on_failure = run.dry_run, run.stop_on_failure
    with connect(scheduler, len(jobs)) as client:
        distributed = _import_distributed()
        workers = worker_count(client)
        threads = sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values())
        ahead = max(2, 2 * threads)
        token = secrets.token_hex(4)
        queue = list(jobs)
        running: dict = {}
        pending = distributed.as_completed()
        stopped = False

        def submit_more() -> None:
            nonlocal stopped
            while not stopped and queue and len(running) < ahead:
                job = queue.pop(0)
                data = prepare_job(job)
                if isinstance(data, Outcome):  # unreadable input: failed before it ran
                    stopped = finish(job, data) and stop_on_failure
                    continue
                future = client.submit(execute_job, job, dry_run, data, pure=False,
                                       key=f"sketchimo-job-{token}-{job.index}")
                running[future] = job
                pending.add(future)

        try:
            submit_more()
            for future in pending:
                job = running.pop(future)
                try:
                    outcome = future.result()
                except Exception as exc:  # KilledWorker after too many lost workers
                    outcome = crashed(job, exc)
                if finish(job, outcome) and stop_on_failure:
                    stopped = True
                submit_more()
        except BaseException:  # Ctrl-C, a signal: cancel what runs; nothing more is written
            with contextlib.suppress(Exception):
                client.cancel(list(running), force=True)
            raise
    return workers
