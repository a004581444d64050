"""Synthetic strokes a user could have drawn and the skeleton can reach.

A stroke is made by turning some joints (or shifting the root) by a smooth bump over the
edit's range, projecting the target in its sketch space on that deformed motion, and
resampling the polyline to evenly spaced, tablet-like points. Used for the example specs and
for regression specs on real clips: the right answer is known to exist. Test and tooling
code (tests, bench/, the example generators), not part of the package.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from sketchimo_cli.motion.contacts import default_effectors, estimate_up
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.sketch.matching import arc_parameters, sample_at
from sketchimo_cli.sketch.plan import EditPlan, place_candidate
from sketchimo_cli.targets import target_kind


def bump_weights(first: int, last: int, t_c: int, static: bool) -> np.ndarray:
    """sin^2 over the range (zero at both ends), or 1 at t_c only for a static target."""
    frames = np.arange(first, last + 1)
    if static:
        return (frames == t_c).astype(float)
    return np.sin(np.pi * (frames - first) / max(last - first, 1)) ** 2


def deformed_motion(motion: Motion, plan: EditPlan, turns: list[tuple[str, tuple, float]],
                    shift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Motion:
    """A copy with each (joint, local axis, degrees) turn and the root shift applied by the
    bump weights over the plan's range."""
    sk = motion.skeleton
    first, last = plan.frame_range
    frames = np.arange(first, last + 1)
    weight = bump_weights(first, last, plan.edit.frame, plan.target_kind.static)
    edited = motion.copy()
    rots = local_rotations(sk, motion.values[frames])
    for name, axis, degrees in turns:
        j = sk.index[name]
        unit = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        turn = Rotation.from_rotvec(np.outer(weight * np.radians(degrees), unit))
        edited.set_rotations(j, frames, Rotation.from_matrix(rots[:, j]) * turn)
    root = plan.translation_joint if plan.translation_joint is not None else sk.roots()[0]
    for axis, col in sk.position_columns(root).items():
        edited.values[frames, col] += weight * shift[axis]
    return edited


def synthetic_stroke(motion: Motion, plan: EditPlan, turns: list[tuple[str, tuple, float]],
                     shift: tuple[float, float, float] = (0.0, 0.0, 0.0),
                     decimals: int = 1, through_joints: bool = False) -> np.ndarray:
    """The stroke (n x 2 pixels, rounded) that the deformed motion's target would draw; with
    `through_joints`, a line's stroke passes through its joints (as a hand traces a pose)."""
    deformed = deformed_motion(motion, plan, turns, shift)
    first, last = plan.frame_range
    pos, rot = forward_kinematics(motion.skeleton, deformed.values)
    target = plan.target
    moved = place_candidate(target.kind, target.joints, plan.space, pos, rot,
                            np.arange(first, last + 1))
    count = max(24, 2 * len(moved.px) + 1)
    params = np.linspace(0.0, 1.0, count)
    if through_joints and target_kind(target.kind).static:
        # A line is drawn through its joints as the hand sees them: samples at fixed
        # fractions alone would cut its corners by chords (2 px at a knee at 18 px spacing).
        params = np.union1d(params, arc_parameters(moved.px))
    return np.round(sample_at(moved.px, params), decimals)


def framing_camera(motion: Motion, frame: int, view: str = "side", distance: float = 3.0,
                   fov_y: float = 40.0, resolution=(1920, 1080)) -> dict:
    """A look-at camera (spec form) aimed at the pose centroid at `frame`, `distance` skeleton
    heights away along a horizontal world axis ("side": the first horizontal axis, "front":
    the second), with the clip's own up axis (estimated from the feet)."""
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    up = estimate_up(pos, default_effectors(motion.skeleton))
    axis = int(np.argmax(np.abs(up)))
    horizontal = [a for a in range(3) if a != axis]
    centroid = pos[frame].mean(axis=0)
    direction = np.zeros(3)
    direction[horizontal[0] if view == "side" else horizontal[1]] = 1.0
    eye = centroid + distance * motion.skeleton.height() * direction
    up_vec = [0.0, 0.0, 0.0]
    up_vec[axis] = float(np.sign(up[axis]) or 1.0)
    return {"position": [round(float(v), 3) for v in eye],
            "look_at": [round(float(v), 3) for v in centroid], "up": up_vec, "fov_y": fov_y,
            "resolution": list(resolution)}


def twist_arc(motion: Motion, camera: dict, frame: int, joint: str, degrees: float,
              radius: float = 0.15, points: int = 16) -> np.ndarray:
    """A twist stroke: an arc across the limb's middle on its surface (a cylinder of `radius`
    x bone length), centred on the side facing the camera, sweeping `degrees` about the bone
    (right-hand rule), projected and rounded to 0.1 px."""
    from sketchimo_cli.motion.profiles import bone_direction
    from sketchimo_cli.spec.camera import Camera

    sk = motion.skeleton
    cam = Camera.look_at("arc", camera["position"], camera["look_at"], camera["up"],
                         camera["fov_y"], tuple(camera["resolution"]))
    pos, rot = forward_kinematics(sk, motion.values[frame:frame + 1])
    j = sk.index[joint]
    length = float(np.linalg.norm(sk.offsets[sk.children[j][0]]))
    axis = rot[0, j] @ bone_direction(sk, j)
    mid = pos[0, j] + 0.5 * length * axis
    e1 = np.cross(axis, np.eye(3)[int(np.argmin(np.abs(axis)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    facing = cam.position - mid
    start = np.arctan2(facing @ e2, facing @ e1) - np.radians(degrees) / 2
    angles = start + np.linspace(0.0, np.radians(degrees), points)
    rim = mid + radius * length * (np.outer(np.cos(angles), e1) + np.outer(np.sin(angles), e2))
    return np.round(cam.project(rim)[0], 1)
