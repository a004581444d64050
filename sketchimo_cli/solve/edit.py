"""Apply one planned sketch edit: hierarchical IK + B-spline displacement fitting (Sec. 6.2),
level by level (finer levels while contacts slip or the stroke is missed), then the pins."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from ..motion.kinematics import forward_kinematics
from ..motion.motion import Motion
from ..sketch.plan import EditPlan, place_candidate
from ..spec.model import Settings
from . import ik
from .branches import hold_planted, keep_branches
from .displacement import (
    EASE_MAX_S,
    ease_in_out,
    evaluate_displacement,
    fit_displacement,
    level_intervals,
)
from .figures import edit_report, full_weight
from .pins import Pin, hold_pins, pin_report
from .problem import EditProblem, apply_displacement
from .reach import SLIDE_ROUNDS, slide_missed_goals
from .result import EditResult, EditTimings, SolverFigures

if TYPE_CHECKING:
    from ..motion.contacts import Contact
    from ..motion.profiles import Profile

CONTACT_REFINE = 1e-3    # of skeleton height: finer levels are added while contacts slip more
STROKE_REFINE_PX = 1.5   # a path frame missing its stroke goal by more gets a finer level ...
STROKE_EXTRA_LEVELS = 2  # ... at most this many past the brush's level ...
STROKE_UNDAMPED_S = 0.1  # ... fitted undamped within this many seconds of such frames (the
#                          damping comes back over as many again): fast motion needs detail
#                          the damping takes for jaggies


def run_edit(motion: Motion, plan: EditPlan, profile: Profile, contacts: list[Contact],
             settings: Settings, fk: tuple[np.ndarray, np.ndarray] | None = None,
             pins: list[Pin] | None = None) -> EditResult:
    """Solve one edit on `motion` (left unchanged; `fk` its world FK if already computed)
    and return the edited copy and its figures; `pins` are held afterwards (solve.pins)."""
    timings = {"compile_s": 0.0, "ik_s": 0.0, "fit_s": 0.0}
    sk = motion.skeleton
    positions, rotations = fk if fk is not None else forward_kinematics(sk, motion.values)
    problem = EditProblem(motion, plan, profile, contacts, settings, (positions, rotations),
                          pins)
    edited = motion.copy()
    first, last = problem.first, problem.last
    interior = np.arange(first + 1, last)
    direct = len(interior) == 0 or (last - first) < 2
    warnings: list[str] = list(problem.goals.warnings)
    if direct:
        interior = np.array([plan.edit.frame])
        warnings.append(f"{plan.edit.path}: range [{first}, {last}] is too short for a smooth "
                        "displacement map; the frame is edited directly")
    statuses, level_ok, paths, iterations, success = [], [], [], 0, True
    # A line brush follows a hand-drawn stroke: its level sets the detail and the fit damps
    # the stroke's jaggies. Timing and smoothing brushes have clean goals that may need
    # frame-level displacement (cancelling noise, a speed change): finest level, no damping.
    line = problem.brush.damped_fit
    levels = problem.brush.level(plan.edit.brush)
    level = 0
    z0, left = None, None
    damping = None          # per frame of the range, on stroke-refinement levels
    fit_weights = _fit_weights(problem, motion.fps) if line else None
    slides = 0              # dynamic space: rounds of goals re-placed along the stroke
    while True:
        level += 1
        params = problem.parameters(edited.values)
        start = time.perf_counter()
        if problem.layout.num_vars:
            ik.batch_kernels(problem.layout, params.shape[0])  # built once, then cached
            timings["kernel"] = "compiled" if ik.residual_kernel(problem.layout)[1] \
                else "interpreted (compiling in the background)"
        timings["compile_s"] += time.perf_counter() - start
        start = time.perf_counter()
        if left is not None:  # warm start: what the last level's fit left undone
            z0 = problem.axis_coordinates(left)
        result = ik.solve_frames(problem.layout, params, z0)
        timings["ik_s"] += time.perf_counter() - start
        statuses.append(result.status)
        level_ok.append(result.success)
        paths.append(result.path)
        iterations += result.iterations
        success &= result.success
        start = time.perf_counter()
        disp = problem.displacement_vectors(result.z)
        if direct:
            apply_displacement(edited, problem, disp, interior)
            timings["fit_s"] += time.perf_counter() - start
            break
        intervals = level_intervals(level, first, last, motion.fps)
        coef = fit_displacement(problem.solve_frames, disp, first, last, intervals, motion.fps,
                                smooth=line, damping=damping, weights=fit_weights)
        dense = evaluate_displacement(coef, interior, first, last, intervals)
        apply_displacement(edited, problem, dense, interior)
        left = disp - dense[np.searchsorted(interior, problem.solve_frames)]
        timings["fit_s"] += time.perf_counter() - start
        if level < levels:
            continue
        finer = _refine_for_contacts(problem, edited, positions, level)
        missed = _stroke_missed(problem, edited, (positions, rotations)) \
            if level < levels + STROKE_EXTRA_LEVELS \
            else np.zeros(0, dtype=int)
        if len(missed):
            damping = _damping_around(missed, first, last, motion.fps, damping)
        elif not finer:
            # Goals still missed once the refinement levels are spent (a dynamic space's
            # joint that cannot reach its place along the stroke): re-placed along it and
            # the same level solved again (solve.reach).
            if slides < SLIDE_ROUNDS and slide_missed_goals(problem, edited, motion.fps,
                                                            STROKE_REFINE_PX):
                slides += 1
                level -= 1
                continue
            break
    kept = hold_planted(edited, problem, positions)
    kept += keep_branches(edited, problem, rotations) \
        if settings.unselected == "keep_world" else []
    if pins:
        start = time.perf_counter()
        span = (first + 1, last - 1) if not direct else (plan.edit.frame, plan.edit.frame)
        # An unreachable pin may stop IPOPT short: that shows as the pin's error and the
        # edit's pin_missed status, not as a failure of the edit's own solve.
        pin_iterations, _, _, turned = hold_pins(edited, pins, span, (positions, rotations),
                                                 plan, profile, contacts, settings)
        iterations += pin_iterations
        timings["ik_s"] += time.perf_counter() - start
    fk_after = _fk_after_edit(motion, edited, (positions, rotations))
    failed = [st for st, ok in zip(statuses, level_ok) if not ok]
    solver = SolverFigures((failed[0] if failed else statuses[-1]) if statuses
                           else "nothing to solve", bool(success), iterations,
                           len(statuses) - slides, paths,
                           max(0, len(statuses) - slides - levels) if not direct else 0,
                           _undamped_spans(damping, first), slides or None)
    figures = edit_report(motion, edited, plan, problem, positions, solver, fk_after, contacts)
    warnings += _end_contact_warnings(problem, figures.contacts or [], plan.edit.path)
    warnings += _timing_warnings(figures, plan.edit.path)
    warnings += _depth_warnings(problem, figures, plan.edit.path)
    if pins:
        figures.pins = pin_report(pins, edited, (positions, rotations), plan.camera,
                                  plan.edit.frame)
    if pins or kept:
        moved = {sk.index[n] for n in figures.moving_joints} | set(kept)
        moved |= set(turned) if pins else set()
        figures.moving_joints = [sk.names[j] for j in sorted(moved)]
    return EditResult(edited, figures, warnings, EditTimings(**timings), fk_after)


FIT_EASE_POWER = 4  # a line brush's fit weighs an eased frame by its ease weight to this power


def _fit_weights(problem: EditProblem, fps: float) -> np.ndarray:
    """Per solved frame, the weight of its displacement in a line brush's fit: 1 where the
    stroke is asked for in full, the ease weight to FIT_EASE_POWER on the eased range ends.
    A map too coarse for both (a 7-frame range keeps 3 basis functions, vanishing with two
    derivatives at the range ends) meets the frames the stroke asks for rather than
    dragging them along the path towards eased goals it cannot reach; on longer ranges the
    eased goals are a smooth blend the map follows anyway."""
    ease = ease_in_out(problem.solve_frames, problem.first, problem.last,
                       longest=EASE_MAX_S * fps)
    return ease ** FIT_EASE_POWER


END_SLIP = 0.01  # of skeleton height: a contact below a line's drawn end slipping more is told


def _end_contact_warnings(problem: EditProblem, contacts: list, path: str) -> list[str]:
    """A line for each contact below a body line's drawn end joint that still slips more than
    END_SLIP of the height: the stroke put the end joint further than its own turn follows."""
    names = problem.skeleton.names
    ends = {(names[c.joint], c.first) for c in problem.end_contacts}
    return [f"{path}: {c.joint}'s contact (frames {c.first}-{c.last}) below the drawn end of "
            f"the line slides {c.drift_of_height:.1%} of the height: the stroke moves its "
            "parent further than the parent's own turn can keep it planted"
            for c in contacts if (c.joint, c.first) in ends and c.drift_of_height > END_SLIP]


TIMING_KEPT = 0.02  # of the path's length: the timing a line brush keeps (issue 10)


def _timing_warnings(figures, path: str) -> list[str]:
    """A line for each part of a path (the frames asked for in full, the eased range ends)
    whose frames moved along it by more than TIMING_KEPT (shape_px.timing), so an edit that
    changed timing never passes silently."""
    timing = figures.shape_px.timing if figures.shape_px is not None else None
    if timing is None:
        return []
    out = []
    if timing.full > TIMING_KEPT:
        out.append(f"{path}: timing: the frames asked for in full moved up to "
                   f"{timing.full:.1%} of the path's length along it (over "
                   f"{TIMING_KEPT:.0%})")
    if timing.eased_ends > TIMING_KEPT:
        out.append(f"{path}: timing: the eased range ends put frames up to "
                   f"{timing.eased_ends:.1%} of the path's length from their places along it "
                   f"(over {TIMING_KEPT:.0%}): the range is too short to blend back to the "
                   "input in time; a longer `range` keeps them")
    return out


DEPTH_KEPT = 0.01  # of skeleton height: the mean depth change a line brush keeps (issue 10)


def _depth_warnings(problem: EditProblem, figures, path: str) -> list[str]:
    """A line when a line brush moved its target in depth (in the space) by more than
    DEPTH_KEPT of the height on average, unless the spec loosened `weights.depth` below its
    default (asked for depth freedom): E_D is a weight, and held contacts that cannot follow
    the stroke across the view pull on it (a root path drawn from above sinks the hips so the
    planted legs reach), so such an edit never passes silently."""
    if not problem.brush.damped_fit or problem.settings.w_depth < Settings().w_depth:
        return []
    change = figures.depth_change
    if (change.mean_of_height or 0.0) <= DEPTH_KEPT:
        return []
    held = " with contacts held" if problem.contacts else ""
    return [f"{path}: depth: the target moved {change.mean_of_height:.1%} of the height in "
            f"depth on average (up to {change.of_height:.1%}; over {DEPTH_KEPT:.0%}){held}: the "
            "stroke asks for more across the view than the pose can give at its depth "
            "(`weights.depth` holds depth firmer)"]


def _fk_after_edit(before: Motion, edited: Motion, fk_before: tuple[np.ndarray, np.ndarray]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """World FK of the edited clip: the input's on the frames the edit left alone (all but
    its range), recomputed on the frames it changed."""
    if edited.values.shape != before.values.shape:
        return forward_kinematics(edited.skeleton, edited.values)
    positions, rotations = fk_before[0].copy(), fk_before[1].copy()
    changed = np.flatnonzero(np.any(edited.values != before.values, axis=1))
    if len(changed):
        span = slice(int(changed[0]), int(changed[-1]) + 1)
        positions[span], rotations[span] = forward_kinematics(edited.skeleton,
                                                              edited.values[span])
    return positions, rotations


def _refine_for_contacts(problem: EditProblem, edited: Motion, before: np.ndarray,
                         level: int) -> bool:
    """Whether a finer level is needed (Lee & Shin's refinement): a held contact still slips
    more than CONTACT_REFINE of the skeleton height, and the level can still get finer."""
    first, last = problem.first, problem.last
    if not problem.contacts or \
            level_intervals(level, first, last, edited.fps) >= last - first:
        return False
    pos = forward_kinematics(problem.skeleton, edited.values[first:last + 1])[0]
    limit = CONTACT_REFINE * problem.skeleton.height()
    for c in problem.contacts:
        lo, hi = max(c.first, first), min(c.last, last)
        if lo > hi:
            continue
        slip = np.linalg.norm(pos[lo - first:hi - first + 1, c.joint] - before[lo:hi + 1, c.joint],
                              axis=1)
        if slip.max() > limit:
            return True
    return False


def _stroke_missed(problem: EditProblem, edited: Motion,
                   fk_before: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """Frames where a line brush on a path still misses its goal by more than
    STROKE_REFINE_PX, among those the stroke asks for in full (issue 10, fast motion).
    `fk_before`: the world FK of the edit's input (the edit changes only its range)."""
    plan = problem.plan
    if not problem.brush.damped_fit or plan.target_kind.static:
        return np.zeros(0, dtype=int)
    first, last = problem.first, problem.last
    pos, rot = fk_before[0][:last + 1].copy(), fk_before[1][:last + 1].copy()
    pos[first:], rot[first:] = forward_kinematics(problem.skeleton,
                                                  edited.values[first:last + 1])
    target = plan.target
    placed = place_candidate(target.kind, target.joints, plan.space, pos, rot, target.frames)
    miss = np.linalg.norm(placed.px - problem.goals.px, axis=1)
    return np.asarray(target.frames)[full_weight(plan, edited.fps) & (miss > STROKE_REFINE_PX)]


def _damping_around(missed: np.ndarray, first: int, last: int, fps: float,
                    before: np.ndarray | None) -> np.ndarray:
    """The fit's damping per frame of the range for the next refinement level: none within
    STROKE_UNDAMPED_S of a missed frame, coming back (sin^2) over as long again, and none
    wherever an earlier refinement level had none."""
    reach = max(STROKE_UNDAMPED_S * fps, 1.0)
    frames = np.arange(first, last + 1)
    gap = np.min(np.abs(frames[:, None] - np.asarray(missed)[None, :]), axis=1)
    kept = np.sin(0.5 * np.pi * np.clip((gap - reach) / reach, 0.0, 1.0)) ** 2
    return kept if before is None else np.minimum(kept, before)


def _undamped_spans(damping: np.ndarray | None, first: int) -> list[list[int]] | None:
    """The runs of frames a refinement level fitted with less than full damping (None: no
    such level)."""
    if damping is None or not np.any(damping < 1.0):
        return None
    low = np.flatnonzero(damping < 1.0)
    breaks = np.flatnonzero(np.diff(low) > 1)
    starts = np.concatenate([[low[0]], low[breaks + 1]])
    ends = np.concatenate([low[breaks], [low[-1]]])
    return [[int(first + a), int(first + b)] for a, b in zip(starts, ends)]
