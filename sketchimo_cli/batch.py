"""`sketchimo batch`: many clip + spec edits from one YAML manifest, on a backend.

`load_manifest` reads and checks a manifest (format `spec/batch_v1.schema.json`, described in
stroke_specs/BATCH.md) with the stroke spec loader's YAML-with-lines reader and its error
style: every problem is one line `manifest.yaml:LINE: jobs[3].clip: no such file 'x.bvh'`.
All manifest problems are found before anything runs and raised together as one
`ManifestError`; a manifest with any problem runs nothing and writes nothing.

`run_batch` then runs the jobs on a backend (`backends`: this process, a local pool or
Dask), each with `job.run_job`, the job runner `sketchimo edit` uses, so a job takes the
options of `edit` (html, svg_dir, strict, max_residual_px, golden/tol) and gives the same
report (`batch_jobs` lists the job statuses). Backends only compute; this process writes
each job's files as one set once the job is done, so a job that fails writes nothing and no
file is ever half-written. Results come back in manifest order whatever the completion
order; `batch_summary` reports them.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass

from . import signals
from .backends import BatchRun, choose
from .batch_jobs import FAILED_STATUSES, STATUSES, JobResult, Outcome, commit, warned
from .batch_summary import index_html, summary_json, summary_json_text, summary_table
from .errors import InputError
from .fileio import OutputError, atomic_write_text, overwritten_input
from .spec.manifest import (
    BATCH_VERSION,
    Job,
    Manifest,
    ManifestError,
    batch_schema,
    load_manifest,
    parse_manifest,
    with_html_dir,
)

__all__ = ["BATCH_VERSION", "STATUSES", "FAILED_STATUSES", "Job", "Manifest", "ManifestError",
           "JobResult", "BatchResult", "IndexWriteError", "batch_schema", "load_manifest",
           "parse_manifest", "run_batch", "summary_table", "summary_json", "summary_json_text"]


@dataclass
class BatchResult:
    """Every job's result in manifest order, and how the batch ran."""

    manifest: Manifest
    jobs: list[JobResult]
    dry_run: bool
    workers: int
    seconds: float
    backend: str = "inprocess"  # the backend's registered name (backends.BACKENDS)
    interrupted: int | None = None  # the signal that stopped the batch (SIGINT, SIGTERM, SIGHUP)

    @property
    def counts(self) -> dict[str, int]:
        return {s: sum(r.status == s for r in self.jobs) for s in STATUSES}

    @property
    def ok(self) -> bool:
        return all(r.status == "ok" for r in self.jobs)

    @property
    def exit_code(self) -> int:
        """0 when every job is ok, 1 when any failed, 128 + signal number when a signal
        stopped the batch (a bad manifest is exit 2, raised by load_manifest as an InputError
        before anything runs)."""
        if self.interrupted is not None:
            return 128 + self.interrupted
        return 0 if self.ok else 1


def run_batch(manifest: Manifest, jobs: int = 1, keep_going: bool = False,
              dry_run: bool = False,
              progress: Callable[[int, int, JobResult], None] | None = None,
              strict: bool = False, scheduler: str | None = None,
              html_dir: str | os.PathLike | None = None,
              backend: str | None = None) -> BatchResult:
    """Run a manifest's jobs and write their outputs; return every job's result.

    `jobs` is the number of jobs run at a time (1: in this process, one after another).
    Without `keep_going`, no job is started after one fails; with jobs > 1 the jobs already
    started then are finished, written and reported. `dry_run` checks every job (always all
    of them) and writes nothing. `progress(done, total, result)` is called in this process as
    each job finishes (in completion order). `strict=True` makes every job strict (else each
    job's own `strict` holds): a job with any warning fails (status `warned`) and a job that is
    not ok writes no BVH. `backend` names a registered backend (`backends.BACKENDS`; default:
    `dask` with a `scheduler`, `pool` with jobs > 1, else `inprocess`); `scheduler` is the
    Dask cluster (`local[:N]`, `tcp://HOST:PORT` or a scheduler file; see backends.dask).
    The outputs are the same on every backend.

    `html_dir` (or the manifest's `html_dir`) is a folder for each job's HTML report and an
    `index.html` linking them all (IndexWriteError, holding the result, when that one
    file cannot be written after the jobs ran). Where the pool's workers come from a fork
    server or are spawned (not on Linux, see backends.pool), a script calling this with
    jobs > 1 needs the usual `if __name__ == "__main__":` guard.
    """
    if html_dir is not None:
        manifest = with_html_dir(manifest, html_dir)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError("--jobs", f"must be a whole number >= 1 (got {jobs})")
    start = time.perf_counter()
    total = len(manifest.jobs)
    stop_on_failure = not (keep_going or dry_run)
    if strict:
        manifest = dataclasses.replace(manifest, jobs=[dataclasses.replace(j, strict=strict)
                                                       for j in manifest.jobs])
    results: dict[int, JobResult] = {}

    def finish(job: Job, outcome: Outcome) -> bool:
        if job.strict and outcome.result.status == "ok" and outcome.result.warnings:
            warned(outcome.result)  # a dry run (an edit job is judged by run_job)
        def record(result: JobResult) -> None:
            results[job.index] = result

        result = commit(job, outcome, dry_run, record)  # recorded as its files land
        record(result)
        if progress is not None:
            progress(len(results), total, result)
        return result.failed

    chosen = choose(backend, jobs, scheduler)
    run = BatchRun(jobs, dry_run, stop_on_failure, scheduler)
    workers = 1 if chosen.name == "inprocess" else min(jobs, total)  # if a signal comes first
    interrupted = None
    try:  # a signal stops the batch: finished jobs keep their files, the rest is not run
        workers = chosen.run_jobs(manifest.jobs, run, finish)
    except signals.Interrupted as exc:
        interrupted = exc.signum

    first_failed = next((j for j in manifest.jobs if j.index in results
                         and results[j.index].failed), None)
    ordered = []
    for job in manifest.jobs:
        if job.index in results:
            ordered.append(results[job.index])
            continue
        if interrupted is not None:
            message = f"not run: the batch was interrupted ({signal.Signals(interrupted).name})"
        else:
            because = f"{first_failed.path} failed" if first_failed is not None else "stopped"
            message = f"not run: {because} (use --keep-going to run every job)"
        ordered.append(JobResult(job.index, "skipped", message=message))
    result = BatchResult(manifest, ordered, dry_run, workers, time.perf_counter() - start,
                         chosen.name, interrupted)
    if manifest.html_dir is not None and not dry_run and interrupted is None:
        index = os.path.join(manifest.html_dir, "index.html")
        try:
            src = overwritten_input(index, [p for j in manifest.jobs
                                            for p in (j.clip, j.spec, j.golden)])
            if src is not None:
                raise OutputError(index, f"output would overwrite an input ('{src}')")
            atomic_write_text(index, index_html(result))
        except OutputError as exc:  # the jobs ran and wrote their files: keep their results
            raise IndexWriteError(exc, result) from None
        except signals.Interrupted as exc:  # the same: the summary says so, no index
            result.interrupted = exc.signum
    return result


class IndexWriteError(OutputError):
    """The batch's index.html could not be written after its jobs ran (a full disk):
    `result` holds every job's result, so the summary can still be given."""

    def __init__(self, error: OutputError, result: BatchResult):
        super().__init__(error.source, error.message, error.line)
        self.result = result

