"""`sketchimo batch`: many clip + spec edits from one YAML manifest, in worker processes.

`load_manifest` reads and checks a manifest (format `spec/batch_v1.schema.json`, described in
stroke_specs/BATCH.md) with the stroke spec loader's YAML-with-lines reader and its error
style: every problem is one line `manifest.yaml:LINE: jobs[3].clip: no such file 'x.bvh'`.
All manifest problems are found before anything runs and raised together as one
`ManifestError`; a manifest with any problem runs nothing and writes nothing.

`run_batch` then runs the jobs, each with `job.run_job`, the job runner `sketchimo edit`
uses (in this process with jobs=1, in worker processes otherwise), so a job takes the options
of `edit` (html, svg_dir, strict, max_residual_px, golden/tol) and gives the same report.
Workers only compute; the parent writes each job's files as one set once the job is done
(`job.write_files`), so a job that fails writes nothing and no file is ever half-written.
Results come back in manifest order whatever the completion order; `summary_table` and
`summary_json` report them.

Job statuses:

  ok                   the edit landed on every stroke (and matched its golden clip)
  residual_over_limit  an edit's largest stroke residual stays over max_residual_px
  solver_failed        IPOPT did not converge on an edit
  pin_missed           a pin of an edit is missed by more than its tolerance
  regression           the edited clip differs from its golden clip by more than tol
  warned               strict: the job is otherwise ok but warned
  error                bad input in that job (the one-line message says what), or a crash
  skipped              not run: an earlier job failed and keep_going was not asked for

Like `sketchimo edit`, the BVH and the report are still written for residual_over_limit,
solver_failed and regression (strict writes no BVH for the first two), but the job counts as
failed. An `error` or `skipped` job writes nothing.
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import forkserver, resource_tracker

from . import signals
from .errors import BVHError, InputError, SpecError
from .fileio import atomic_write_text
from .job import JobRequest, run_job, write_files
from .jsonout import strict_json
from .spec.manifest import (
    BATCH_VERSION,
    OUTPUT_KEYS,
    PATH_KEYS,
    Job,
    Manifest,
    ManifestError,
    batch_schema,
    load_manifest,
    page_name,
    parse_manifest,
    with_html,
)

__all__ = ["BATCH_VERSION", "STATUSES", "FAILED_STATUSES", "Job", "Manifest", "ManifestError",
           "JobResult", "BatchResult", "batch_schema", "load_manifest", "parse_manifest",
           "run_batch", "summary_table", "summary_json", "summary_json_text"]

SUMMARY_VERSION = 1
STATUSES = ("ok", "residual_over_limit", "solver_failed", "pin_missed", "regression", "warned",
            "error", "skipped")
FAILED_STATUSES = frozenset(STATUSES) - {"ok"}
_EDITED = STATUSES[:-2]  # the edit ran (files are written)
@dataclass
class JobResult:
    """What became of one job. Paths (`written`) are as the manifest gave them."""

    index: int
    status: str
    message: str | None = None
    edit_status: str | None = None      # the edits' own status (before golden), if they ran
    edits: int | None = None            # edits in the spec
    residual_px: float | None = None    # largest stroke residual after the solve, all edits
    golden: dict | None = None          # the comparison with the golden clip (compact)
    warnings: list[str] = field(default_factory=list)
    written: list[str] = field(default_factory=list)
    seconds: float | None = None
    report: dict | None = None          # the full edit report (not part of the summary)
    thumbnail: str | None = None        # a small SVG of the first edit, for the HTML index

    @property
    def failed(self) -> bool:
        return self.status in FAILED_STATUSES


@dataclass
class BatchResult:
    """Every job's result in manifest order, and how the batch ran."""

    manifest: Manifest
    jobs: list[JobResult]
    dry_run: bool
    workers: int
    seconds: float
    backend: str = "local"      # "local" (this process or a process pool) or "dask"
    interrupted: int | None = None  # the signal that stopped the batch (SIGINT, SIGTERM)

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


@dataclass
class _Outcome:
    """A worker's answer: the result plus the files the parent is to write."""

    result: JobResult
    files: list[tuple[str, str]] | None = None


def read_job_inputs(job: Job) -> dict[str, bytes]:
    """The bytes of a job's clip, spec and golden clip, read here (on the batch client), so a
    worker, local or remote, needs no shared file system. Raises InputError as the readers do."""
    from .fileio import read_input

    data = {}
    for key, error, what in (("clip", BVHError, "a BVH file"), ("spec", SpecError,
                             "a stroke spec"), ("golden", BVHError, "a BVH file")):
        path = getattr(job, key)
        if path is not None:
            data[key] = read_input(path, what, error)
    return data


def prepare_job(job: Job) -> dict[str, bytes] | _Outcome:
    """A job's input bytes, or the error outcome of a job whose inputs cannot be read."""
    try:
        return read_job_inputs(job)
    except InputError as exc:
        return _Outcome(JobResult(job.index, "error", message=exc.one_line(), seconds=0.0))


def execute_job(job: Job, dry_run: bool, data: dict[str, bytes]) -> _Outcome:
    """Run one job from its input bytes (in a worker process, a Dask worker or this process):
    the one job runner of every backend. Never raises for a job's failure."""
    start = time.perf_counter()
    try:
        outcome = _validate_job(job, data) if dry_run else _edit_job(job, data)
    except InputError as exc:
        outcome = _Outcome(JobResult(job.index, "error", message=exc.one_line()))
    except Exception as exc:  # a crash in one job must not take the batch down
        outcome = _Outcome(JobResult(job.index, "error",
                                     message=f"internal error: {type(exc).__name__}: {exc}"))
    outcome.result.seconds = time.perf_counter() - start
    return outcome


def _request(job: Job, data: dict[str, bytes] | None = None) -> JobRequest:
    """The job as the job runner takes it (`data`: its input bytes, read by the batch
    client); files are named as the manifest names them."""
    return JobRequest(job.clip, job.spec, job.output, job.report, job.html, job.svg_dir,
                      job.golden, job.tol, job.max_residual_px, job.strict,
                      names=dict(job.given), data=data, index_page=job.page)


def _edit_job(job: Job, data: dict[str, bytes]) -> _Outcome:
    outcome = run_job(_request(job, data), write=False)
    report = outcome.report
    residuals = [e["gate"]["value"] for e in report["edits"]]
    result = JobResult(job.index, outcome.status, message=outcome.message,
                       edit_status=outcome.edit_status, edits=len(report["edits"]),
                       residual_px=max(residuals) if residuals else None,
                       warnings=list(outcome.warnings), report=report,
                       thumbnail=outcome.thumbnail)
    if outcome.check is not None:
        result.golden = _compact_diff(outcome.check)
    return _Outcome(result, outcome.files)


def _warned(result: JobResult) -> None:
    """A strict job that is ok but warned fails with status `warned`."""
    result.status = "warned"
    result.message = f"--strict: {len(result.warnings)} warning(s), first: {result.warnings[0]}"


def _compact_diff(diff: dict) -> dict:
    keep = ("tol", "within_tolerance", "max", "rms", "worst", "joints_over",
            "frames_over_count", "frames_over_ranges", "warnings")
    return {"golden": diff["b"], **{k: diff[k] for k in keep}}


def _validate_job(job: Job, data: dict[str, bytes]) -> _Outcome:
    """Dry run: read the clip and the spec, check them together, build every edit's sketch
    space on the input clip, and check the golden clip is comparable with the clip."""
    from . import api
    from .motion.bvh import parse_bvh
    from .spec.schema import check_spec_against_motion, parse_spec

    motion = parse_bvh(data["clip"], job.clip)
    spec = parse_spec(data["spec"], job.spec)
    warnings = list(motion.warnings)
    warnings += check_spec_against_motion(spec, motion.skeleton, motion.num_frames)
    run = api.run_spec(motion, spec, solve=False)
    warnings += run.warnings
    if job.golden is not None:
        from .report.diff import check_comparable

        check_comparable(motion, parse_bvh(data["golden"], job.golden), job.given["clip"],
                         job.given["golden"])
    return _Outcome(JobResult(job.index, "ok", edits=len(spec.edits), warnings=warnings))


def crashed(job: Job, exc: BaseException) -> _Outcome:
    """The error outcome of a job whose worker died or whose result did not come back."""
    if isinstance(exc, BrokenProcessPool) or type(exc).__name__ == "KilledWorker":
        message = "the worker process running this job ended unexpectedly (killed, or out of " \
                  "memory?)"
    else:
        message = f"internal error: {type(exc).__name__}: {exc}"
    return _Outcome(JobResult(job.index, "error", message=message))


def _commit(job: Job, outcome: _Outcome, dry_run: bool) -> JobResult:
    """Write a finished job's files (in the parent, as one set); a job that cannot write all
    of them leaves none of its new files."""
    result = outcome.result
    if dry_run or result.status not in _EDITED or outcome.files is None:
        return result
    try:
        write_files(outcome.files)
    except InputError as exc:  # fileio.OutputError: nothing of the job was written
        result.status = "error"
        result.message = exc.one_line()
        return result
    result.written = [_given_name(job, path) for path, _ in outcome.files]
    return result


def _given_name(job: Job, path: str) -> str:
    """A written file as the manifest names it."""
    for key in OUTPUT_KEYS:
        if getattr(job, key) == path:
            return job.given[key]
    if path == job.page:
        return page_name(job)
    return os.path.join(job.given["svg_dir"], os.path.basename(path))


def run_batch(manifest: Manifest, jobs: int = 1, keep_going: bool = False,
              dry_run: bool = False,
              progress: Callable[[int, int, JobResult], None] | None = None,
              strict: bool = False, scheduler: str | None = None,
              html: str | os.PathLike | None = None) -> BatchResult:
    """Run a manifest's jobs and write their outputs; return every job's result.

    `jobs` is the number of worker processes (1: run in this process, one after another).
    Without `keep_going`, no job is started after one fails; with jobs > 1 the jobs already
    running then are finished, written and reported. `dry_run` checks every job (always all
    of them) and writes nothing. `progress(done, total, result)` is called in this process as
    each job finishes (in completion order). `strict=True` makes every job strict (else each
    job's own `strict` holds): a job with any warning fails (status `warned`) and a job that is
    not ok writes no BVH. `scheduler` runs the jobs on Dask instead of a local pool
    (`local[:N]`, `tcp://HOST:PORT` or a scheduler file; see dask_backend); the outputs are the
    same either way.

    With jobs > 1 the workers are spawned (not forked) processes, so a script calling this
    needs the usual `if __name__ == "__main__":` guard. `html` (or the manifest's `html`)
    is a folder for each job's HTML report and an `index.html` linking them all.
    """
    if html is not None:
        manifest = with_html(manifest, html)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError("--jobs", f"must be a whole number >= 1 (got {jobs})")
    start = time.perf_counter()
    total = len(manifest.jobs)
    workers = min(jobs, total)
    stop_on_failure = not (keep_going or dry_run)
    if strict:
        manifest = dataclasses.replace(manifest, jobs=[dataclasses.replace(j, strict=strict)
                                                       for j in manifest.jobs])
    results: dict[int, JobResult] = {}

    def finish(job: Job, outcome: _Outcome) -> bool:
        if job.strict and outcome.result.status == "ok" and outcome.result.warnings:
            _warned(outcome.result)  # a dry run (an edit job is judged by run_job)
        result = _commit(job, outcome, dry_run)
        results[job.index] = result
        if progress is not None:
            progress(len(results), total, result)
        return result.failed

    backend = "local"
    interrupted = None
    try:  # a signal stops the batch: finished jobs keep their files, the rest is not run
        if scheduler is not None:
            from . import dask_backend

            backend = "dask"
            workers = dask_backend.run_jobs(manifest.jobs, scheduler, dry_run, stop_on_failure,
                                            finish)
        elif workers <= 1:
            for job in manifest.jobs:
                data = prepare_job(job)
                outcome = data if isinstance(data, _Outcome) else execute_job(job, dry_run, data)
                if finish(job, outcome) and stop_on_failure:
                    break
        else:
            _run_pool(manifest.jobs, workers, dry_run, stop_on_failure, finish)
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
                         backend, interrupted)
    if manifest.html is not None and not dry_run and interrupted is None:

        atomic_write_text(os.path.join(manifest.html, "index.html"), index_html(result))
    return result


def index_html(result: BatchResult) -> str:
    """The batch's HTML index: a row per job (thumbnail, status, residuals, time, link)."""
    from .report.pictures import index_page

    rows = []
    for job, r in zip(result.manifest.jobs, result.jobs):
        edits = (r.report or {}).get("edits", [])
        before = [e["residual_px"]["before"]["max"] for e in edits]
        written = page_name(job) in r.written
        rows.append({"name": f"{job.index}: {job.given.get('output')}", "status": r.status,
                     "error": r.message if r.failed else None,
                     "residual_before": max(before) if before else None,
                     "residual_after": r.residual_px, "seconds": r.seconds,
                     "thumbnail": r.thumbnail if written else None,
                     "report": page_name(job) if written else None})
    return index_page(rows, f"SketchiMo batch: {result.manifest.path}")


def _new_pool(workers: int) -> ProcessPoolExecutor:
    """Workers forked from a fork server that has already imported the editor (so a worker
    starts in milliseconds, not the ~0.65 s of a fresh interpreter's imports), never from
    this process, which may already run BLAS threads. Spawned where there is no fork server."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["sketchimo_cli.api", "sketchimo_cli.batch"])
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


def _run_pool(jobs: list[Job], workers: int, dry_run: bool, stop_on_failure: bool,
              finish: Callable[[Job, _Outcome], bool]) -> None:
    """At most `workers` jobs in flight, submitted in manifest order; none submitted after a
    failure when stop_on_failure. A pool whose worker died is replaced."""
    queue = list(jobs)
    running: dict[Future, Job] = {}
    pool = _new_pool(workers)
    stopped = False
    try:
        while True:
            while not stopped and queue and len(running) < workers:
                job = queue.pop(0)
                data = prepare_job(job)
                if isinstance(data, _Outcome):  # unreadable input: failed before it ran
                    stopped = finish(job, data) and stop_on_failure
                    continue
                try:
                    running[pool.submit(execute_job, job, dry_run, data)] = job
                except BrokenProcessPool:
                    queue.insert(0, job)
                    break
            if not running:
                if stopped or not queue:
                    break
                pool.shutdown(wait=True)  # broken: start over with a fresh pool
                pool = _new_pool(workers)
                continue
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=lambda f: running[f].index):
                job = running.pop(fut)
                try:
                    outcome = fut.result()
                except Exception as exc:  # BrokenProcessPool, or an unpicklable result
                    outcome = crashed(job, exc)
                if finish(job, outcome) and stop_on_failure:
                    stopped = True
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)


# --------------------------------------------------------------------------- summaries

def _fmt(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def summary_table(result: BatchResult) -> str:
    """Aligned text: one row per job, then the failed jobs' messages and a count line."""
    header = ("job", "clip", "spec", "status", "residual px", "seconds")
    rows = [header]
    for job, r in zip(result.manifest.jobs, result.jobs):
        rows.append((str(job.index), job.name("clip") or "", job.name("spec") or "",
                     r.status, _fmt(r.residual_px, 3), _fmt(r.seconds, 2)))
    widths = [max(len(row[c]) for row in rows) for c in range(len(header))]
    right = {0, 4, 5}
    lines = []
    for row in rows:
        cells = [cell.rjust(w) if c in right else cell.ljust(w)
                 for c, (cell, w) in enumerate(zip(row, widths))]
        lines.append("  ".join(cells).rstrip())
    for job, r in zip(result.manifest.jobs, result.jobs):
        if r.failed and r.status != "skipped" and r.message:
            where = f" (line {job.line})" if job.line is not None else ""
            lines.append(f"{job.path}{where}: {r.status}: {r.message}")
    counts = ", ".join(f"{n} {s.replace('_', ' ')}" for s, n in result.counts.items() if n)
    mode = "dry run, nothing written; " if result.dry_run else ""
    plural = "s" if result.workers != 1 else ""
    lines.append(f"{len(result.jobs)} job{'s' if len(result.jobs) != 1 else ''}: {counts} "
                 f"({mode}{result.seconds:.2f} s, {result.workers} worker{plural})")
    return "\n".join(lines) + "\n"


def summary_json(result: BatchResult) -> dict:
    """The JSON summary. Everything that depends on the run rather than on the inputs (times,
    the number of workers) is under the one key `timings`, so a CI can drop it and compare."""
    jobs = []
    for job, r in zip(result.manifest.jobs, result.jobs):
        jobs.append({
            "index": job.index,
            "line": job.line,
            **{k: job.given.get(k) for k in PATH_KEYS},
            "tol": job.tol,
            "max_residual_px": job.max_residual_px,
            "status": r.status,
            "message": r.message,
            "edit_status": r.edit_status,
            "edits": r.edits,
            "residual_px": r.residual_px,
            "golden_diff": r.golden,
            "warnings": list(r.warnings),
            "written": list(r.written),
        })
    return {
        "sketchimo_batch_summary": SUMMARY_VERSION,
        "manifest": result.manifest.path,
        "dry_run": result.dry_run,
        "ok": result.ok,
        "counts": result.counts,
        "jobs": jobs,
        "timings": {"total_s": result.seconds, "workers": result.workers,
                    "jobs": [{"index": r.index, "seconds": r.seconds} for r in result.jobs]},
    }


def summary_json_text(result: BatchResult) -> str:
    """`summary_json` as stable text: fixed indentation, a final newline."""
    return strict_json(summary_json(result), indent=2) + "\n"
