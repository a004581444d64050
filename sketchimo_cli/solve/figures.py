"""The figures of one solved edit: residuals to the stroke or the brush's goals, the shape
match, depth change, displacement, contacts and limits."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..brushes import brush
from ..motion.kinematics import forward_kinematics, local_rotations
from ..motion.motion import Motion
from ..motion.profiles import limit_excess_deg
from ..motion.rotations import rotvec_from_matrix
from ..sketch.matching import (
    WOBBLE_JITTER_PX,
    arc_parameters,
    curve_distances,
    register_ends,
    sample_at,
    shape_distances,
    spread_still,
    timing_shift,
)
from ..sketch.plan import EditPlan, place_candidate
from .displacement import EASE_MAX_S, ease_in_out
from .result import (
    CandidateFigure,
    ContactFigure,
    ContactRun,
    DepthChange,
    EasedEnds,
    EditFigures,
    FixedVertices,
    LimitFigures,
    MeanMax,
    OfHeight,
    PerFrame,
    Residuals,
    ShapeMatch,
    SolverFigures,
    StrokeFigures,
    TargetFigure,
    TimingShift,
)

if TYPE_CHECKING:
    from ..motion.contacts import Contact
    from .problem import EditProblem


def _residuals(plan: EditPlan, candidate, goals) -> np.ndarray:
    """Pixel distance of each vertex to the stroke (line brush) or to the brush's goal."""
    wanted = brush(plan.edit.brush.kind).residual_goal(plan, goals)
    return np.linalg.norm(candidate.px - wanted, axis=1)


def full_weight(plan: EditPlan, fps: float) -> np.ndarray:
    """Which target vertices the stroke asks for in full: all of a line target or a directly
    edited frame, else the path frames past the eased range ends."""
    target = plan.target
    first, last = plan.frame_range
    if plan.target_kind.static or last - first < 2:
        return np.ones(len(target.px), dtype=bool)
    ease = ease_in_out(target.frames, first, last, longest=EASE_MAX_S * fps)
    full = ease >= 1.0 - 1e-9
    if full.sum() < 2:  # very short ranges: the frames asked for at least half
        full = ease >= 0.5
    return full if full.sum() >= 2 else np.ones(len(target.px), dtype=bool)


def _stroke_between(stroke: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The part of a polyline between arc-length parameters lo and hi."""
    u = arc_parameters(stroke)
    inner = stroke[(u > lo) & (u < hi)]
    ends = sample_at(stroke, np.array([lo, hi]))
    return np.vstack([ends[:1], inner, ends[1:]])


def _through_frames(px: np.ndarray, per_frame: int = 8) -> np.ndarray:
    """A path as the motion may draw it between its frames: a cubic spline through the frame
    points (by frame), sampled `per_frame` times per frame (a fast path's chords would cut
    the curve the stroke draws; a stroke point counts as met by the chord or the spline,
    whichever is nearer)."""
    from ..sketch.curves import spline_through  # scipy's CubicSpline without scipy

    return spline_through(px, per_frame)


def shape_report(plan: EditPlan, edited_px: np.ndarray, fps: float) -> ShapeMatch | None:
    """How well the edited target's shape matches the conditioned stroke (line brush):
    symmetric Hausdorff and mean point-to-curve distances in pixels over the frames asked
    for in full (a body line: all its joints against the whole conditioned stroke), and
    apart the eased range ends' distances to the stroke; for a path, how far its frames
    moved along it (timing)."""
    if brush(plan.edit.brush.kind).goals_in_3d or plan.stroke is None \
            or len(plan.stroke.points) < 2:
        return None
    drawn = plan.stroke.points[::-1] if plan.target.reverse else plan.stroke.points
    stroke = plan.matched_stroke if plan.matched_stroke is not None else drawn
    full = full_weight(plan, fps)
    if plan.target_kind.rigid:
        # A body line against the whole conditioned stroke (its free ends as read to what
        # the line can show: plan.line_ends), every joint: the stroke it was fitted to by
        # its own length (fit_own_length) runs on past the ends, and a joint placed there,
        # or an end no joint reaches, is a miss of the drawing.
        stroke = part = drawn
        lo, hi = 0, len(edited_px) - 1
    else:
        # Frames past a stroke that stops short follow its end: not the stroke's shape.
        reached = full if plan.stroke_covered is None else full & plan.stroke_covered
        idx = np.flatnonzero(reached if reached.sum() >= 2 else full)
        lo, hi = int(idx[0]), int(idx[-1])
        part = _stroke_between(stroke, float(plan.stroke_params[lo]),
                               float(plan.stroke_params[hi]))
    edited = edited_px[lo:hi + 1]
    curves = [edited]
    if plan.target_kind.is_path and len(edited) >= 3:   # a line is its polyline
        curves.append(_through_frames(edited))
    out = shape_distances(curves, part)
    eased = np.flatnonzero(~full)
    dist = curve_distances(edited_px[eased], stroke) if len(eased) else np.zeros(0)
    frames = plan.target.frames
    path = plan.target_kind.is_path
    # A path that barely moves has no timing to keep: its frames were spread along the
    # stroke (sketch.matching.spread_still).
    timing = timing_figure(plan, edited_px, full, fps) \
        if path and spread_still(plan.target.px, stroke) is None else None
    return ShapeMatch(out["hausdorff"], out["mean"], [int(frames[lo]), int(frames[hi])],
                      EasedEnds(int(len(eased)), float(dist.max(initial=0.0)),
                                float(dist.mean()) if len(dist) else 0.0), timing,
                      out["b_to_a"] if path else None)


def timing_figure(plan: EditPlan, edited_px: np.ndarray, full: np.ndarray, fps: float
                  ) -> TimingShift:
    """A path's timing figure (sketch.matching.timing_shift): its frames' places along the
    stroke it followed, over the part of path and stroke that meet (register_ends, with the
    timing correspondence on a hand-drawn stroke)."""
    stroke = plan.matched_stroke if plan.matched_stroke is not None else \
        plan.stroke.points[::-1] if plan.target.reverse else plan.stroke.points
    registered = plan.correspondence == "timing" and plan.stroke.sigma_px > 0 \
        and len(plan.target.px) >= 3
    ends = register_ends(plan.target.px, stroke,
                         wobble=plan.stroke.jitter_px >= WOBBLE_JITTER_PX) \
        if registered else (0.0, 1.0, 0.0, 1.0)
    first, last = plan.frame_range
    ease = ease_in_out(plan.target.frames, first, last, longest=EASE_MAX_S * fps)
    return TimingShift(*timing_shift(plan.target.px, edited_px, full, stroke, ends,
                                     plan.stroke_covered, np.where(full, 1.0, ease)))


def contact_report(plan: EditPlan, problem: EditProblem, contacts: list[Contact],
                   moved: np.ndarray, height: float) -> tuple[list[ContactFigure], float]:
    """Every contact overlapping the range (held or not) and how far its joint moved from
    its input position over its frames; the largest such drift."""
    first, last = plan.frame_range
    held = {(c.joint, c.first) for c in problem.contacts + getattr(problem, "end_contacts", [])}
    names = problem.skeleton.names
    out, worst = [], 0.0
    for c in contacts:
        if c.last < first or c.first > last:
            continue
        drift = float(moved[c.first:c.last + 1, c.joint].max(initial=0.0))
        worst = max(worst, drift)
        out.append(ContactFigure(names[c.joint], int(c.first), int(c.last),
                                 (c.joint, c.first) in held, drift, drift / height))
    return out, worst


def movable_vertices(problem: EditProblem) -> np.ndarray:
    """Which vertices of a line target the edit can move: those below a joint it turns or
    the joint it translates. The others (the top joint and what hangs rigidly from it: the
    hip under the hips of a head-to-foot line) keep their world position whatever the
    stroke, so their distance from it is the stroke's, not the edit's (reported apart as
    residual_px.fixed). All vertices of a path, or when none can move."""
    if problem.plan.target_kind.is_path:
        return np.ones(len(problem.plan.target.px), dtype=bool)
    sk = problem.skeleton
    root = problem.plan.translation_joint
    movers = list(problem.moving) + ([root] if root is not None else [])
    out = np.array([any(sk.descends(j, m) and (j != m or m == root) for m in movers)
                    for j in problem.plan.target.joints])
    return out if out.any() else np.ones(len(out), dtype=bool)


def edit_report(before: Motion, after: Motion, plan: EditPlan, problem: EditProblem,
                positions_before: np.ndarray, solver: SolverFigures,
                fk_after: tuple[np.ndarray, np.ndarray] | None = None,
                contacts: list[Contact] | None = None) -> EditFigures:
    """The per-edit figures: residuals, depth change, displacement, contacts, limits, and
    `solver`, how the solve went (`fk_after`: the edited clip's world FK, when the caller has
    it; `contacts`: every contact of the clip, to report those overlapping the range)."""
    sk = before.skeleton
    pos_after, rot_after = fk_after if fk_after is not None else \
        forward_kinematics(sk, after.values)
    frames = np.arange(plan.frame_range[0], plan.frame_range[1] + 1)
    target = plan.target
    placed = place_candidate(target.kind, target.joints, plan.space, pos_after, rot_after,
                             frames)
    res_before = _residuals(plan, target, problem.goals)
    res_after = _residuals(plan, placed, problem.goals)
    movable = movable_vertices(problem)
    fixed = np.flatnonzero(~movable)
    height = sk.height()
    moved = np.linalg.norm(pos_after - positions_before, axis=2)
    path_kind = plan.target_kind.is_path
    per_frame = PerFrame([int(f) for f in frames], res_after.tolist() if path_kind else [],
                         moved[frames].max(axis=1).tolist())
    figures = problem.brush.figures(plan, problem.goals, placed.points, before.frame_time)
    overlapping, drift = contact_report(plan, problem,
                                        problem.contacts if contacts is None else contacts,
                                        moved, height)
    shape = shape_report(plan, placed.px, before.fps)
    depth_change = np.abs(placed.depths - target.depths)
    return EditFigures(
        target=TargetFigure(target.kind, [sk.names[j] for j in target.joints]),
        candidates=[CandidateFigure(c.kind, [sk.names[j] for j in c.joints], c.cost)
                    for c in plan.candidates],
        chosen=plan.chosen,
        range=[int(plan.frame_range[0]), int(plan.frame_range[1])],
        residual_px=Residuals(
            MeanMax(float(res_before[movable].mean()), float(res_before[movable].max())),
            MeanMax(float(res_after[movable].mean()), float(res_after[movable].max())),
            res_after.tolist(),
            FixedVertices([sk.names[target.joints[k]] for k in fixed],
                          float(res_after[fixed].max())) if len(fixed) else None),
        shape_px=shape,
        stroke=StrokeFigures.of(plan.stroke, plan.correspondence, plan.line_ends, plan.line_px)
        if plan.stroke is not None else None,
        depth_change=DepthChange(float(depth_change.max()),
                                 float(depth_change.max() / height),
                                 float(depth_change.mean() / height)),
        max_joint_displacement=OfHeight(float(moved.max()), float(moved.max() / height)),
        moving_joints=[sk.names[j] for j in problem.moving],
        translated_joint=(sk.names[plan.translation_joint]
                          if plan.translation_joint is not None else None),
        held_contacts=[ContactRun(c.joint, c.first, c.last) for c in overlapping if c.held],
        contacts=overlapping,
        contact_drift=OfHeight(drift, drift / height),
        limit_violations=limit_report(problem, before, after),
        edited_px=placed.px.tolist(),
        per_frame=per_frame,
        solver=solver,
        brush=figures,
    )


def limit_report(problem: EditProblem, before: Motion, after: Motion) -> LimitFigures:
    """Frames where the edit pushed a limited joint past its limits (beyond the input's)."""
    sk = before.skeleton
    count, worst = 0, 0.0
    span = slice(problem.first, problem.last + 1)  # nothing outside the range changes
    joints = [problem.moving[mpos] for mpos in problem.limited]
    rot_b = local_rotations(sk, before.values[span], joints)
    rot_a = local_rotations(sk, after.values[span], joints)
    for k, j in enumerate(joints):
        phi_b = np.degrees(rotvec_from_matrix(rot_b[:, k]))
        phi_a = np.degrees(rotvec_from_matrix(rot_a[:, k]))
        dof = problem.profile.dof(j)
        for axis in dof.limits_deg:
            grew = limit_excess_deg(dof, phi_a)[:, axis] - limit_excess_deg(dof, phi_b)[:, axis]
            bad = grew > 1e-3
            count += int(bad.sum())
            worst = max(worst, float(grew.max(initial=0.0)))
    return LimitFigures(count, worst)
