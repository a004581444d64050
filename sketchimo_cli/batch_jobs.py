"""One batch job, the same on every backend: its result, running it from its input bytes
(`execute_job`, in this process or a worker) and writing its files here (`commit`).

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

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from . import signals
from .errors import BVHError, InputError, SpecError
from .spec.manifest import OUTPUT_KEYS, Job, page_name

if TYPE_CHECKING:
    from .job import JobRequest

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
class Outcome:
    """A job's answer: the result plus the files this process is to write."""

    result: JobResult
    files: list[tuple[str, bytes]] | None = None  # encoded where the job ran (`_encoded`)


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


def prepare_job(job: Job) -> dict[str, bytes] | Outcome:
    """A job's input bytes, or the error outcome of a job whose inputs cannot be read."""
    try:
        return read_job_inputs(job)
    except InputError as exc:
        return Outcome(JobResult(job.index, "error", message=exc.one_line(), seconds=0.0))


def run_here(job: Job, dry_run: bool) -> Outcome:
    """Read a job's inputs and run it in this process."""
    data = prepare_job(job)
    return data if isinstance(data, Outcome) else execute_job(job, dry_run, data)


def execute_job(job: Job, dry_run: bool, data: dict[str, bytes]) -> Outcome:
    """Run one job from its input bytes (in a worker process, a Dask worker or this process):
    the one job runner of every backend. Never raises for a job's failure."""
    start = time.perf_counter()
    try:
        outcome = _validate_job(job, data) if dry_run else _edit_job(job, data)
    except InputError as exc:
        outcome = Outcome(JobResult(job.index, "error", message=exc.one_line()))
    except Exception as exc:  # a crash in one job must not take the batch down
        signals.raise_pending()  # unless it is a signal's, wrapped by Python: stop the batch
        outcome = Outcome(JobResult(job.index, "error",
                                    message=f"internal error: {type(exc).__name__}: {exc}"))
    outcome.result.seconds = time.perf_counter() - start
    return outcome


def _request(job: Job, data: dict[str, bytes] | None = None) -> JobRequest:
    """The job as the job runner takes it (`data`: its input bytes, read by the batch
    client); files are named as the manifest names them."""
    from .job import JobRequest

    return JobRequest(job.clip, job.spec, job.output, job.report, job.html, job.svg_dir,
                      job.golden, job.tol, job.max_residual_px, job.strict,
                      names=dict(job.given), data=data, index_page=job.page)


def _edit_job(job: Job, data: dict[str, bytes]) -> Outcome:
    from .job import run_job  # on first use: a batch's own process starts without the editor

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
    return Outcome(result, _encoded(outcome.files))


def _encoded(files: list[tuple[str, str | bytes]] | None) -> list[tuple[str, bytes]] | None:
    """The files' text as the bytes to write, encoded by the process that ran the job (a
    worker, in parallel): a result then crosses the pipe as bytes, which the batch's own
    process neither decodes from pickle's UTF-8 nor encodes again (~6 ms a job of a 2 MB
    clip, in the one process every worker waits on)."""
    if files is None:
        return None
    from .fileio import TEXT_ENCODING, TEXT_ERRORS

    return [(path, text.encode(TEXT_ENCODING, TEXT_ERRORS) if isinstance(text, str) else text)
            for path, text in files]


def warned(result: JobResult) -> None:
    """A strict job that is ok but warned fails with status `warned`."""
    result.status = "warned"
    result.message = f"--strict: {len(result.warnings)} warning(s), first: {result.warnings[0]}"


def _compact_diff(diff: dict) -> dict:
    keep = ("tol", "within_tolerance", "max", "rms", "worst", "joints_over",
            "frames_over_count", "frames_over_ranges", "warnings")
    return {"golden": diff["b"], **{k: diff[k] for k in keep}}


def _validate_job(job: Job, data: dict[str, bytes]) -> Outcome:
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
    return Outcome(JobResult(job.index, "ok", edits=len(spec.edits), warnings=warnings))


def crashed(job: Job, exc: BaseException) -> Outcome:
    """The error outcome of a job whose worker died or whose result did not come back."""
    if type(exc).__name__ in ("WorkerDied", "BrokenProcessPool", "KilledWorker"):
        message = "the worker process running this job ended unexpectedly (killed, or out of " \
                  "memory?)"
    else:
        message = f"internal error: {type(exc).__name__}: {exc}"
    return Outcome(JobResult(job.index, "error", message=message))


def commit(job: Job, outcome: Outcome, dry_run: bool,
           record: Callable[[JobResult], None] | None = None) -> JobResult:
    """Write a finished job's files (in this process, as one set); a job that cannot write
    all of them leaves none of its new files. `record(result)` runs as soon as the files are
    renamed, before a signal held during the renames stops the batch (so the summary counts
    a job whose files are there)."""
    result = outcome.result
    if dry_run or result.status not in _EDITED or outcome.files is None:
        return result
    from .fileio import write_files  # not .job: the batch's own process loads no editor

    def written() -> None:
        result.written = [_given_name(job, path) for path, _ in outcome.files]
        if record is not None:
            record(result)

    try:
        write_files(outcome.files, written)
    except InputError as exc:  # fileio.OutputError: nothing of the job was written
        result.status = "error"
        result.message = exc.one_line()
    return result


def _given_name(job: Job, path: str) -> str:
    """A written file as the manifest names it."""
    for key in OUTPUT_KEYS:
        if getattr(job, key) == path:
            return job.given[key]
    if path == job.page:
        return page_name(job)
    return os.path.join(job.given["svg_dir"], os.path.basename(path))
