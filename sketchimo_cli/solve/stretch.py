"""Time stretch (beyond the paper, whose re-timing keeps the range's length): a re-timing brush
with `keep_length: false` plays the brushed frames `weight` times as fast and lets the range
grow or shrink by the total change. The whole pose is resampled over the range
(motion.resample: slerp for rotations, cubic splines for position channels); the frames after
it shift, the clip's frame count changes, its Frame Time stays."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..brushes.base import _distance_to_polyline, path_figures
from ..brushes.retime import RetimeFigures, stretch_times
from ..motion.kinematics import forward_kinematics
from ..motion.motion import Motion
from ..motion.resample import resample_range
from ..sketch.plan import EditPlan, place_candidate
from .result import (
    CandidateFigure,
    DepthChange,
    EditFigures,
    EditResult,
    EditTimings,
    LimitFigures,
    MeanMax,
    OfHeight,
    PerFrame,
    Residuals,
    SolverFigures,
    StretchFigures,
    TargetFigure,
)


def frame_map(first: int, last: int, times: np.ndarray, num_frames: int) -> np.ndarray:
    """Each old frame's (fractional) frame in the stretched clip: unchanged before the range,
    interpolated inside it, shifted by the change in length after it."""
    old = np.arange(num_frames, dtype=float)
    inside = np.interp(old[first:last + 1] - first, times, np.arange(len(times))) + first
    delta = len(times) - (last - first + 1)
    return np.concatenate([old[:first], inside, old[last + 1:] + delta])


def run_stretch(motion: Motion, plan: EditPlan, contacts, fk) -> EditResult:
    """Stretch the plan's range (left `motion` unchanged) and report it."""
    start = time.perf_counter()
    first, last = plan.frame_range
    brush = plan.edit.brush
    times = stretch_times(plan.brushed, brush.weight) + first
    edited = resample_range(motion, first, last, times)
    n_new = len(times)
    sk = motion.skeleton
    mapping = frame_map(first, last, times - first, motion.num_frames)
    new_last = first + n_new - 1
    new_frames = np.arange(first, new_last + 1)
    pos, rot = forward_kinematics(sk, edited.values)
    target = plan.target
    placed = _placed_at_old_times(plan, pos, rot, new_frames, times)
    # The stretched path's points are on the original path: their distance to it is the
    # residual (the stroke only says which frames are brushed).
    res = _distance_to_polyline(placed.px, target.px)
    height = sk.height()
    # Each new frame against the input's joint positions at its (fractional) old time,
    # interpolated linearly: what the resampling moved beyond a plain blend of frames.
    before = forward_kinematics(sk, motion.values[first:last + 1])[0]
    lo = np.clip(np.floor(times - first).astype(int), 0, last - first)
    hi = np.minimum(lo + 1, last - first)
    frac = (times - first - lo)[:, None, None]
    moved = np.linalg.norm(pos[new_frames] - ((1 - frac) * before[lo] + frac * before[hi]),
                           axis=2)
    brush_figures = replace(path_figures(plan, target.points, motion.frame_time, RetimeFigures),
                            **_after_figures(plan, placed.points, motion.frame_time))
    stretch = StretchFigures(motion.num_frames, edited.num_frames, [int(first), int(last)],
                             [int(first), int(new_last)], int(n_new - (last - first + 1)),
                             [float(v) for v in mapping[first:last + 1]],
                             [float(v) for v in times])
    figures = EditFigures(
        target=TargetFigure(target.kind, [sk.names[j] for j in target.joints]),
        candidates=[CandidateFigure(c.kind, [sk.names[j] for j in c.joints], c.cost)
                    for c in plan.candidates],
        chosen=plan.chosen,
        range=[int(first), int(last)],
        residual_px=Residuals(MeanMax(0.0, 0.0), MeanMax(float(res.mean()), float(res.max())),
                              res.tolist()),
        depth_change=DepthChange(0.0, 0.0),
        max_joint_displacement=OfHeight(float(moved.max()), float(moved.max() / height)),
        moving_joints=[sk.names[j] for j in range(len(sk))
                       if sk.joints[j].rotation_order or sk.position_columns(j)],
        translated_joint=None,
        held_contacts=[],
        contact_drift=OfHeight(0.0, 0.0),
        limit_violations=LimitFigures(0, 0.0),
        edited_px=placed.px.tolist(),
        per_frame=PerFrame([int(f) for f in new_frames], res.tolist(),
                           moved.max(axis=1).tolist()),
        solver=SolverFigures("resampled", True, 0, 0),
        brush=brush_figures,
        stretch=stretch,
    )
    return EditResult(edited, figures, [], EditTimings(fit_s=time.perf_counter() - start))


def _placed_at_old_times(plan: EditPlan, pos: np.ndarray, rot: np.ndarray,
                         new_frames: np.ndarray, times: np.ndarray):
    """The stretched target as shown in the plan's space, each new frame shown where the
    dynamic warp shows the (fractional) old frame it plays: the warp spreads frames by their
    index, and a new frame's own index would shift the stretched path off the input's by
    alpha per frame of the change (a Bandai hand stretched at dynamic 0.5 read 21 px and
    exited 3; a stretch ending at the clip's end indexed the warp past it: IndexError)."""
    space = plan.space
    flat = replace(space, warp=np.zeros((len(pos), 3)))
    placed = place_candidate(plan.target.kind, plan.target.joints, flat, pos, rot, new_frames)
    if space.alpha:
        old = np.arange(len(space.warp))
        warp = np.column_stack([np.interp(times, old, space.warp[:, k]) for k in range(3)])
        placed.points = placed.points + warp
        placed.px, placed.depths = space.camera.project(placed.points)
    return placed


def _after_figures(plan: EditPlan, after_points: np.ndarray, frame_time: float) -> dict:
    """Speeds and brushed steps of the stretched path (its own frames)."""
    from ..motion.speed import joint_speed

    new_mask = _stretched_mask(plan, len(after_points))
    seg = new_mask[:-1] & new_mask[1:]
    steps = np.linalg.norm(np.diff(after_points, axis=0), axis=1)
    return {"speed_after": joint_speed(after_points, frame_time).tolist(),
            "mean_brushed_step_after": float(steps[seg].mean()) if seg.any() else 0.0,
            "max_distance_from_path": float(_distance_to_polyline(after_points,
                                                                  plan.target.points).max())}


def _stretched_mask(plan: EditPlan, n_new: int) -> np.ndarray:
    """Which new frames fall inside the old brushed runs."""
    times = stretch_times(plan.brushed, plan.edit.brush.weight)
    lo = np.floor(times).astype(int)
    hi = np.minimum(lo + 1, len(plan.brushed) - 1)
    return plan.brushed[lo] & plan.brushed[hi]


def remap_contacts(contacts, mapping: np.ndarray):
    """Contacts with their frames carried into the stretched clip."""
    from dataclasses import replace

    last = len(mapping) - 1
    return [replace(c, first=int(np.ceil(mapping[min(c.first, last)] - 1e-9)),
                    last=int(np.floor(mapping[min(c.last, last)] + 1e-9))) for c in contacts]
