"""The importable Python API: everything the CLI does, callable from a TD's script."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np

from .errors import BVHError, InputError, SpecError
from .fileio import sha256
from .job import (
    EditOutcome,
    JobOutcome,
    JobRequest,
    check_output_path,
    check_outputs,
    edit_clip,
    read_inputs,
    run_job,
)
from .jsonout import strict_json
from .motion.bvh import read_bvh, write_bvh
from .motion.frames import parse_frame_spec
from .motion.kinematics import joint_positions
from .motion.motion import Motion
from .sketch.plan import plan_to_dict
from .spec.model import Spec
from .spec.schema import check_spec_against_motion, load_spec

if TYPE_CHECKING:
    from .report.edit_picture import EditPicture

__all__ = ["load_motion", "save_motion", "clip_info", "positions", "format_positions",
           "check_output_path", "check_outputs", "load_spec", "validate", "validation_report",
           "sketch_spaces", "dry_run", "run_spec", "edit_clip", "EditOutcome", "run_job",
           "JobRequest", "JobOutcome", "html_page", "edit_svgs", "edit_pictures",
           "diff_clips", "space_outputs", "warm_kernels"]

DIFF_TOL_OF_HEIGHT = 1e-4  # diff_clips' default tolerance, a fraction of A's skeleton height


# The pictures (report.job_pictures) are imported on first use: an edit that draws none
# does not load them.

def edit_pictures(outcome: EditOutcome) -> list[EditPicture]:
    """Per edit, what its SVG picture is drawn from (report.job_pictures)."""
    from .report.job_pictures import edit_pictures as pictures

    return pictures(outcome)


def edit_svgs(outcome: EditOutcome) -> list[str]:
    """One SVG picture per edit of a finished run."""
    from .report.job_pictures import edit_svgs as svgs

    return svgs(outcome)


def html_page(outcome: EditOutcome) -> str:
    """The self-contained HTML report of an edit run."""
    from .report.job_pictures import html_page as page

    return page(outcome)


def run_spec(*args, **kwargs):
    """pipeline.run_spec, imported on first use (the solver stack loads only for edits)."""
    from .pipeline import run_spec as run

    return run(*args, **kwargs)


def load_motion(path: str | os.PathLike, lenient: bool = False) -> Motion:
    """Read a BVH clip (see motion.bvh for what is accepted)."""
    return read_bvh(path, lenient=lenient)


def save_motion(motion: Motion, path: str | os.PathLike) -> None:
    """Write a clip atomically; unchanged values keep their original text."""
    write_bvh(motion, path)


def clip_info(motion: Motion, source: str = "") -> dict:
    """A summary of a clip: joint tree, channels and orders, frame count, fps, size, units."""
    sk = motion.skeleton
    joints = []
    depths: dict[int, int] = {}  # from the parent's (a chain of 20000 joints: linear)
    for j, joint in enumerate(sk.joints):
        p = joint.parent
        depths[j] = 0 if p < 0 else depths[p] + 1 if p in depths else len(sk.ancestors(j))
        joints.append({
            "name": joint.name,
            "parent": sk.names[joint.parent] if joint.parent >= 0 else None,
            "channels": list(joint.channels),
            "rotation_order": joint.rotation_order,
            "offset": [float(v) for v in joint.offset],
            "end_sites": len(joint.end_sites),
            "depth": depths[j],
        })
    return {
        "file": source,
        "joints": joints,
        "num_joints": len(sk),
        "num_channels": sk.num_channels,
        "frames": motion.num_frames,
        "frame_time": motion.frame_time,
        "fps": motion.fps,
        "height": sk.height(),
        "units_guess": sk.units_guess(),
        "warnings": list(motion.warnings),
    }


def positions(motion: Motion, frames: str | None = None,
              joints: list[str] | None = None) -> dict:
    """World positions of joints on frames, in the file's own axes and units.

    `frames` is a spec like "0-99,120" (0-based); `joints` a list of names (all when None).
    """
    sk = motion.skeleton
    try:
        frame_idx = parse_frame_spec(frames, motion.num_frames)
    except ValueError as exc:
        raise InputError("--frames", str(exc)) from None
    names = joints if joints else list(sk.names)
    for name in names:
        if name not in sk.index:
            raise InputError("--joints", f"no joint named '{name}'")
    idx = [sk.index[n] for n in names]
    pos = joint_positions(sk, motion.values[frame_idx])[:, idx]
    return {
        "joints": names,
        "parents": [sk.names[p] if p >= 0 else None for p in sk.parents[idx]],
        "frames": [int(f) for f in frame_idx],
        "frame_time": motion.frame_time,
        "positions": pos.tolist(),
    }


def format_positions(result: dict, fmt: str) -> str:
    """The positions as JSON or as long-form CSV (frame, joint, x, y, z)."""
    if fmt == "json":
        return strict_json(result) + "\n"
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["frame", "joint", "x", "y", "z"])
    pos = np.asarray(result["positions"])
    for k, frame in enumerate(result["frames"]):
        for j, name in enumerate(result["joints"]):
            writer.writerow([frame, name, *(repr(float(v)) for v in pos[k, j])])
    return buf.getvalue()


def validate(spec_path: str | os.PathLike, clip: str | os.PathLike | None = None,
             lenient: bool = False) -> tuple[Spec, list[str]]:
    """Check a spec against its schema and, given a clip, against the clip; return warnings."""
    spec = load_spec(spec_path)
    warnings: list[str] = []
    if clip is not None:
        motion = load_motion(clip, lenient=lenient)
        warnings = check_spec_against_motion(spec, motion.skeleton, motion.num_frames)
    return spec, warnings


def validation_report(spec_path: str | os.PathLike, clip: str | os.PathLike | None = None,
                      lenient: bool = False) -> dict:
    """Every problem of a spec, not only the first (schema, then each camera and edit, then
    against the clip when given), and its warnings, as a JSON-ready dict: `valid`, `errors`
    (each file, line, message and the one-line text), `warnings`, counts."""
    from .fileio import read_input
    from .spec.schema import spec_motion_problems, spec_problems

    errors: list[InputError] = []
    spec = None
    try:
        spec, errors = spec_problems(read_input(spec_path, "a stroke spec", SpecError),
                                     str(spec_path))
    except InputError as exc:
        errors = [exc]
    warnings: list[str] = []
    motion: Motion | None = None
    if clip is not None:
        try:
            motion = load_motion(clip, lenient=lenient)
            warnings += motion.warnings
        except InputError as exc:
            errors.append(exc)
    if spec is not None and motion is not None:
        problems, found = spec_motion_problems(spec, motion.skeleton, motion.num_frames)
        errors += problems
        warnings += found
    errors.sort(key=lambda e: (e.source != str(spec_path), e.line or 0))
    valid = not errors
    spec = spec if valid else None
    return {"spec": str(spec_path), "motion": None if clip is None else str(clip),
            "valid": valid,
            "errors": [{"file": e.source, "line": e.line, "message": e.message,
                        "text": e.one_line()} for e in errors],
            "warnings": warnings,
            "version": spec.version if spec else None,
            "cameras": len(spec.cameras) if spec else None,
            "edits": len(spec.edits) if spec else None}


def sketch_spaces(clip: str | os.PathLike, spec_path: str | os.PathLike,
                  edit: int | None = None, lenient: bool = False,
                  figures: bool = False, data: dict[str, bytes] | None = None
                  ) -> tuple[list[dict], list[str]]:
    """The sketch space of each edit (or only edit `edit`), each built on the motion the
    earlier edits leave; returns the JSON dicts and the warnings. With `figures`, each dict
    also holds the character the space picture draws (`figure`, not JSON output). `data`
    holds the inputs' bytes when the caller has read them (as for `edit_clip`)."""
    motion, spec, warnings = read_inputs(clip, spec_path, lenient, data)
    if edit is not None and not 0 <= edit < len(spec.edits):
        raise InputError("--edit", f"edit {edit} does not exist (the spec has "
                         f"{len(spec.edits)} edits)")
    last = len(spec.edits) if edit is None else edit + 1
    if last == 0:
        return [], warnings
    # The edits before the last one shown are solved in one run (contacts from the input
    # clip, each edit planned on what the earlier ones leave, exactly as `edit` does); the
    # last one shown is only planned.
    solved = run_spec(motion, _slice_spec(spec, 0, last - 1)) if last > 1 else None
    final = run_spec(solved.motion if solved else motion, _slice_spec(spec, last - 1, last),
                     solve=False)
    plans = (solved.plans if solved else []) + final.plans
    shown = plans if edit is None else [plans[edit]]
    warnings += (solved.warnings if solved else []) + final.warnings
    out = [plan_to_dict(p, motion.skeleton, motion.frame_time) for p in shown]
    if figures:
        received = (solved.received if solved else []) + [solved.motion if solved else motion]
        first = 0 if edit is None else edit
        for item, plan, k in zip(out, plans[first:], range(first, last)):
            item["figure"] = _space_figure(received[k], plan, spec)
    return out, warnings


def space_outputs(clip: str | os.PathLike, spec_path: str | os.PathLike, output: str,
                  svg: str | None = None, edit: int | None = None, lenient: bool = False
                  ) -> tuple[list[tuple[str, str]], list[str]]:
    """What `sketchimo space` writes, as one output set: (path, text) pairs (the drawing
    template of each space shown, `svg` or OUT-N.svg when several, then the JSON at
    `output`; '-' is stdout) and the warnings. The outputs are checked against the inputs
    first; write the pairs with `fileio.output_set` so they appear together or not at all."""
    from .fileio import read_input

    for path in [p for p in (output, svg) if p and p != "-"]:
        check_output_path(path, [clip, spec_path])
    # each input is read once: a template needs them again, and stdin or a pipe reads once
    data = {"clip": read_input(clip, "a BVH file", BVHError),
            "spec": read_input(spec_path, "a stroke spec", SpecError)}
    spaces, warnings = sketch_spaces(clip, spec_path, edit, lenient, figures=bool(svg),
                                     data=data)
    if svg == "-" and len(spaces) > 1:
        raise InputError("--svg", f"'-' (stdout) takes one template, but {len(spaces)} edits are "
                         "shown: give a file name (OUT-N.svg each) or --edit N")
    text = strict_json([{k: v for k, v in item.items() if k != "figure"} for item in spaces],
                       indent=2) + "\n"
    outputs: list[tuple[str, str]] = []
    if svg:  # a drawing template: the picture plus what `capture svg` needs
        from .capture.template import space_templates

        sha = sha256(data["clip"]).hexdigest()
        for item, picture in zip(spaces, space_templates(sha, data["spec"], str(spec_path),
                                                         spaces)):
            outputs.append((svg if len(spaces) == 1 else _numbered(svg, item["edit"]), picture))
    outputs.append((output, text))
    return outputs, warnings


def _numbered(path: str, index: int) -> str:
    """OUT.svg -> OUT-3.svg (a name without a suffix gets -3 at its end)."""
    stem, dot, ext = path.rpartition(".")
    return f"{stem}-{index}.{ext}" if dot else f"{path}-{index}"


def _space_figure(motion: Motion, plan, spec: Spec) -> dict:
    """The character of a space picture: the motion the edit receives (not yet edited)."""
    from .motion.contacts import detect_contacts
    from .report.scene import edit_figure

    sk = motion.skeleton
    pos = joint_positions(sk, motion.values)
    contacts = [{"joint": sk.names[c.joint], "first": int(c.first), "last": int(c.last),
                 "held": False, "state": "detected"}
                for c in detect_contacts(motion, spec.settings.contact_joints)]
    return edit_figure(sk, pos, pos, plan.camera, plan.edit.frame, plan.frame_range,
                       list(plan.target.joints), contacts, list(plan.edit.select.joints), [],
                       None, 1.0 / motion.frame_time)


def _slice_spec(spec: Spec, first: int, last: int) -> Spec:
    return Spec(spec.version, spec.cameras, spec.edits[first:last], spec.settings, spec.source,
                spec.lines, spec.pins)


def dry_run(clip: str | os.PathLike, spec_path: str | os.PathLike,
            lenient: bool = False, data: dict[str, bytes] | None = None
            ) -> tuple[list[dict], list[str]]:
    """Validate a clip and spec and build every edit's sketch space on the input clip;
    write nothing. Returns the spaces and the warnings (`data` as for `edit_clip`)."""
    motion, spec, warnings = read_inputs(clip, spec_path, lenient, data)
    run = run_spec(motion, spec, solve=False)
    return [plan_to_dict(p, motion.skeleton, motion.frame_time) for p in run.plans], \
        warnings + run.warnings


def diff_clips(a: str | os.PathLike, b: str | os.PathLike, tol: float | None = None,
               lenient: bool = False) -> dict:
    """Compare two BVH clips' world joint and End Site positions (report.diff): the JSON-ready
    comparison, `within_tolerance` true when no distance is over `tol`. `tol` is in the clips'
    units; None means DIFF_TOL_OF_HEIGHT (1e-4) of clip A's skeleton height. Raises
    report.diff.NotComparable (an InputError) when the skeletons or frame counts differ."""
    from .report.diff import compare_motions

    motion_a = load_motion(a, lenient=lenient)
    motion_b = load_motion(b, lenient=lenient)
    if tol is None:
        tol = DIFF_TOL_OF_HEIGHT * motion_a.skeleton.height()
    return compare_motions(motion_a, motion_b, tol, a, b)


def warm_kernels(clips: Iterable[str] = (), specs: Iterable[str] = (),
                 manifest: str | os.PathLike | None = None,
                 progress: Callable[[dict], None] | None = None) -> list[dict]:
    """Compile ahead of time the solver kernels that editing each clip with each spec (and
    each distinct clip + spec job of a batch manifest) needs; per pair, what warm.warm
    returns. Raises InputError for a bad combination, ManifestError for a bad manifest."""
    from .warm import warm, warm_pairs

    return warm(warm_pairs(clips, specs, manifest), progress)
