"""Goals re-placed along the stroke where a path in a dynamic space cannot meet them
(issue 10, point 8: an edit is called unreached only when no refinement meets its stroke).

In a dynamic space (paper Eq. 7) a frame is shown at its point plus alpha w(t): the warp
spreads the frames across the view, so the path drawn there is mostly the warp's, and a
frame's place along the stroke is mostly the time axis, not where along its own path the
joint is. An edit that reshapes such a path also moves the frames along it (a 20-degree
turn of an elephant's ear, drawn at alpha 0.02: 9% of the path's length at t_c); the
correspondence keeps each frame at its input's place along the stroke, which the joint can
only reach by leaving the depth E_D holds, so the solve stops 5-7 px short of the stroke
while the stroke itself is reachable. Where, once the refinement levels (solve.edit) are
spent, full-weight frames miss their goals and the stroke itself by more than
STROKE_REFINE_PX (a frame on the stroke but off its goal has only slipped along it: sliding
then moves more frames along it, and tried before the refinement levels it slid goals the
refinement would have met: a hand-and-head average 1.5 -> 7.1 px, 2.0 -> 6.5% timing),
each such frame's goal moves to the stroke point
nearest to where the solve put it (within SLIDE_WINDOW of the stroke's length of its
place; over-relaxed by SLIDE_RELAXATION), parameters kept monotone, and the level is solved
again: alternating between the stroke and what the joint reaches, at most SLIDE_ROUNDS
times, only while some frame still misses by more than the threshold. Frames that meet their goals
keep them; global and local spaces keep the timing correspondence as it is.
"""

from __future__ import annotations

import numpy as np

from ..motion.kinematics import forward_kinematics
from ..sketch.matching import arc_parameters, curve_distances, densify, stroke_points
from ..sketch.plan import place_candidate
from .figures import full_weight

SLIDE_ROUNDS = 6      # re-placements of missed goals per edit, at most
SLIDE_WINDOW = 0.15   # of the stroke's length: how far from its place a goal is looked for
SLIDE_BELOW_PX = 0.3  # once a frame misses by more than the threshold, every full-weight
#                       frame missing by more than this slides in that round
SLIDE_RELAXATION = 1.8  # a goal moves this many times the way to the stroke point nearest
#                         the frame (over-relaxed alternating projections: between two curves
#                         at a small angle plain projection gains only a little per round)


def slide_missed_goals(problem, edited, fps: float, threshold: float) -> bool:
    """Move the goals of a dynamic-space path's full-weight frames that miss them by more
    than `threshold` px onto the stroke point nearest to where they are (see the module
    docstring); update the plan's stroke points and the problem's goals. Whether any moved."""
    plan = problem.plan
    target = plan.target
    if not plan.space.alpha or not problem.brush.damped_fit or plan.target_kind.static \
            or not plan.target_kind.is_path or plan.matched_stroke is None \
            or plan.stroke_params is None or len(target.frames) < 3:
        return False
    pos, rot = forward_kinematics(problem.skeleton, edited.values[:problem.last + 1])
    placed = place_candidate(target.kind, target.joints, plan.space, pos, rot, target.frames)
    miss = np.linalg.norm(placed.px - problem.goals.px, axis=1)
    full = full_weight(plan, fps)
    if plan.stroke_covered is not None:
        full = full & plan.stroke_covered
    # Frames off their goals but on the stroke (their places along it slipped) are met: a
    # slide would only move more of them along it. Slide where the stroke itself is missed.
    off = curve_distances(placed.px, np.asarray(plan.matched_stroke, dtype=float))
    if not np.any(full & (miss > threshold) & (off > threshold)):
        return False
    missed = np.flatnonzero(full & (miss > SLIDE_BELOW_PX))
    dense = densify(np.asarray(plan.matched_stroke, dtype=float))
    u = arc_parameters(dense)
    params = np.asarray(plan.stroke_params, dtype=float).copy()
    for i in missed:
        near = np.flatnonzero(np.abs(u - params[i]) <= SLIDE_WINDOW)
        if not len(near):
            continue
        dist = np.linalg.norm(dense[near] - placed.px[i], axis=1)
        params[i] += SLIDE_RELAXATION * (float(u[near[int(np.argmin(dist))]]) - params[i])
    # Monotone along the stroke, the range's ends where they were.
    params = np.clip(np.maximum.accumulate(params), params[0], params[-1])
    if np.allclose(params, plan.stroke_params):
        return False
    covered = plan.stroke_covered if plan.stroke_covered is not None \
        else np.ones(len(params), dtype=bool)
    plan.stroke_params = params
    plan.stroke_targets = stroke_points(target.px, plan.matched_stroke, params, covered)
    warnings = problem.goals.warnings
    problem.goals = problem.brush.goals(plan, fps)
    problem.goals.warnings = warnings
    problem._vertex_cache = None
    return True
