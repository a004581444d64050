"""Twist edits (beyond the paper, whose Sec. 9 names the missing control of axial twist): turn a
joint about its own bone axis.

The angle is given (`twist: {joint: J, degrees: D}`) or read from the stroke, a short arc drawn
across the limb around its projected axis: each stroke point's camera ray meets the limb,
taken as a cylinder of radius `radius` x bone length about the bone at t_c (or, looking down
the bone, the plane across it), and the angle that point has about the axis is measured; the
sweep is the slope of those angles over the stroke's arc length (a line fit, capped by their
10th-90th percentile spread against hooks at the stroke's ends). A point on the
limb's surface turned by the twist moves along exactly that arc.

The turn is R_J <- R_J Rot(b, theta(t)), b the bone's direction in J's frame: the bone (J's
child) keeps its direction and every joint outside J's subtree keeps its position; theta(t)
is theta at t_c shaped over the range by the line edit's B-spline displacement map (zero, with
its derivatives, at the range's ends), and reduced on the frames where it would push J past its
joint limits further than the input already was.
"""

from __future__ import annotations

import numpy as np

from ..motion.kinematics import forward_kinematics, local_rotations
from ..motion.motion import Motion
from ..motion.profiles import bone_direction
from ..motion.rotations import (
    matrix_from_quat,
    quat_compose,
    quat_conjugate,
    quat_from_matrix,
    quat_from_rotvec,
    rotvec_from_matrix,
    rotvec_from_quat,
)
from ..quantiles import percentile
from ..sketch.plan import EditPlan, place_candidate
from ..sketch.spaces import build_space
from ..spec.camera import Camera
from .displacement import evaluate_displacement, fit_displacement, level_intervals
from .result import (
    CandidateFigure,
    ContactRun,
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
    TargetFigure,
    TwistFigures,
)

LIMIT_BISECTIONS = 30


def pixel_rays(camera: Camera, px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World ray origins and unit directions (n x 3 each) through pixels."""
    px = np.asarray(px, dtype=float).reshape(-1, 2)
    x = (px[:, 0] - camera.cx) / camera.fx
    y = (camera.cy - px[:, 1]) / camera.fy
    rot = camera.world_from_camera[:3, :3]
    if camera.orthographic:
        origins = camera.position + np.stack([x, y, np.zeros_like(x)], axis=1) @ rot.T
        dirs = np.broadcast_to(-rot[:, 2], origins.shape).copy()
    else:
        dirs = np.stack([x, y, -np.ones_like(x)], axis=1) @ rot.T
        origins = np.broadcast_to(camera.position, dirs.shape).copy()
    return origins, dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


def _perpendicular_frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit e1, e2 with e1 x e2 = axis."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def stroke_sweep_deg(camera: Camera, stroke: np.ndarray, start: np.ndarray, end: np.ndarray,
                     radius: float) -> tuple[float, float]:
    """Degrees a stroke sweeps about the bone from `start` to `end` (world points), read on a
    cylinder of `radius` about it (right-hand rule about start -> end), and the share of the
    stroke's points that lie on the limb (off it, a point is read at the limb's silhouette)."""
    axis = end - start
    axis = axis / np.linalg.norm(axis)
    e1, e2 = _perpendicular_frame(axis)
    origins, dirs = pixel_rays(camera, stroke)
    w = origins - start
    d_perp = dirs - np.outer(dirs @ axis, axis)
    w_perp = w - np.outer(w @ axis, axis)
    a = np.einsum("ij,ij->i", d_perp, d_perp)
    b = 2 * np.einsum("ij,ij->i", w_perp, d_perp)
    c = np.einsum("ij,ij->i", w_perp, w_perp) - radius ** 2
    along = np.abs(dirs @ axis)
    radial = np.empty_like(origins)
    on_limb = np.zeros(len(origins), dtype=bool)
    length = float(np.linalg.norm(end - start))
    for i in range(len(origins)):
        if along[i] > 0.95:  # looking down the bone: the plane across its middle
            mid = 0.5 * (start + end)
            s = (mid - origins[i]) @ axis / (dirs[i] @ axis)
            hit = origins[i] + s * dirs[i]
            radial[i] = hit - start - ((hit - start) @ axis) * axis
            on_limb[i] = np.linalg.norm(radial[i]) <= 1.5 * radius
            continue
        disc = b[i] ** 2 - 4 * a[i] * c[i]
        s = (-b[i] - np.sqrt(disc)) / (2 * a[i]) if disc >= 0 else -b[i] / (2 * a[i])
        radial[i] = w_perp[i] + s * d_perp[i]  # off the limb: its silhouette
        along_bone = (w[i] + s * dirs[i]) @ axis
        on_limb[i] = disc >= 0 and -0.25 * length <= along_bone <= 1.25 * length
    angles = np.unwrap(np.arctan2(radial @ e2, radial @ e1))
    # The sweep is the slope of a line fitted to angle over the stroke's arc length: exact for
    # an arc drawn at any pace along it, and little moved by jitter or a hook at one end.
    steps = np.linalg.norm(np.diff(np.asarray(stroke, dtype=float), axis=0), axis=1)
    share = np.concatenate(([0.0], np.cumsum(steps))) / max(float(steps.sum()), 1e-12)
    slope = np.polyfit(share, angles, 1)[0]
    # A hook where the pen lands or lifts adds length and wild angles at the ends: the spread
    # of the angles between their 10th and 90th percentiles (over the points' arc-length
    # share, 0.8 of an evenly drawn arc) is not moved by it; the smaller of the two wins.
    inner = np.interp([0.1, 0.9], share, angles)
    spread = (percentile(angles, 90) - percentile(angles, 10)) / 0.8
    robust = np.sign(inner[1] - inner[0]) * min(spread, abs(slope)) if len(angles) > 4 else slope
    return float(np.degrees(robust)), float(on_limb.mean())


def twist_plan(motion: Motion, edit, camera: Camera, frame_range: tuple[int, int],
               fk: tuple[np.ndarray, np.ndarray]) -> EditPlan:
    """The plan a twist edit is reported and drawn with: its space and the joint's path."""
    sk = motion.skeleton
    joint = sk.index[edit.twist.joint]
    frame_joint = sk.index[edit.space.local] if edit.space.local else None
    space = build_space(sk, fk[0], fk[1], camera, edit.frame, frame_joint, edit.space.dynamic)
    frames = np.arange(frame_range[0], frame_range[1] + 1)
    cand = place_candidate("joint_path", (joint,), space, fk[0], fk[1], frames)
    parent = int(sk.parents[joint])
    return EditPlan(edit, camera, space, frame_range, [cand], 0, cand.px.copy(),
                    parent if parent >= 0 else joint, [joint], [], None, None)


def twist_angle_deg(motion: Motion, edit, camera: Camera, fk) -> tuple[float, bool, float]:
    """The requested twist at t_c in degrees, whether it was read from the stroke, and the
    share of the stroke on the limb (1 for given degrees)."""
    spec = edit.twist
    if spec.degrees is not None:
        return spec.degrees, False, 1.0
    sk = motion.skeleton
    j = sk.index[spec.joint]
    bone = bone_direction(sk, j)
    length = float(np.linalg.norm(_bone_offset(sk, j)))
    start = fk[0][edit.frame, j]
    end = start + fk[1][edit.frame, j] @ (bone * length)
    degrees, on_limb = stroke_sweep_deg(camera, edit.stroke, start, end, spec.radius * length)
    return degrees, True, on_limb


def twist_profile(first: int, last: int, t_c: int, level: int, fps: float) -> np.ndarray:
    """The line edit's displacement-map shape over the range's frames, 1 at t_c."""
    frames = np.arange(first, last + 1)
    if last - first < 2:
        return (frames == t_c).astype(float)
    intervals = level_intervals(level, first, last, fps)
    coef = fit_displacement(np.array([t_c]), np.ones((1, 1)), first, last, intervals, fps,
                            smooth=True)
    shape = evaluate_displacement(coef, frames, first, last, intervals)[:, 0]
    return shape / shape[t_c - first]


def _excess(profile, joint: int, rotvec_deg: np.ndarray) -> np.ndarray:
    """Per frame, the largest excess (degrees) past the joint's limits, any axis."""
    from ..motion.profiles import limit_excess_deg

    return limit_excess_deg(profile.dof(joint), rotvec_deg).max(axis=1, initial=0.0)


def apply_twist(motion: Motion, joint: int, frames: np.ndarray, degrees: np.ndarray,
                profile) -> tuple[np.ndarray, int]:
    """Turn `joint` about its bone by `degrees` per frame (in place), each frame's angle cut
    back (bisection) where it would push the joint further past its limits than the input.
    Returns the angles applied and the number of frames cut back."""
    sk = motion.skeleton
    bone = bone_direction(sk, joint)
    base = quat_from_matrix(local_rotations(sk, motion.values[frames])[:, joint])
    before = _excess(profile, joint, np.degrees(rotvec_from_quat(base)))

    def turned(scale: np.ndarray) -> np.ndarray:
        return quat_compose(base, quat_from_rotvec(np.outer(np.radians(degrees * scale), bone)))

    scale = np.ones(len(frames))
    bad = _excess(profile, joint, np.degrees(rotvec_from_quat(turned(scale)))) > before + 1e-6
    if bad.any():
        lo, hi = np.zeros(len(frames)), np.ones(len(frames))
        for _ in range(LIMIT_BISECTIONS):
            mid = 0.5 * (lo + hi)
            ok = _excess(profile, joint, np.degrees(rotvec_from_quat(turned(mid)))) \
                <= before + 1e-6
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        scale = np.where(bad, lo, 1.0)
    changed = degrees * scale != 0
    motion.set_rotations(joint, frames[changed], matrix_from_quat(turned(scale)[changed]))
    return degrees * scale, int(bad.sum())


def measured_twist_deg(before: Motion, after: Motion, joint: int, frame: int) -> float:
    """The turn about the bone between two clips' local rotations of `joint` at `frame`
    (degrees), from the output rotations as written."""
    sk = before.skeleton
    bone = bone_direction(sk, joint)
    r0 = quat_from_matrix(local_rotations(sk, before.values[frame:frame + 1])[:, joint])
    r1 = quat_from_matrix(local_rotations(sk, after.values[frame:frame + 1])[:, joint])
    delta = rotvec_from_quat(quat_compose(quat_conjugate(r0), r1))[0]
    return float(np.degrees(delta @ bone))


def twist_figures(before: Motion, after: Motion, joint: int, plan: EditPlan,
                  requested: float, from_stroke: bool, limited: int) -> TwistFigures:
    """The report's `twist` block: requested and measured angles, bone direction change,
    largest move of a joint outside the twisted joint's subtree."""
    sk = before.skeleton
    first, last = plan.frame_range
    frames = np.arange(first, last + 1)
    pos0, rot0 = forward_kinematics(sk, before.values[frames])
    pos1, rot1 = forward_kinematics(sk, after.values[frames])
    bone = bone_direction(sk, joint)
    d0 = np.einsum("fij,j->fi", rot0[:, joint], bone)
    d1 = np.einsum("fij,j->fi", rot1[:, joint], bone)
    bone_change = np.degrees(np.arccos(np.clip(np.einsum("fi,fi->f", d0, d1), -1.0, 1.0)))
    subtree = {j for j in range(len(sk)) if j != joint and joint in sk.ancestors(j)}
    keep = [j for j in range(len(sk)) if j not in subtree]
    outside = float(np.linalg.norm(pos1[:, keep] - pos0[:, keep], axis=2).max())
    k = plan.edit.frame - first
    end = pos1[k, joint] + d1[k] * float(np.linalg.norm(_bone_offset(sk, joint)))
    px, _ = plan.camera.project(np.stack([pos1[k, joint], end]))
    return TwistFigures(sk.names[joint], float(requested), from_stroke,
                        measured_twist_deg(before, after, joint, plan.edit.frame), limited,
                        float(bone_change.max()), OfHeight(outside, outside / sk.height()),
                        [[float(v) for v in p] for p in px])


def _bone_offset(sk, joint: int) -> np.ndarray:
    """The joint's bone: its first child's OFFSET, or its End Site's."""
    kids = sk.children[joint]
    return (np.asarray(sk.offsets[kids[0]], dtype=float) if kids
            else np.asarray(sk.joints[joint].end_sites[0][0], dtype=float))


def run_twist(motion: Motion, edit, camera: Camera, settings, profile, contacts, fk,
              pins=None):
    """Solve a twist edit on `motion` (left unchanged): (plan, EditResult)."""
    import time

    from ..sketch.plan import edit_range
    from .pins import hold_pins, pin_report

    start = time.perf_counter()
    sk = motion.skeleton
    joint = sk.index[edit.twist.joint]
    probe = build_space(sk, fk[0], fk[1], camera, edit.frame,
                        sk.index[edit.space.local] if edit.space.local else None,
                        edit.space.dynamic)
    first, last = edit_range(edit, motion, fk[0], probe, settings)
    plan = twist_plan(motion, edit, camera, (first, last), fk)
    requested, from_stroke, on_limb = twist_angle_deg(motion, edit, camera, fk)
    warnings = []
    if on_limb < 0.5:
        warnings.append(f"{edit.path}.stroke: only {100 * on_limb:.0f}% of the twist stroke "
                        f"lies on {edit.twist.joint}'s limb (radius {edit.twist.radius:g} of "
                        f"its bone); read as {requested:.1f} degrees")
    frames = np.arange(first, last + 1)
    shape = twist_profile(first, last, edit.frame, edit.brush.level, motion.fps)
    inner = (shape != 0) & (frames > first) & (frames < last) if last - first >= 2 \
        else frames == edit.frame
    edited = motion.copy()
    _, limited = apply_twist(edited, joint, frames[inner], requested * shape[inner], profile)
    iterations, turned = 0, []
    if pins:
        span = (first + 1, last - 1) if last - first >= 2 else (edit.frame, edit.frame)
        iterations, _, _, turned = hold_pins(edited, pins, span, fk, plan, profile, contacts,
                                             settings)
    figures = twist_report(motion, edited, plan, joint, contacts, profile, fk[0],
                           SolverFigures("analytic twist", True, iterations, 1))
    figures.moving_joints = [sk.names[j] for j in sorted({joint, *turned})]
    figures.twist = twist_figures(motion, edited, joint, plan, requested, from_stroke, limited)
    if pins:
        figures.pins = pin_report(pins, edited, fk, camera, edit.frame)
    return plan, EditResult(edited, figures, warnings,
                            EditTimings(ik_s=time.perf_counter() - start))


def twist_report(before: Motion, after: Motion, plan: EditPlan, joint: int, contacts,
                 profile, positions_before: np.ndarray, solver: SolverFigures) -> EditFigures:
    """The common per-edit figures of a twist edit (its target is the joint's path, which
    the twist leaves in place) and how it was solved."""
    sk = before.skeleton
    first, last = plan.frame_range
    frames = np.arange(first, last + 1)
    pos_after, rot_after = forward_kinematics(sk, after.values)
    target = plan.target
    placed = place_candidate("joint_path", target.joints, plan.space, pos_after, rot_after,
                             frames)
    res = np.linalg.norm(placed.px - target.px, axis=1)
    height = sk.height()
    moved = np.linalg.norm(pos_after - positions_before, axis=2)
    drift = 0.0
    held = []
    subtree = {j for j in range(len(sk)) if joint in sk.ancestors(j)}
    for c in contacts:
        if c.joint in subtree and c.last >= first and c.first <= last:
            held.append(ContactRun(sk.names[c.joint], c.first, c.last))
            drift = max(drift, float(moved[c.first:c.last + 1, c.joint].max(initial=0.0)))
    exc_b = _excess(profile, joint, np.degrees(rotvec_from_matrix(
        local_rotations(sk, before.values[frames])[:, joint])))
    exc_a = _excess(profile, joint, np.degrees(rotvec_from_matrix(
        local_rotations(sk, after.values[frames])[:, joint])))
    grew = exc_a - exc_b
    depth = float(np.max(np.abs(placed.depths - target.depths)))
    return EditFigures(
        target=TargetFigure("joint_path", [sk.names[joint]]),
        candidates=[CandidateFigure("joint_path", [sk.names[joint]], 0.0)],
        chosen=0,
        range=[int(first), int(last)],
        residual_px=Residuals(MeanMax(0.0, 0.0), MeanMax(float(res.mean()), float(res.max())),
                              res.tolist()),
        depth_change=DepthChange(depth, depth / height),
        max_joint_displacement=OfHeight(float(moved.max()), float(moved.max() / height)),
        moving_joints=[sk.names[joint]],
        translated_joint=None,
        held_contacts=held,
        contact_drift=OfHeight(drift, drift / height),
        limit_violations=LimitFigures(int((grew > 1e-3).sum()),
                                      float(grew.max(initial=0.0).clip(0))),
        edited_px=placed.px.tolist(),
        per_frame=PerFrame([int(f) for f in frames], res.tolist(),
                           moved[frames].max(axis=1).tolist()),
        solver=solver,
    )
