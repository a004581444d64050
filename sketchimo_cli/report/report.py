"""The versioned JSON report of an edit run. Everything but `timings` is deterministic, so a
CI job can drop that one key and compare reports byte for byte."""

from __future__ import annotations

import hashlib
import os

from .. import __version__
from ..brushes import brush
from ..fileio import input_sha256
from ..jsonout import strict_json

REPORT_SCHEMA_VERSION = 1


def file_sha256(path: str | os.PathLike) -> str:
    return input_sha256(path)


def edit_status(edit_report: dict, max_residual_px: float) -> str:
    """`ok`, `solver_failed` or `residual_over_limit` for one edit."""
    if not edit_report["solver"]["success"]:
        return "solver_failed"
    if edit_report["residual_px"]["after"]["max"] > max_residual_px:
        return "residual_over_limit"
    if not all(p["met"] for p in edit_report.get("pins", [])):
        return "pin_missed"
    return "ok"


def build_report(run, skeleton, clip: str, spec: str, output: str | None,
                 max_residual_px: float, total_s: float,
                 data: dict[str, bytes] | None = None) -> dict:
    """The whole report of a run (see stroke_specs/report_v1.schema.json); the digests are
    of `data` (the bytes the run read) when given, else of the files."""
    def digest(key: str, path: str) -> str:
        return hashlib.sha256(data[key]).hexdigest() if data else file_sha256(path)

    edits, warnings = [], list(run.warnings)
    for plan, rep in zip(run.plans, run.reports):
        rep = dict(rep)
        entry = {"edit": plan.edit.index, "frame": plan.edit.frame, "camera": plan.camera.name,
                 "space": {"frame_joint": (skeleton.names[plan.space.frame_joint]
                                           if plan.space.frame_joint is not None else None),
                           "dynamic": plan.space.alpha},
                 **rep, "brush": brush_entry(plan.edit.brush, rep.get("brush"))}
        entry["status"] = edit_status(rep, max_residual_px)
        if entry["status"] == "residual_over_limit":
            warnings.append(f"{plan.edit.path}: stroke not reached: max residual "
                            f"{rep['residual_px']['after']['max']:.1f} px > "
                            f"{max_residual_px:g} px")
        elif entry["status"] == "solver_failed":
            warnings.append(f"{plan.edit.path}: IPOPT failed ({rep['solver']['status']})")
        elif entry["status"] == "pin_missed":
            for pin in rep["pins"]:
                if not pin["met"]:
                    warnings.append(f"{plan.edit.path}: pin on {pin['joint']} missed by "
                                    f"{100 * pin['error']['of_height']:.3f}% of height (frame "
                                    f"{pin['error']['worst_frame']})")
        edits.append(entry)
    statuses = [e["status"] for e in edits]
    overall = next((s for s in ("solver_failed", "residual_over_limit", "pin_missed")
                    if s in statuses), "ok")
    return {
        "schema_version": REPORT_SCHEMA_VERSION,
        "tool": {"name": "sketchimo", "version": __version__},
        "inputs": {"clip": clip, "clip_sha256": digest("clip", clip),
                   "spec": spec, "spec_sha256": digest("spec", spec),
                   "clip_frames": run.input_frames or run.motion.num_frames,
                   "clip_frame_time": run.motion.frame_time,
                   "clip_height": skeleton.height()},
        "output": output,
        "profile": run.profile.name,
        "contacts": [{"joint": skeleton.names[c.joint], "first": int(c.first),
                      "last": int(c.last)} for c in run.contacts],
        "max_residual_px": max_residual_px,
        "status": overall,
        "edits": edits,
        "warnings": warnings,
        "timings": {"total_s": total_s, "edits": run.timings},
    }


def brush_entry(spec, figures: dict | None) -> dict:
    """The brush of an edit as the report shows it (brushes.base.Brush.report_entry)."""
    return brush(spec.kind).report_entry(spec, figures)


def report_json(report: dict) -> str:
    """Stable JSON text: sorted keys, fixed indentation, a final newline."""
    return strict_json(report, indent=2, sort_keys=True) + "\n"
