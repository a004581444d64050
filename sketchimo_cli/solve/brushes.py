"""Brush goals: where each frame's target vertex should be shown, per brush (paper Sec. 6-7).

The line brush asks for the stroke (eased in at the range's ends); re-timing, linearize and
smoothing brushes move the joint path's points in its sketch space (Eq. 23, Eq. 25) and ask
for those, projected. The solver meets every goal through the same E_S + E_D terms.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sketch.matching import sample_at
from ..sketch.plan import EditPlan
from .displacement import EASE_MAX_S, ease_in_out
from .retime import linearize_parameters, path_speed, retime_parameters
from .smooth import second_difference_energy, smooth_path


@dataclass
class BrushGoals:
    """Per target vertex: the pixel goal and the depth goal (shown space)."""

    px: np.ndarray
    depth: np.ndarray
    points: np.ndarray | None = None   # the brushed path in the sketch space (non-line brushes)


def brush_goals(plan: EditPlan, fps: float) -> BrushGoals:
    """The goals of the plan's brush for the chosen target's vertices (`fps` of the clip)."""
    target = plan.target
    brush = plan.edit.brush
    if brush.kind == "line":
        if target.kind == "body_line":
            return BrushGoals(plan.stroke_targets, target.depths)
        first, last = plan.frame_range
        if last - first < 2:  # edited directly (no displacement map): the stroke as drawn
            return BrushGoals(plan.stroke_targets, target.depths)
        ease = ease_in_out(target.frames, first, last, longest=EASE_MAX_S * fps)[:, None]
        return BrushGoals(target.px + ease * (plan.stroke_targets - target.px), target.depths)
    points = target.points
    if brush.kind == "smooth":
        moved = smooth_path(points, plan.brushed, brush.weight)
    else:
        if brush.kind == "retime":
            params = retime_parameters(points, plan.brushed, brush.weight)
        else:  # linearize
            params = linearize_parameters(points, plan.brushed)
        moved = sample_at(points, params)
    px, depth = plan.camera.project(moved)
    return BrushGoals(px, depth, moved)


def brush_report(plan: EditPlan, goals: BrushGoals, after_points: np.ndarray,
                 frame_time: float) -> dict:
    """Per-frame speeds before/after, and for smoothing the second-difference energies."""
    if plan.edit.brush.kind == "line":
        return {}
    before = plan.target.points
    mask = plan.brushed
    speed_before = path_speed(before, frame_time)
    speed_after = path_speed(after_points, frame_time)
    seg = mask[:-1] & mask[1:]
    steps_before = np.linalg.norm(np.diff(before, axis=0), axis=1)
    steps_after = np.linalg.norm(np.diff(after_points, axis=0), axis=1)
    out = {
        "kind": plan.edit.brush.kind,
        "weight": plan.edit.brush.weight,
        "radius_px": plan.edit.brush.radius_px,
        "brushed_frames": [int(f) for f in plan.target.frames[mask]],
        "speed_before": speed_before.tolist(),
        "speed_after": speed_after.tolist(),
        "mean_brushed_step_before": float(steps_before[seg].mean()) if seg.any() else 0.0,
        "mean_brushed_step_after": float(steps_after[seg].mean()) if seg.any() else 0.0,
        "max_distance_from_path": float(_distance_to_polyline(after_points, before).max()),
    }
    if plan.edit.brush.kind == "smooth":
        out["energy"] = {
            "brushed_before": second_difference_energy(before, mask),
            "brushed_after": second_difference_energy(after_points, mask),
            "outside_before": second_difference_energy(before, ~mask),
            "outside_after": second_difference_energy(after_points, ~mask),
        }
    return out


def _distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Each point's distance to the nearest segment of a polyline."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    rel = points[:, None, :] - a[None]
    t = np.clip(np.einsum("pij,ij->pi", rel, ab) / denom, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)

