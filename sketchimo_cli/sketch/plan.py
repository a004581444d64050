"""One edit's sketch plan: its space, range, candidate targets, the chosen one and the
stroke constraints (c_i, d_i) the solver must meet. This is what `sketchimo space` shows."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..brushes import brush
from ..motion.kinematics import forward_kinematics
from ..motion.motion import Motion
from ..motion.speed import joint_speed
from ..spec.camera import Camera
from ..spec.model import EditSpec, Settings
from ..targets import TargetKind, offered_targets, target_kind
from ..targets.body_line import (
    DEPTH_HOLD,
    LENGTH_SLACK,
    bone_reach,
    bone_screen_range,
    fit_own_length,
    held_bones,
    straight_goals,
)
from .bounds import speed_based_range, view_dependent_range
from .conditioning import (
    HOOK_ANGLE_DEG,
    Conditioned,
    condition_stroke,
    end_turn,
    hooks_follow,
    line_joint_sigmas,
    line_sigma_caps,
)
from .matching import (
    TIMING_SLACK,
    WOBBLE_JITTER_PX,
    choose_target,
    correspondence_parameters,
    covered_vertices,
    match_cost,
    polyline_length,
    register_ends,
    stroke_points,
)
from .selection import chain_top, drawn_joints, moving_joints, translation_joint
from .spaces import SketchSpace, build_space

TIE_PX = 1.0  # Eq. 11 costs this close (pixels) count as a tie, broken by depth


@dataclass
class Candidate:
    """A target placed in the sketch space: one vertex per joint (lines) or frame (paths)."""

    kind: str
    joints: tuple[int, ...]
    frames: np.ndarray   # the frame of each vertex
    points: np.ndarray   # vertices as shown in the space (n x 3)
    px: np.ndarray       # projected (n x 2)
    depths: np.ndarray   # camera depth of each vertex as shown (n)
    cost: float = 0.0
    reverse: bool = False
    speed: np.ndarray | None = None   # per vertex, file units per second (paths only)


@dataclass
class EditPlan:
    """Everything about one edit that is fixed before the solve."""

    edit: EditSpec
    camera: Camera
    space: SketchSpace
    frame_range: tuple[int, int]
    candidates: list[Candidate]
    chosen: int
    stroke_targets: np.ndarray     # the stroke point c_i of each chosen-target vertex (n x 2)
    top_joint: int
    moving: list[int]
    warnings: list[str] = field(default_factory=list)
    brushed: np.ndarray | None = None   # target vertices under a non-line brush
    translation_joint: int | None = None  # a root-path edit moves this joint's translation
    stroke: Conditioned | None = None   # the stroke as conditioned for matching
    stroke_params: np.ndarray | None = None  # each vertex's parameter along the stroke
    correspondence: str = "timing"
    stroke_covered: np.ndarray | None = None  # vertices the stroke reaches (None: all)
    matched_stroke: np.ndarray | None = None  # the stroke in the target's direction that
    # stroke_params run along (a body line's: continued past its ends, targets.body_line)
    line_ends: tuple[float, float] | None = None  # a body line's: px the stroke's drawn start
    # and end were read continued (> 0) or trimmed (< 0) to what the line can show
    line_px: float | None = None  # a body line's on-screen length at t_c (px)

    @property
    def target(self) -> Candidate:
        return self.candidates[self.chosen]

    @property
    def target_kind(self) -> TargetKind:
        return target_kind(self.target.kind)


def place_candidate(kind: str, joints: tuple[int, ...], space: SketchSpace,
                    positions: np.ndarray, rotations: np.ndarray,
                    frames: np.ndarray) -> Candidate:
    """A target's vertices as shown in the space, projected, from world FK of a motion."""
    placer = target_kind(kind)
    pts, vertex_frames = placer.place(space, positions, rotations, joints, frames)
    px, depth = space.camera.project(pts)
    speed = None
    if placer.is_path:
        world = positions[:, list(joints)].mean(axis=1)
        speed = joint_speed(world, 1.0)[frames]   # file units per frame
    return Candidate(kind, joints, vertex_frames, pts, px, depth, speed=speed)


MIN_BRUSH_FRAMES = 3  # a speed-based range shorter than this has nothing to re-time


def edit_range(edit: EditSpec, motion: Motion, positions: np.ndarray, space: SketchSpace,
               settings: Settings, warnings: list[str] | None = None) -> tuple[int, int]:
    """The explicit range, the speed-based one for timing brushes (Eq. 24), or Eq. 9-10.

    A speed-based range that collapses (the joint is slower than the threshold at t_c:
    fewer than MIN_BRUSH_FRAMES frames) falls back to the view-dependent range, with a
    warning appended to `warnings`."""
    if edit.frame_range is not None:
        return edit.frame_range
    height = motion.skeleton.height()
    if brush(edit.brush.kind).speed_range:
        first, last = _speed_range(edit, motion, positions, settings, height)
        if last - first + 1 >= MIN_BRUSH_FRAMES:
            return first, last
        centroids = positions.mean(axis=1) + space.warp
        fallback = view_dependent_range(centroids, space.camera, edit.frame, height,
                                        settings.eta_px, settings.frames_per_height,
                                        settings.max_frames)
        if warnings is not None:
            warnings.append(
                f"{edit.path}: the speed-based range (Eq. 24) collapses to [{first}, {last}] "
                f"(the joint is slower than range.speed_threshold "
                f"{settings.speed_threshold:g} heights/s at frame {edit.frame}); using the "
                f"view-dependent range [{fallback[0]}, {fallback[1]}] instead (give `range` "
                "to choose)")
        return fallback
    centroids = positions.mean(axis=1) + space.warp
    return view_dependent_range(centroids, space.camera, edit.frame, height, settings.eta_px,
                                settings.frames_per_height, settings.max_frames)


def _speed_range(edit: EditSpec, motion: Motion, positions: np.ndarray, settings: Settings,
                 height: float) -> tuple[int, int]:
    """Eq. 24 for the edit's drawn joint."""
    name = edit.target.joint or motion.skeleton.names[
        drawn_joints(motion.skeleton, edit.select)[-1]]
    joint = motion.skeleton.index[name]
    step = np.linalg.norm(np.diff(positions[:, joint], axis=0), axis=1)
    speed = np.concatenate([[step[0] if len(step) else 0.0], step])
    speed = speed / motion.frame_time / height
    return speed_based_range(speed, edit.frame, settings.speed_threshold, settings.max_frames)


def plan_edit(motion: Motion, edit: EditSpec, camera: Camera, settings: Settings,
              fk: tuple[np.ndarray, np.ndarray] | None = None, profile=None) -> EditPlan:
    """Build an edit's sketch space and constraints from the motion the edit receives
    (`profile`: the DoF profile the solve will use, so a body line's fit knows which of its
    joints cannot turn)."""
    sk = motion.skeleton
    positions, rotations = fk if fk is not None else forward_kinematics(sk, motion.values)
    frame_joint = sk.index[edit.space.local] if edit.space.local else None
    space = build_space(sk, positions, rotations, camera, edit.frame, frame_joint,
                        edit.space.dynamic)
    warnings: list[str] = []
    first, last = edit_range(edit, motion, positions, space, settings, warnings)
    frames = np.arange(first, last + 1)
    # Targets are matched against the stroke smoothed but with its ends as drawn; hooks are
    # then dropped where the chosen target does not turn as sharply itself.
    conditioned = condition_stroke(edit.stroke, settings.stroke_smooth_px, hooks=False)
    stroke = conditioned.points
    candidates = []
    for defn in offered_targets(sk, edit.select):
        cand = place_candidate(defn.kind, defn.joints, space, positions, rotations, frames)
        cand.cost, cand.reverse = match_cost(cand.px, stroke)
        candidates.append(cand)
    chosen = _chosen_index(edit, candidates, sk)
    target = candidates[chosen]
    caps = line_sigma_caps(target.px, target.reverse) \
        if target_kind(target.kind).cornered(target.joints) else None
    if settings.stroke_hooks or caps is not None or target_kind(target.kind).is_path:
        conditioned = condition_stroke(edit.stroke, settings.stroke_smooth_px,
                                       settings.stroke_hooks,
                                       _target_turns(target, edit.stroke), sigma_cap=caps,
                                       jitter_px=conditioned.jitter_px,
                                       target_px=target.px if caps is None else None)
        stroke = conditioned.points
    if np.any(target.depths <= 0):
        warnings.append(f"{edit.path}: the chosen target lies behind camera '{camera.name}'")
    brushed = brush(edit.brush.kind).brushed(target.px, stroke, edit.brush)
    if brushed is not None:
        if not brushed.any():
            raise ValueError(f"the {edit.brush.kind} stroke touches no part of "
                             f"{sk.names[target.joints[0]]}'s path (no frame within "
                             f"{edit.brush.radius_px:g} px of it)")
    moved = translation_joint(sk, motion.values, edit.select)
    top = moved if moved is not None else chain_top(sk, edit.select)
    rotating = [] if moved is not None else moving_joints(sk, edit.select)
    warnings.extend(f"{edit.path}: {note}" for note in target_kind(target.kind).plan_notes(
        sk, target.joints, rotating, top))
    method = edit.correspondence or settings.correspondence
    # Line targets are rigid chains of bones: they take the paper's arc-length parameters.
    wobble = conditioned.jitter_px >= WOBBLE_JITTER_PX  # a hand's end may wobble off
    params = correspondence_parameters(
        target.px, stroke, target.reverse,
        method if target_kind(target.kind).is_path else "arc_length",
        TIMING_SLACK if conditioned.sigma_px > 0 else 0.0, wobble)
    oriented = stroke[::-1] if target.reverse else stroke
    covered = covered_vertices(
        target.px, stroke, target.reverse,
        method if target_kind(target.kind).is_path else "arc_length",
        TIMING_SLACK if conditioned.sigma_px > 0 else 0.0, wobble)
    points = stroke_points(target.px, oriented, params, covered)
    params, points = target_kind(target.kind).stroke_goals(target.px, oriented, params, points)
    if target_kind(target.kind).is_path and method == "timing" and conditioned.sigma_px > 0:
        notes = _registration_notes(target.px, oriented, wobble)
        warnings.extend(f"{edit.path}: {w}" for w in notes)
    line_ends = None
    if target_kind(target.kind).rigid and top in target.joints:
        turned = [j for j in rotating if len(sk.joints[j].rotation_order) == 3 and (
            profile is None or np.asarray(profile.dof(j).axes).size)]
        bones = [held_bones(f(target.points, target.depths, camera, sk.height()),
                            target.px, sk, target.joints, turned, alone)
                 for f, alone in ((bone_screen_range, False), (bone_reach, True))]
        fit = fit_own_length(target.px, oriented, target.joints.index(top),
                             _held_vertices(edit, target, sk), bone_range=bones[0],
                             reach=bones[1],
                             reconcile=settings.stroke_line_length == "reconcile")
        if fit is None:
            warnings.append(f"{edit.path}: {_unread_line(target.px, stroke, sk.names[top])}; "
                            "its bones keep their lengths, so it is met at arc-length "
                            "fractions")
        else:
            oriented, params, covered = fit.points, fit.params, fit.covered
            rough = line_joint_sigmas(target.px) < conditioned.sigma_px
            points = straight_goals(oriented, params, covered, rough)
            line_ends = (0.0, 0.0)
            if any(abs(x) >= ENDS_NOTE_PX for x in fit.ends):
                line_ends = fit.ends[::-1] if target.reverse else fit.ends
                read = fit.read_stroke()
                conditioned = replace(conditioned, points=read[::-1] if target.reverse
                                      else read)
                if any(abs(x) >= ENDS_WARN_PX for x in fit.ends):
                    warnings.append(f"{edit.path}: {_ends_note(fit, target, sk)}")
    plan = EditPlan(edit, camera, space, (first, last), candidates, chosen, points, top,
                    rotating, warnings, brushed, moved, conditioned, params, method, covered)
    plan.matched_stroke = oriented
    if line_ends is not None:
        plan.line_ends = (float(line_ends[0]), float(line_ends[1]))
        plan.line_px = float(np.sum(np.linalg.norm(np.diff(target.px, axis=0), axis=1)))
    return plan


ENDS_NOTE_PX = 0.05  # stroke ends that would be read continued or trimmed by less stay as drawn
ENDS_WARN_PX = 1.0  # an end read by less is not worth a warning nor named in one (the report's
# stroke.line_ends still carries it): about the jitter left on a hand-drawn stroke after its
# smoothing, and under the gate's 3 px by far


def _ends_note(fit, target: Candidate, skeleton) -> str:
    """One line saying how far the stroke's ends were read trimmed or continued to what the
    line can show on screen (fit_own_length), per end, by joint: only the ends read by
    ENDS_WARN_PX or more (a sub-pixel reading at the other end is jitter, not the hand's)."""
    names = skeleton.names
    ends = [(names[target.joints[k]], px) for k, px in
            ((0, fit.ends[0]), (len(target.joints) - 1, fit.ends[1])) if abs(px) >= ENDS_WARN_PX]
    if target.reverse:
        ends = ends[::-1]   # as drawn
    signs = {px > 0 for _, px in ends}
    how = "shorter" if signs == {True} else "longer" if signs == {False} else \
        "longer at one end and shorter at the other"
    parts = [f"its {joint} end read {abs(px):.1f} px ({100 * abs(px) / fit.line_px:.1f}%) "
             f"{'longer' if px > 0 else 'shorter'}" for joint, px in ends]
    return (f"stroke {how} than the body line {names[target.joints[0]]}-"
            f"{names[target.joints[-1]]} can show (bones keep their lengths; each joint's "
            f"depth held within {100 * DEPTH_HOLD:g}% of the height): {', '.join(parts)}; "
            "settings.stroke.line_length: as_drawn gates the stroke as drawn")


def _registration_notes(target_px: np.ndarray, oriented: np.ndarray, wobble: bool = True
                        ) -> list[str]:
    """What the timing correspondence read at the stroke's ends, in words: where it runs
    past or stops short of the path (sketch.matching.register_ends), so that frames placed
    along only part of the stroke or of the path are never so silently."""
    u_b, u_e, s_b, s_e = register_ends(target_px, oriented, wobble=wobble)
    notes = []
    for end, past, short in (("start", s_b, u_b), ("end", 1.0 - s_e, 1.0 - u_e)):
        if past > 0:
            notes.append(f"the stroke runs {100 * past:.1f}% of its length past the path's "
                         f"{end}; that part of it is not used")
        elif short > 0:
            notes.append(f"the stroke stops {100 * short:.1f}% of the path's length short of "
                         f"its {end}; the frames past it follow the stroke's {end}")
    return notes


def _held_vertices(edit: EditSpec, target: Candidate, skeleton) -> tuple[int, ...]:
    """The line's vertices pinned where they are at t_c (they keep their place like the top
    joint): pins without a point `at` whose frames include t_c."""
    out = []
    for pin in edit.pins:
        j = skeleton.index.get(pin.joint)
        frames = pin.frames or (edit.frame, edit.frame)
        if j in target.joints and pin.at is None and frames[0] <= edit.frame <= frames[1]:
            out.append(target.joints.index(j))
    return tuple(out)


def _unread_line(line_px: np.ndarray, stroke: np.ndarray, top: str) -> str:
    """Why a body line's stroke is not read with the line's own length, in words: its length
    (more than LENGTH_SLACK off the line's), or, of about the line's length, its ends about
    the top joint, which keeps its place (a stroke drawn away from it read '0% shorter than
    the body line (more than 10% off what it can show)')."""
    change = polyline_length(stroke) / max(polyline_length(line_px), 1e-12) - 1
    if abs(change) > LENGTH_SLACK:
        return (f"the stroke is {100 * abs(change):.0f}% {'longer' if change > 0 else 'shorter'}"
                f" than the body line (more than {100 * LENGTH_SLACK:g}% off what it can show)")
    return (f"the stroke's ends lie more than {100 * LENGTH_SLACK:g}% of the body line's "
            f"length past or short of what the line can show about its top joint {top}, "
            "which keeps its place")


def _target_turns(target: Candidate, stroke: np.ndarray) -> tuple[bool, bool]:
    """Whether the target turns sharply near the stroke's start and end and the stroke's
    hook there follows it (then that hook is kept: see sketch.conditioning)."""
    px = target.px[::-1] if target.reverse else target.px
    start, end = end_turn(px)[1], end_turn(px[::-1])[1]
    follow = hooks_follow(stroke, px)
    return start > HOOK_ANGLE_DEG and follow[0], end > HOOK_ANGLE_DEG and follow[1]


def _chosen_index(edit: EditSpec, candidates: list[Candidate], skeleton) -> int:
    kind = edit.target.kind
    if kind == "auto":
        # Re-timing and smoothing brush a path over time: only paths are candidates then.
        paths_only = brush(edit.brush.kind).paths_only
        allowed = [i for i, c in enumerate(candidates)
                   if not paths_only or target_kind(c.kind).is_path]
        if not allowed:
            raise ValueError(f"a {edit.brush.kind} brush needs a joint path; this selection "
                             "offers none")
        depths = [float(np.mean(candidates[i].depths)) for i in allowed]
        pick = choose_target([candidates[i].cost for i in allowed], depths, TIE_PX)
        return allowed[pick]
    for i, cand in enumerate(candidates):
        if cand.kind == kind and (edit.target.joint is None
                                  or skeleton.names[cand.joints[0]] == edit.target.joint):
            return i
    offered = ", ".join(c.kind for c in candidates)
    raise ValueError(f"target {kind} is not offered by this selection (offers: {offered})")


def _line_ends_dict(plan: EditPlan, names) -> dict:
    """A body line's ends read (EditPlan.line_ends, as drawn) with the joint at each, for the
    pictures; nothing when no end was read."""
    ends = plan.line_ends
    if ends is None or not any(abs(x) >= ENDS_NOTE_PX for x in ends):
        return {}
    joints = plan.target.joints[::-1] if plan.target.reverse else plan.target.joints
    return {"line_ends": {"start_px": ends[0], "end_px": ends[1],
                          "start_joint": names[joints[0]], "end_joint": names[joints[-1]],
                          "warn_px": ENDS_WARN_PX}}


def plan_to_dict(plan: EditPlan, skeleton, frame_time: float) -> dict:
    """The JSON form `sketchimo space` writes for one edit (speeds in file units per s)."""
    names = skeleton.names
    space = plan.space
    kind = "global" if space.parent_joint is None else "local"
    target = plan.target
    return {
        "edit": plan.edit.index,
        "frame": plan.edit.frame,
        "camera": plan.camera.name,
        "space": {"kind": kind + ("+dynamic" if space.alpha else ""),
                  "frame_joint": names[space.frame_joint] if space.frame_joint is not None
                  else None,
                  "dynamic": space.alpha},
        "range": [int(plan.frame_range[0]), int(plan.frame_range[1])],
        "resolution": [plan.camera.width, plan.camera.height],
        "candidates": [{
            "kind": c.kind,
            "joints": [names[j] for j in c.joints],
            "points_px": c.px.tolist(),
            "depths": c.depths.tolist(),
            "cost": c.cost,
            "reversed": c.reverse,
            "frames": [int(f) for f in c.frames],
            **({"speed": (c.speed / frame_time).tolist()} if c.speed is not None else {}),
        } for c in plan.candidates],
        "stroke_px": np.asarray(plan.edit.stroke, dtype=float).tolist(),
        **({"conditioned_stroke_px": plan.stroke.points.tolist()} if plan.stroke is not None
           else {}),
        **_line_ends_dict(plan, names),
        "correspondence_method": plan.correspondence,
        "chosen": plan.chosen,
        "correspondence": [{
            "vertex": i,
            "frame": int(target.frames[i]),
            "stroke_px": plan.stroke_targets[i].tolist(),
            "depth": float(target.depths[i]),
        } for i in range(len(target.frames))],
        "top_joint": names[plan.top_joint],
        "brush": plan.edit.brush.kind,
        **({"brushed": [bool(b) for b in plan.brushed]} if plan.brushed is not None else {}),
        "warnings": list(plan.warnings),
    }
