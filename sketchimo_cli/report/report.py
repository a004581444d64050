"""The versioned JSON report of an edit run, typed (`RunReport`, `EditReport`, each edit's
`solve.result.EditFigures`) and built once by `run_report`; `RunReport.to_json()` is its one
JSON form (`figures_json` that of the typed figures) and `report_json` its text. Everything
but `timings` is deterministic, so a CI job can drop that one key and compare reports byte
for byte."""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..brushes import brush
from ..fileio import input_sha256, sha256
from ..jsonout import strict_json
from ..motion.skeleton import UNIT_METRES
from ..solve.result import CONTACT_STAY_TOL, BrushFigures, EditFigures

REPORT_SCHEMA_VERSION = 1
PATH_KINDS = ("joint_path", "average_path")
SHAPE_MIN_FRAMES = 8


def file_sha256(path: str | os.PathLike) -> str:
    return input_sha256(path)


def gated_residual(figures: EditFigures) -> tuple[str, float]:
    """The figure `--max-residual-px` gates and its value: for a line brush on a path (of at
    least SHAPE_MIN_FRAMES full-weight frames) or on a body line, the symmetric Hausdorff
    distance to the conditioned stroke; on a shorter path (too few frames to show the stroke's
    shape between them), the largest per-frame residual over its full-weight frames (a
    stroke point farther than the limit from the edited path is a warning there:
    `_coverage_warnings`); either way the eased range ends are apart (`shape_px.eased_ends`);
    likewise for a relational line of three or more joints (a polyline: its shape). For a
    two-joint relational line (two points) and for the path brushes, the largest per-vertex
    distance to the goals."""
    shape = figures.shape_px
    if shape and (figures.target.kind == "body_line" or (
            figures.target.kind == "relational_line" and len(figures.target.joints) >= 3)):
        return "shape_px.hausdorff", float(shape.hausdorff)
    if shape and figures.target.kind in PATH_KINDS:
        first, last = shape.frames
        if last - first + 1 >= SHAPE_MIN_FRAMES:
            return "shape_px.hausdorff", float(shape.hausdorff)
        full = [r for f, r in zip(figures.per_frame.frames, figures.per_frame.residual_px)
                if first <= f <= last]
        if full:
            return "per_frame.residual_px", float(max(full))
    return "residual_px.after.max", float(figures.residual_px.after.max)


GATE_WORDS = {"shape_px.hausdorff": "Hausdorff distance",
              "per_frame.residual_px": "max residual (full-weight frames)",
              "residual_px.after.max": "max residual"}
"""The gated figures in words, as the status lines, the HTML and SVG reports name them."""

EXIT_CODES = {"ok": 0, "regression": 1, "warned": 4}
"""A run status's exit code (any other status exits 3), as `job.JobOutcome.exit_code`."""


def gate_words(figure: str) -> str:
    return GATE_WORDS.get(figure, figure)


def gate_text(gate) -> str:
    """A gate in one phrase: `Hausdorff distance 1.31 px <= 3 px` (or `> 3 px`); `gate` is a
    `Gate` or its JSON dict."""
    get = gate.get if isinstance(gate, dict) else lambda k: getattr(gate, k)
    value, limit = float(get("value")), float(get("limit"))
    return (f"{gate_words(str(get('figure')))} {value:.2f} px "
            f"{'<=' if value <= limit else '>'} {limit:g} px")


def edit_passed(status: str) -> bool:
    """Whether an edit passed, exactly as the exit code judges it: its status (the gate, the
    solver, the pins), never a figure re-judged against the limit."""
    return status == "ok"


def edit_status(figures: EditFigures, max_residual_px: float) -> str:
    """`ok`, `solver_failed`, `residual_over_limit` or `pin_missed` for one edit."""
    if not figures.solver.success:
        return "solver_failed"
    if not gated_residual(figures)[1] <= max_residual_px:  # a NaN figure is no pass
        return "residual_over_limit"
    if not all(p.met for p in figures.pins or []):
        return "pin_missed"
    return "ok"


def figures_json(value):
    """The JSON form of typed figures: a dataclass as an object of its fields in order (an
    OPTIONAL field left out while None, a NOT_JSON one always), lists and tuples as lists."""
    if is_dataclass(value):
        out = {}
        for f in fields(value):
            item = getattr(value, f.name)
            if f.metadata.get("json", True) and not (item is None and f.metadata.get("optional")):
                out[f.name] = figures_json(item)
        return out
    if isinstance(value, (list, tuple)):
        return [figures_json(v) for v in value]
    return value


CHECK_KEYS = ("tol", "within_tolerance", "max", "rms", "worst")


@dataclass
class ReportContext:
    """How a run is judged and named: the names of its inputs and output as the user gave
    them, the residual limit, the golden comparison (`check`), `strict`, the warnings found
    while reading the inputs, and `data` (the bytes read, for the digests)."""

    clip: str
    spec: str
    output: str | None = None
    max_residual_px: float = 3.0
    check: dict | None = None
    strict: bool = False
    input_warnings: list[str] = field(default_factory=list)
    data: dict[str, bytes] | None = None


@dataclass
class GateWorst:
    """Where a failed gate's distance is largest: the frame (a line: t_c), the run of frames
    around it whose own distance is over the limit, and for a line the joint nearest it."""

    frame: int
    frames: list[int]
    joint: str | None

    def __str__(self) -> str:
        first, last = self.frames
        if self.joint is not None:
            return f"near {self.joint} (frame {self.frame})"
        run = f", frames {first}-{last} over the limit" if last > first else ""
        return f"at frame {self.frame}{run}"


@dataclass
class Gate:
    """The figure `--max-residual-px` gates (`gated_residual`), its value and the limit; when
    it failed, where the miss is worst (`gate_worst`)."""

    figure: str
    value: float
    limit: float
    worst: GateWorst | None = field(default=None, metadata={"optional": True})


def _finite_points(raw) -> np.ndarray:
    pts = np.asarray([p if p is not None else (np.nan, np.nan) for p in raw or []],
                     dtype=float).reshape(-1, 2)
    return pts


def _local_distances(pts: np.ndarray, stroke: np.ndarray) -> np.ndarray:
    """Per vertex, the larger of its distance to the stroke and the distance to the vertices'
    polyline of the stroke points nearest it: how far the two curves are apart there, the
    Hausdorff distance's two directions told per vertex."""
    from ..sketch.matching import curve_distances, densify

    out = np.full(len(pts), -1.0)
    ok = np.flatnonzero(np.isfinite(pts).all(axis=1))
    if len(ok) == 0 or len(stroke) < 2:
        return out
    dense = densify(stroke)
    if len(ok) >= 2:
        # the stroke between the points nearest the two end vertices, as the shape figure
        # takes the stroke between their matched places (not its overshoot past them)
        ends = [int(np.argmin(np.linalg.norm(dense - pts[i], axis=1))) for i in (ok[0], ok[-1])]
        dense = dense[min(ends):max(ends) + 1]
    out[ok] = curve_distances(pts[ok], dense) if len(dense) >= 2 else \
        np.linalg.norm(pts[ok] - dense[0], axis=1)
    if len(ok) >= 2:
        back = curve_distances(dense, pts[ok])
        step = max(1, 4_000_000 // (2 * len(ok)))   # bounded memory on long ranges
        nearest = np.concatenate([
            np.argmin(np.linalg.norm(dense[i:i + step, None, :] - pts[ok][None], axis=2),
                      axis=1) for i in range(0, len(dense), step)])
        np.maximum.at(out, ok[nearest], back)
    return out


def gate_worst(figures: EditFigures, figure: str, limit: float,
               t_c: int) -> GateWorst | None:
    """Where the gated figure is largest: per vertex of the gated part of the target (a
    path's frames, a line's joints) its own distance (`per_frame.residual_px`,
    `residual_px.per_vertex_after`, or for `shape_px.hausdorff` `_local_distances` to the
    conditioned stroke), the largest taken. None when not known."""
    target = figures.target
    range_frames = list(figures.per_frame.frames)
    path = target.kind in PATH_KINDS
    dist = None   # the Hausdorff distance's, taken on the gated part below
    if figure == "per_frame.residual_px":
        dist = np.asarray(figures.per_frame.residual_px, dtype=float)
    elif figure != "shape_px.hausdorff" or figures.stroke is None:
        dist = np.asarray(figures.residual_px.per_vertex_after, dtype=float)
    n = len(figures.edited_px) if dist is None else len(dist)
    lo, hi = 0, n - 1
    if path and figure != "residual_px.after.max" and figures.shape_px is not None \
            and len(range_frames) == n and set(figures.shape_px.frames) <= set(range_frames):
        lo, hi = (range_frames.index(f) for f in figures.shape_px.frames)
    if dist is None:
        dist = np.full(n, -1.0)
        dist[lo:hi + 1] = _local_distances(_finite_points(figures.edited_px[lo:hi + 1]),
                                           _finite_points(figures.stroke.conditioned_px))
    dist = np.where(np.isfinite(dist), dist, -1.0)
    if n == 0 or hi < lo or dist[lo:hi + 1].max() < 0:
        return None
    k = lo + int(np.argmax(dist[lo:hi + 1]))
    if not path or len(range_frames) != n:
        joint = target.joints[k] if not path and k < len(target.joints) else None
        return GateWorst(int(t_c), [int(t_c)] * 2, joint)
    a = b = k
    while a > lo and dist[a - 1] > limit:
        a -= 1
    while b < hi and dist[b + 1] > limit:
        b += 1
    return GateWorst(range_frames[k], [range_frames[a], range_frames[b]], None)


@dataclass
class EditReport:
    """One edit's entry: where it was drawn, its status, its brush entry (the brush's
    parameters and figures), the solve's figures and the residual gate."""

    edit: int
    frame: int
    camera: str
    space: dict
    status: str
    brush: BrushFigures
    figures: EditFigures
    gate: Gate

    def to_json(self) -> dict:
        return {"edit": self.edit, "frame": self.frame, "camera": self.camera,
                "space": self.space, **figures_json(self.figures),
                "gate": figures_json(self.gate), "brush": figures_json(self.brush),
                "status": self.status}


@dataclass
class RunReport:
    """A whole run's report (stroke_specs/report_v1.schema.json), built once; `to_json` is
    the one JSON form of it."""

    inputs: dict
    output: str | None
    profile: str
    contacts: list[dict]
    max_residual_px: float
    edit_status: str            # the edits' own status, before golden and strict
    status: str
    edits: list[EditReport]
    warnings: list[str]
    check: dict | None
    timings: dict

    def to_json(self) -> dict:
        out = {
            "schema_version": REPORT_SCHEMA_VERSION,
            "tool": {"name": "sketchimo", "version": __version__},
            "inputs": dict(self.inputs),
            "output": self.output,
            "profile": self.profile,
            "contacts": [dict(c) for c in self.contacts],
            "max_residual_px": self.max_residual_px,
            "status": self.status,
            "edits": [e.to_json() for e in self.edits],
            "warnings": list(self.warnings),
            "timings": self.timings,
        }
        if self.check is not None:
            out["check"] = {k: self.check[k] for k in CHECK_KEYS}
        return out


def run_report(run, skeleton, context: ReportContext, total_s: float) -> RunReport:
    """The report of a run: each edit's status (and a warning for each failure), then the
    run's: the edits' worst, a golden over tolerance makes an ok run `regression`, and under
    `strict` any warning makes it `warned`."""
    data = context.data

    def digest(key: str, path: str) -> str:
        return sha256(data[key]).hexdigest() if data else file_sha256(path)

    limit = context.max_residual_px
    edits, warnings = [], list(context.input_warnings) + list(run.warnings)
    for plan, figures in zip(run.plans, run.figures):
        status = edit_status(figures, limit)
        figure, value = gated_residual(figures)
        worst = gate_worst(figures, figure, limit, plan.edit.frame) \
            if status == "residual_over_limit" else None
        warnings += _failure_warnings(plan.edit.path, status, figures, limit, worst,
                                      _held_parent_hint(plan, skeleton))
        fixed = figures.residual_px.fixed
        if fixed is not None and fixed.max > limit:
            warnings.append(f"{plan.edit.path}: the stroke passes {fixed.max:.1f} px from "
                            f"{', '.join(fixed.joints)}, which the edit keeps in place (the "
                            "top joint keeps its world position; not gated)")
        warnings += _slid_warnings(plan.edit.path, figures, skeleton, warnings)
        warnings += _coverage_warnings(plan.edit.path, figures, figure, limit)
        space = {"frame_joint": (skeleton.names[plan.space.frame_joint]
                                 if plan.space.frame_joint is not None else None),
                 "dynamic": plan.space.alpha}
        gate = Gate(figure, value, limit, worst)
        edits.append(EditReport(plan.edit.index, plan.edit.frame, plan.camera.name, space,
                                status, brush_entry(plan.edit.brush, figures), figures, gate))
    statuses = [e.status for e in edits]
    overall = next((s for s in ("solver_failed", "residual_over_limit", "pin_missed")
                    if s in statuses), "ok")
    status = overall
    check = context.check
    if check is not None and not check["within_tolerance"] and status == "ok":
        status = "regression"
    if context.strict and status == "ok" and warnings:
        status = "warned"   # --strict: any warning fails the run
    inputs = {"clip": context.clip, "clip_sha256": digest("clip", context.clip),
              "spec": context.spec, "spec_sha256": digest("spec", context.spec),
              "clip_frames": run.input_frames or run.motion.num_frames,
              "clip_frame_time": run.motion.frame_time,
              "clip_height": skeleton.height()}
    contacts = [{"joint": skeleton.names[c.joint], "first": int(c.first), "last": int(c.last)}
                for c in run.contacts]
    return RunReport(inputs, context.output, run.profile.name, contacts, limit, overall, status,
                     edits, warnings, check, {"total_s": total_s, "edits": run.timings})


def drift_text(drift: float, skeleton) -> str:
    """A contact's drift in centimetres, as the file's guessed unit makes it (and in the
    file's own units when that guess is not metric)."""
    unit = skeleton.units_guess()
    cm = 100.0 * drift * UNIT_METRES[unit]
    if unit in ("metres", "centimetres", "millimetres"):
        return f"{cm:.1f} cm"
    return f"{drift:.3g} file units (~{cm:.1f} cm)"


def _slid_warnings(path: str, figures: EditFigures, skeleton, told: list[str]) -> list[str]:
    """A warning per contact the edit held that did not stay (it slid past CONTACT_STAY_TOL
    of the height), unless a warning of the solve (`told`) already names that contact: the
    report must not let `held` read as `stayed`."""
    return [f"{path}: contact {c.joint} {c.first}-{c.last} is held but slid "
            f"{drift_text(c.drift, skeleton)} ({100 * c.drift_of_height:.1f}% of height, over "
            f"the {100 * CONTACT_STAY_TOL:g}% a contact may move and stay): the stroke pulls "
            "the held foot"
            for c in figures.contacts or [] if c.held and not c.stayed
            and not any(w.startswith(f"{path}: {c.joint}'s contact (frames {c.first}-{c.last})")
                        for w in told)]


def _coverage_warnings(path: str, figures: EditFigures, figure: str, limit: float
                       ) -> list[str]:
    """A short path gated per frame (`per_frame.residual_px`) whose stroke lies farther than
    the limit from the edited path somewhere (`shape_px.coverage`): its frames meet their
    stroke points while none comes near the stroke's tip or a detour between two of them,
    which the per-frame gate cannot see. A warning, not a miss: on so few frames the timing
    rule can keep a frame off a sharp turn the shape asks for (a 3-frame range's one free
    frame 5.6 px short of the stroke's tip)."""
    shape = figures.shape_px
    if figure != "per_frame.residual_px" or shape is None or shape.coverage is None \
            or not shape.coverage > limit:
        return []
    first, last = shape.frames
    return [f"{path}: the stroke passes {shape.coverage:.1f} px from the edited path (frames "
            f"{first}-{last}: too few to gate its shape, gated per frame); no frame comes "
            "nearer its farthest point"]


def _held_parent_hint(plan, skeleton) -> str:
    """For a one-joint selection `[J]` (J turned about its parent, not a root translated):
    its parent keeps its place, which is often why the stroke is out of reach, and the
    selection that lets the parent move, in words for the missed-stroke warning."""
    select = plan.edit.select
    if select.kind != "single" or plan.translation_joint is not None \
            or select.joints[0] not in skeleton.index:
        return ""
    joint = skeleton.index[select.joints[0]]
    parent = int(skeleton.parents[joint])
    if parent < 0:
        return ""
    names = skeleton.names
    held = (f"; {names[joint]}'s parent {names[parent]} is held (a one-joint selection "
            "keeps its parent in place)")
    grand = int(skeleton.parents[parent])
    return held if grand < 0 else \
        f"{held}: select [{names[grand]}, {names[joint]}] to let it move"


def _failure_warnings(path: str, status: str, figures: EditFigures, limit: float,
                      worst: GateWorst | None = None, hint: str = "") -> list[str]:
    """The warning lines of an edit that failed (a missed stroke: where it is worst, and
    `hint`, what the selection holds that may keep the stroke out of reach)."""
    if status == "residual_over_limit":
        figure, value = gated_residual(figures)
        where = f", worst {worst}" if worst is not None else ""
        return [f"{path}: stroke not reached: {gate_words(figure)} {value:.1f} px > "
                f"{limit:g} px{where}{hint}"]
    if status == "solver_failed":
        return [f"{path}: IPOPT failed ({figures.solver.status})"]
    if status == "pin_missed":
        return [f"{path}: pin on {pin.joint} missed by {100 * pin.error.of_height:.3f}% of "
                f"height (frame {pin.error.worst_frame})" for pin in figures.pins if not pin.met]
    return []


def brush_entry(spec, figures: EditFigures) -> BrushFigures:
    """The brush of an edit as the report shows it: the brush's own figures (its spec when
    the edit ran no brush), a time stretch's merged in (`keep_length` false, `stretch`)."""
    block = figures.brush if figures.brush is not None else brush(spec.kind).spec_figures(spec)
    if figures.stretch is not None:
        block = replace(block, keep_length=False, stretch=figures.stretch)
    return block


SCHEMA_FILE = "report_v1.schema.json"
CHECK_ENV = "SKETCHIMO_CHECK_REPORTS"
"""Set (the test suite sets it), every report written is first validated against the schema."""


def report_json(report: dict) -> str:
    """Stable JSON text: sorted keys, fixed indentation, a final newline."""
    if os.environ.get(CHECK_ENV):
        problems = schema_problems(report)
        if problems:
            raise ValueError(f"report does not match {SCHEMA_FILE}: {'; '.join(problems[:5])}")
    return strict_json(report, indent=2, sort_keys=True) + "\n"


@functools.lru_cache(maxsize=1)
def report_schema() -> dict:
    """The version-1 report JSON Schema (draft 2020-12) as a dict."""
    # beside this module: importlib.resources would load zipfile and its readers (2-3 ms)
    text = Path(__file__).with_name(SCHEMA_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def schema_problems(report: dict) -> list[str]:
    """Where a report breaks report_v1.schema.json (empty when it is valid)."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(report_schema())
    return [f"{'/'.join(str(p) for p in e.absolute_path) or 'top level'}: {e.message[:200]}"
            for e in validator.iter_errors(report)]
