"""Batch backends, looked up by name (`sketchimo batch --backend NAME`): one module each,
one line each below.

A backend module has `run_jobs(jobs, run, finish) -> int`: it runs every job of `jobs` (in
manifest order, none started after a failure when `run.stop_on_failure`) through
`batch_jobs.execute_job`, calls `finish(job, outcome)` in this process as each one ends
(True: the job failed) and returns the number of workers it used. `finish` writes the job's
files, so a backend only computes. It may also have `prepare(jobs)`, called as early as
possible (before the manifest is read) to start what takes a while (the pool's workers or
fork server), and then `release()`, called when the command ends, for whatever of it no
batch took.
A backend is imported only when a batch uses it.

Adding a backend: its module here, a line in `BACKENDS`, a section in stroke_specs/BATCH.md.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..errors import InputError

if TYPE_CHECKING:
    from ..batch_jobs import Outcome
    from ..spec.manifest import Job

Finish = Callable[["Job", "Outcome"], bool]


@dataclass(frozen=True)
class BatchRun:
    """How a batch runs, as every backend is told."""

    jobs: int                   # --jobs: jobs at a time (a local pool's processes)
    dry_run: bool = False
    stop_on_failure: bool = True
    scheduler: str | None = None  # dask: local[:N], tcp://HOST:PORT or a scheduler file


@dataclass(frozen=True)
class Backend:
    """A registered backend: its name, its module and a line for --help."""

    name: str
    module: str
    summary: str

    def run_jobs(self, jobs: list[Job], run: BatchRun, finish: Finish) -> int:
        """Run the jobs on this backend; returns the number of workers used."""
        return importlib.import_module(self.module).run_jobs(jobs, run, finish)

    def prepare(self, jobs: int) -> None:
        """Start what the backend needs for `jobs` jobs at a time, now (may do nothing)."""
        start = getattr(importlib.import_module(self.module), "prepare", None)
        if start is not None:
            start(jobs)

    def release(self) -> None:
        """End what `prepare` started and no batch took (the manifest was bad, say)."""
        module = importlib.import_module(self.module)
        if hasattr(module, "release"):
            module.release()


BACKENDS: dict[str, Backend] = {b.name: b for b in (
    Backend("inprocess", f"{__name__}.inprocess", "this process, one job after another"),
    Backend("pool", f"{__name__}.pool", "--jobs processes of this machine"),
    Backend("dask", f"{__name__}.dask", "a Dask cluster (--scheduler; default local:JOBS)"),
)}

__all__ = ["BACKENDS", "Backend", "BatchRun", "Finish", "backend", "choose", "release_early",
           "start_early"]


def backend(name: str) -> Backend:
    """The backend registered under a name."""
    try:
        return BACKENDS[name]
    except KeyError:
        raise InputError("--backend", f"unknown backend '{name}' (known: "
                         f"{', '.join(BACKENDS)})") from None


def choose(name: str | None, jobs: int, scheduler: str | None) -> Backend:
    """The backend a batch runs on: `name` if given, else dask with a scheduler, the pool
    with jobs > 1 and this process otherwise."""
    if name is None:
        name = "dask" if scheduler is not None else "pool" if jobs > 1 else "inprocess"
    if scheduler is not None and name != "dask":
        raise InputError("--scheduler", f"is for the dask backend, not '{name}'")
    return backend(name)


_VALUED = {"-j", "--jobs", "--backend", "--scheduler", "--junit", "--html-dir", "--html"}


def start_early(argv: list[str]) -> None:
    """For `sketchimo batch ... --jobs N` (N > 1, the pool): start the pool's workers before
    the CLI itself loads (click and the commands), so they import the editor meanwhile. Read
    from the words alone, as a guess: `sketchimo batch` starts the workers itself when this
    did not, and ends those it started when no batch takes them (`release`)."""
    if argv[:1] != ["batch"]:
        return
    jobs, name = 1, None
    words = iter(argv[1:])
    for word in words:
        if word == "--" or word in ("-h", "--help", "--scheduler") or \
                word.startswith("--scheduler="):
            return
        option, eq, value = word.partition("=")
        if option in _VALUED and not eq:
            value = next(words, None)
        elif word.startswith("-j") and not word.startswith("--") and len(word) > 2:
            option, value = "-j", word[2:]
        if option in ("-j", "--jobs"):
            if value is None or not value.isdigit() or not value.isascii():
                return
            jobs = int(value)
        elif option == "--backend":
            name = value
    if jobs > 1 and name in (None, "pool"):
        BACKENDS["pool"].prepare(jobs)


def release_early() -> None:
    """End the workers `start_early` started (the batch runs on another backend)."""
    pool = sys.modules.get(f"{__name__}.pool")
    if pool is not None:
        pool.release()
