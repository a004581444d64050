"""One edit job, the same for `sketchimo edit` and for every job of `sketchimo batch`.

`run_job(JobRequest)` reads the clip and the spec, plans and solves every edit, compares the
result with a golden clip (`check` block, status `regression`), applies the residual gate and
`strict`, decides which files the job writes (BVH, report, HTML, SVGs) and its exit status,
and writes them as one set through `write_files` (or leaves that to the caller).
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import InputError
from .fileio import (
    CWD_GONE,
    STDOUT,
    OutputError,
    atomic_write_text,
    overwritten_input,
    symlink_target,
    working_folder_gone,
    write_files,
)
from .motion.bvh import format_bvh, parse_bvh, read_bvh
from .motion.motion import Motion
from .report.report import ReportContext, RunReport, report_json, run_report
from .spec.model import Spec
from .spec.schema import check_spec_against_motion, load_spec, parse_spec

if TYPE_CHECKING:
    from .pipeline import RunResult

WARNED_EXIT = 4   # --strict and a warning, as `sketchimo validate --strict`


def run_spec(*args, **kwargs) -> RunResult:
    """pipeline.run_spec, imported on first use: info and validate load no solver stack."""
    from .pipeline import run_spec as run

    return run(*args, **kwargs)


def read_inputs(clip, spec_path, lenient: bool = False, data: dict[str, bytes] | None = None
                ) -> tuple[Motion, Spec, list[str]]:
    """The clip and the spec, checked against each other; the warnings so far. `data`, when
    given, holds their bytes already read (keys "clip", "spec"): the paths only name them."""
    if data is not None:  # read by the caller (a batch client)
        motion = parse_bvh(data["clip"], str(clip), lenient=lenient)
        spec = parse_spec(data["spec"], str(spec_path))
    else:
        motion = read_bvh(clip, lenient=lenient)
        spec = load_spec(spec_path)
    warnings = list(motion.warnings)
    warnings += check_spec_against_motion(spec, motion.skeleton, motion.num_frames)
    return motion, spec, warnings


@dataclass
class EditOutcome:
    """A solved run: the run, its typed report (`summary`), the report's JSON form (`report`,
    read-only) and the edited BVH text."""

    run: RunResult
    summary: RunReport
    bvh_text: str
    report: dict = field(init=False)

    def __post_init__(self) -> None:
        self.report = self.summary.to_json()

    @property
    def status(self) -> str:
        return self.summary.status

    @property
    def warnings(self) -> list[str]:
        return self.summary.warnings


def solve_inputs(clip, spec_path, lenient: bool = False, progress=None,
                 data: dict[str, bytes] | None = None) -> tuple[RunResult, str, list[str]]:
    """Read, plan and solve: the run, the edited BVH text and the input warnings."""
    motion, spec, warnings = read_inputs(clip, spec_path, lenient, data)
    run = run_spec(motion, spec, progress=progress)
    return run, format_bvh(run.motion), warnings


def check_residual_limit(value: float) -> None:
    """A residual limit is a finite number > 0 (`--max-residual-px`, a manifest's
    max_residual_px): NaN would turn the check off, 0 px fails every edit."""
    try:
        ok = 0.0 < float(value) < math.inf
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InputError("max_residual_px", f"must be a finite number > 0 (got {value!r})")


def edit_clip(clip: str | os.PathLike, spec_path: str | os.PathLike,
              output: str | os.PathLike | None = None, max_residual_px: float = 3.0,
              lenient: bool = False, progress=None,
              data: dict[str, bytes] | None = None) -> EditOutcome:
    """Apply a spec's edits to a clip; write the result to `output` (atomically) if given.

    `data`, when given, holds the clip's and the spec's bytes (keys "clip", "spec") already
    read, e.g. on a batch client: nothing is then read from disk and the paths only name them.
    """
    check_residual_limit(max_residual_px)
    start = time.perf_counter()
    run, text, warnings = solve_inputs(clip, spec_path, lenient, progress, data)
    context = ReportContext(str(clip), str(spec_path),
                            str(output) if output is not None else None, max_residual_px,
                            input_warnings=warnings, data=data)
    outcome = EditOutcome(run, run_report(run, run.motion.skeleton, context,
                                          time.perf_counter() - start), text)
    if output is not None:
        atomic_write_text(output, text)
    return outcome


def check_against_golden(bvh_text: str, golden: str | os.PathLike, tol: float,
                         names: tuple[str, str] = ("edited", ""),
                         golden_bytes: bytes | None = None) -> dict:
    """Compare the edited BVH text, as it is written, with a golden BVH (world positions, file
    units); `names` name the two clips in the comparison; `golden_bytes` is the golden
    clip already read."""
    from .report.diff import compare_motions

    written = parse_bvh(bvh_text.encode("utf-8", "surrogateescape"), names[0])
    reference = parse_bvh(golden_bytes, str(golden)) if golden_bytes is not None \
        else read_bvh(golden)
    return compare_motions(written, reference, tol, names[0], names[1] or str(golden))


@dataclass
class JobRequest:
    """One job: its inputs, the files it may write and how it is judged.

    `output` is the edited BVH, `report` the JSON report (`-`: stdout), `html` the HTML page,
    `svg_dir` a folder for one SVG per edit (edit-N.svg). `golden` and `tol` compare the
    result with a golden clip; `strict` fails a job on any warning (status `warned`) and
    writes no BVH for a job that is not ok; `overwrite` lets
    the BVH replace an input. `names` says how the report names the clip, spec, output and
    golden (default: as given here); `data` holds the inputs' bytes when the caller has read
    them (keys "clip", "spec", "golden"); `index_page` is the job's HTML page in a batch's
    HTML folder (written beside `html`, with a thumbnail for the batch index)."""

    clip: str
    spec: str
    output: str | None = None
    report: str | None = None
    html: str | None = None
    svg_dir: str | None = None
    golden: str | None = None
    tol: float | None = None
    max_residual_px: float = 3.0
    strict: bool = False
    lenient: bool = False
    overwrite: bool = False
    names: dict[str, str] = field(default_factory=dict)
    data: dict[str, bytes] | None = None
    index_page: str | None = None

    @property
    def paths(self) -> list[str]:
        """The files the job may write (stdout not counted; the SVGs are in svg_dir)."""
        return [p for p in (self.output, self.report, self.html, self.index_page)
                if p and p != STDOUT]

    def name(self, key: str) -> str:
        value = getattr(self, key)
        return self.names.get(key, str(value) if value is not None else "")


@dataclass
class JobOutcome:
    """What a job came to: its status, the report, the files it writes and its exit code."""

    status: str              # ok, regression, or a failure: residual_over_limit, ... warned
    edit_status: str         # the edits' own status, before the golden comparison
    edit: EditOutcome
    check: dict | None       # the whole comparison with the golden clip, when asked
    files: list[tuple[str, str]]   # (path, text) in writing order
    strict_dropped_bvh: bool = False
    thumbnail: str | None = None   # an SVG of the first edit, with `index_page`

    @property
    def report(self) -> dict:
        return self.edit.report

    @property
    def bvh_text(self) -> str:
        return self.edit.bvh_text

    @property
    def warnings(self) -> list[str]:
        return self.edit.warnings

    @property
    def failed(self) -> bool:
        return self.status != "ok"

    @property
    def exit_code(self) -> int:
        """0 ok; 3 an edit missed its stroke or a pin, or the solver failed; 1 a regression;
        4 (strict) a warning."""
        codes = {"ok": 0, "regression": 1, "warned": WARNED_EXIT}
        return codes.get(self.status, 3)

    @property
    def message(self) -> str | None:
        """One line saying why the job failed (None when it is ok)."""
        summary = self.edit.summary
        failed = [e for e in summary.edits if e.status == "solver_failed"]
        if failed:
            e = failed[0]
            return f"edit {e.edit}: the solver failed ({e.figures.solver.status})"
        over = [e for e in summary.edits if e.status == "residual_over_limit"]
        if over:
            e = max(over, key=lambda e: e.gate.value)
            where = f", worst {e.gate.worst}" if e.gate.worst is not None else ""
            return (f"edit {e.edit}: max stroke residual ({e.gate.figure}) "
                    f"{e.gate.value:.3f} px is over {summary.max_residual_px:g} px{where}")
        missed = [(e, p) for e in summary.edits for p in e.figures.pins or [] if not p.met]
        if missed:
            e, pin = missed[0]
            return (f"edit {e.edit}: pin on {pin.joint} missed by "
                    f"{100 * pin.error.of_height:.3f}% of height")
        if self.status == "warned":
            return (f"--strict: {len(self.warnings)} warning(s), first: {self.warnings[0]}")
        if self.status == "regression" and self.check is not None:
            c = self.check
            worst = c["worst"]
            return (f"differs from golden '{c['b']}' by {c['max']:.6g} (at {worst['joint']} "
                    f"frame {worst['frame']}), over tol {c['tol']:g}, on "
                    f"{c['frames_over_count']} of {c['frames']} frames")
        return None


def check_output_path(output: str | os.PathLike, inputs: list[str | os.PathLike],
                      overwrite: bool = False, offer_overwrite: bool = False) -> None:
    """Refuse to write over an input (unless asked) or into a folder that does not exist;
    `offer_overwrite`: the message names --overwrite (only commands that have it)."""
    out = Path(output)
    if not out.is_absolute() and working_folder_gone():
        raise OutputError(str(output), f"cannot write: {CWD_GONE}")
    if out.is_symlink():
        symlink_target(str(output))  # a loop of links: one line now, not after the solve
    if out.is_dir():
        raise InputError(str(output), "is a directory, not a file to write")
    for src in inputs:
        if not overwrite and out.exists() and Path(src).exists() and out.samefile(src):
            raise InputError(str(output), "output would overwrite an input" + (
                " (use --overwrite to allow it)" if offer_overwrite else f" ('{src}')"))
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(str(output), f"output folder '{parent}' does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(str(output), f"output folder '{parent}' is not writable")


def check_outputs(request: JobRequest) -> None:
    """Before anything runs: every output can be written, none replaces an input (only the
    BVH may, with `overwrite`), no two are the same file, and the SVG folder exists."""
    if [request.output, request.report, request.html].count(STDOUT) > 1:
        raise InputError(STDOUT, "only one output can be '-' (stdout)")
    files = request.paths
    inputs = [request.clip, request.spec] + ([request.golden] if request.golden else [])
    for path in files:
        check_output_path(path, inputs, overwrite=request.overwrite and path == request.output,
                          offer_overwrite=path == request.output)
    if len(set(files)) != len(files):
        raise InputError(files[0], "two outputs would be the same file")
    if request.svg_dir is not None and not os.path.isdir(request.svg_dir):
        raise InputError(request.svg_dir, "--svg-dir folder does not exist")


def run_job(request: JobRequest, write: bool = True,
            progress: Callable[[int, int], None] | None = None) -> JobOutcome:
    """Run one job; write its files as one set when `write` (else the caller writes
    `outcome.files` with `write_files`). Bad input raises InputError; a failed edit or a
    regression is the outcome's status, never an exception."""
    if request.golden is not None and request.tol is None:
        raise InputError(request.golden, "a golden clip needs a tolerance (tol, in the "
                         "clip's units)")
    check_residual_limit(request.max_residual_px)
    start = time.perf_counter()
    run, text, warnings = solve_inputs(request.clip, request.spec, request.lenient, progress,
                                       request.data)
    check = None
    if request.golden is not None:
        check = check_against_golden(text, request.golden, request.tol,
                                     (request.name("output") or "edited",
                                      request.name("golden")),
                                     (request.data or {}).get("golden"))
    context = ReportContext(request.name("clip"), request.name("spec"),
                            request.name("output") if request.output is not None else None,
                            request.max_residual_px, check, request.strict, warnings,
                            request.data)
    summary = run_report(run, run.motion.skeleton, context, time.perf_counter() - start)
    edited = EditOutcome(run, summary, text)
    report = edited.report
    edit_status = summary.edit_status
    status = summary.status
    files: list[tuple[str, str]] = []
    dropped = request.strict and status != "ok"
    if request.output is not None and not dropped:
        files.append((request.output, edited.bvh_text))
    if request.report is not None:
        files.append((request.report, report_json(report)))
    page = thumbnail = None
    if request.index_page is not None or request.html is not None or request.svg_dir:
        # the pictures' modules load only when a picture is asked for
        from .report.job_pictures import edit_svgs, html_page, html_page_and_thumbnail
    if request.index_page is not None:
        page, thumbnail = html_page_and_thumbnail(edited)
    elif request.html is not None:
        page = html_page(edited)
    for path in (request.html, request.index_page):
        if path is not None:
            files.append((path, page))
    if request.svg_dir is not None:
        for i, picture in enumerate(edit_svgs(edited)):
            files.append((os.path.join(request.svg_dir, f"edit-{i}.svg"), picture))
    inputs = [request.clip, request.spec, request.golden]
    for path, _ in files:  # the pictures too (an SVG folder's edit-0.svg linked to the clip)
        src = overwritten_input(path, inputs) if path != STDOUT else None
        if src is not None and not (request.overwrite and path == request.output):
            raise InputError(path, f"output would overwrite an input ('{src}')")
    outcome = JobOutcome(status, edit_status, edited, check, files, dropped, thumbnail)
    if write:
        write_files(files)
    return outcome

