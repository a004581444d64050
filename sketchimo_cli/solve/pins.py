"""Pins (beyond the paper, whose Sec. 9 names the missing static constraints): a joint held at
its input world position (optionally its world rotation), or at a given world point, over a
frame range.

A pin at its input position is weighed against the stroke in the edit's own solve (on the
frames it solves); every pin is then met by a per-frame pass: on the pinned frames the limb
above the pinned joint turns (the same IK kernel, no displacement map, so every frame is met)
while the edit's target joints are held where the edit put them (weight w_S, in 3D) and the
held contacts and joint limits keep holding (w_C). Where a pin and a stroke pull on the same
joint the weights decide: a pin of weight w costs w * w_C per 0.1% of height of slip. The
pass's correction fades out over PIN_EASE_S beyond the pinned frames, so the limb does not
step there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..motion.kinematics import forward_kinematics, local_rotations, local_translations
from ..motion.motion import Motion
from ..motion.profiles import bone_direction, displacement_axes
from ..motion.rotations import (
    quat_compose,
    quat_conjugate,
    quat_from_matrix,
    rotation_angle,
    rotvec_from_matrix,
)
from ..spec.model import PinSpec
from . import ik
from .result import PinError, PinFigure

if TYPE_CHECKING:
    from ..motion.contacts import Contact
    from ..motion.profiles import Profile
    from ..sketch.plan import EditPlan
    from ..spec.model import Settings

PIN_TOLERANCE_OF_HEIGHT = 1e-3   # a pin is met when it slips at most this much
PIN_ORIENT_TOLERANCE_DEG = 0.5   # ... and, when its rotation is pinned, turns at most this
PIN_EASE_S = 0.25                # the pass's correction fades out this long beyond the pin
PIN_LIMB_JOINTS = 4              # at most this many joints above the pinned joint turn


@dataclass(frozen=True)
class Pin:
    """A resolved pin: joint index, inclusive frames, optional world point."""

    joint: int
    first: int
    last: int
    at: np.ndarray | None
    orientation: bool
    weight: float
    path: str

    def targets(self, frames: np.ndarray, input_positions: np.ndarray) -> np.ndarray:
        """The pin's world position on each of `frames`."""
        if self.at is not None:
            return np.broadcast_to(self.at, (len(frames), 3))
        return input_positions[frames, self.joint]


def resolve_pins(specs: tuple[PinSpec, ...], skeleton, default_frames: tuple[int, int]
                 ) -> list[Pin]:
    """Spec pins with joint indices and frames (`default_frames` where a pin gives none)."""
    out = []
    for p in specs:
        first, last = p.frames if p.frames is not None else default_frames
        at = np.asarray(p.at, dtype=float) if p.at is not None else None
        out.append(Pin(skeleton.index[p.joint], int(first), int(last), at, p.orientation,
                       p.weight, p.path))
    return out


def _limb(skeleton, joint: int, orientation: bool) -> list[int]:
    """The joints that turn to hold a pinned joint: up to PIN_LIMB_JOINTS ancestors with three
    rotation channels below the nearest branch point (a chest or hips joint is never turned:
    that would move the rest of the body), and the joint itself for a rotation pin."""
    out = [joint] if orientation and len(skeleton.joints[joint].rotation_order) == 3 else []
    for j in skeleton.ancestors(joint)[:PIN_LIMB_JOINTS]:
        if len(skeleton.children[j]) != 1:
            break
        if len(skeleton.joints[j].rotation_order) == 3:
            out.append(j)
    return out


class PinProblem:
    """The per-frame IK holding pins together: limb variables, pins, held vertices and
    contacts. `activity` is frames x pins."""

    def __init__(self, pins: list[Pin], edited: Motion, input_positions: np.ndarray,
                 input_rotations: np.ndarray, plan: EditPlan, profile: Profile,
                 contacts: list[Contact], settings: Settings, frames: np.ndarray,
                 activity: np.ndarray, top: int):
        sk = edited.skeleton
        self.skeleton, self.profile, self.pins = sk, profile, pins
        self.frames, self.activity = frames, activity
        self.fps = edited.fps
        limbs = [j for pin in pins for j in _limb(sk, pin.joint, pin.orientation)]
        self.moving = sorted(set(limbs))
        self.top = top
        pinned = {pin.joint for pin in pins}
        # The edit's target joints, a pinned one too, are held where the edit put them: a
        # pin pulling a stroke's joint away competes with that hold by the weights.
        self.vertex_joints = [j for j in dict.fromkeys(plan.target.joints)
                              if sk.descends(j, top) and j != top]
        from .problem import overlapping

        contacts = overlapping(contacts, int(frames[0]), int(frames[-1])) if len(frames) \
            else []
        self.held = sorted({c.joint for c in contacts if sk.descends(c.joint, top)
                            and c.joint != top and c.joint not in pinned})
        self.contacts = [c for c in contacts if c.joint in self.held]
        needed = set(self.vertex_joints) | set(self.held) | set(self.moving) | pinned
        self.region = sk.region_up_to(needed, top)
        ridx = {j: r for r, j in enumerate(self.region)}
        self.anchor = int(sk.parents[top]) if sk.parents[top] >= 0 else None
        self.axes, self.rigidity, self.limited = [], [], []
        for pos, j in enumerate(self.moving):
            dof = profile.dof(j)
            self.axes.append(np.asarray(dof.axes, dtype=float).reshape(-1, 3))
            self.rigidity.append(float(dof.rigidity))
            if dof.limits_deg and len(dof.axes):
                self.limited.append(pos)
        self.layout = ik.Layout(
            parents=tuple(ridx.get(int(sk.parents[j]), -1) if j != top else -1
                          for j in self.region),
            moving=tuple(ridx[j] for j in self.moving),
            dof_counts=tuple(len(a) for a in self.axes),
            root_axes=(),
            frame_parent=-1,
            vertices=tuple(ridx[j] for j in self.vertex_joints),
            contacts=tuple(ridx[j] for j in self.held) + tuple(ridx[p.joint] for p in pins),
            limited=tuple(self.limited),
            oriented=tuple(ridx[p.joint] for p in pins if p.orientation),
        )
        self.camera = plan.camera
        depth = float(np.mean(np.abs(plan.target.depths))) or 1.0
        px_per_height = self.camera.fx * sk.height() / depth
        # Held vertices weigh like a 3D position (as the re-timing brushes' goals do).
        w_depth = settings.w_sketch * (px_per_height / ik.PIXEL_UNIT) ** 2
        self.scales = [settings.w_pose, settings.w_sketch, w_depth, settings.w_constraint,
                       settings.w_root, sk.height()]
        self.input_positions = input_positions
        self.input_rotations = input_rotations
        input_rot = local_rotations(sk, edited.values)
        self.input_rotvecs = {j: rotvec_from_matrix(input_rot[:, j])
                              for j in self.moving if profile.dof(j).limits_deg}

    root_axes: tuple[int, ...] = ()

    def parameters(self, values: np.ndarray) -> np.ndarray:
        """Per-frame parameter rows for the pass's frames, from the edited motion."""
        from .problem import EditProblem, hold_weights

        sk, lay = self.skeleton, self.layout
        pl = ik.ParamLayout(lay)
        frames = self.frames
        n = len(frames)
        pos, rot = forward_kinematics(sk, values[frames])
        lrot = local_rotations(sk, values[frames])
        ltr = local_translations(sk, values[frames])
        out = np.zeros((n, pl.size))
        out[:, pl.slice("scales")] = self.scales
        self.frame_axes = []
        for j, axes in zip(self.moving, self.axes):
            if len(axes) == 1:
                self.frame_axes.append(displacement_axes(self.profile.dof(j), lrot[:, j],
                                                         bone_direction(sk, j)))
            else:
                self.frame_axes.append(np.broadcast_to(axes, (n,) + axes.shape))
        if self.frame_axes:
            out[:, pl.slice("axes")] = np.concatenate(
                [a.reshape(n, -1) for a in self.frame_axes], axis=1)
        out[:, pl.slice("rigidity")] = self.rigidity
        out[:, pl.slice("anchor_R")] = (rot[:, self.anchor].reshape(-1, 9)
                                        if self.anchor is not None else np.eye(3).reshape(9))
        out[:, pl.slice("anchor_p")] = pos[:, self.anchor] if self.anchor is not None else 0.0
        out[:, pl.slice("local_R")] = lrot[:, self.region].reshape(n, -1)
        out[:, pl.slice("local_t")] = ltr[:, self.region].reshape(n, -1)
        out[:, pl.slice("frozen_R")] = np.eye(3).reshape(9)
        out[:, pl.slice("outer_parent_R")] = np.eye(3).reshape(9)
        cam = self.camera
        out[:, pl.slice("cam_R")] = cam.world_from_camera[:3, :3].reshape(9)
        out[:, pl.slice("cam_p")] = cam.position
        out[:, pl.slice("intrinsics")] = [cam.fx, cam.fy, cam.cx, cam.cy, float(cam.orthographic)]
        if self.vertex_joints:  # the edit's target joints stay where the edit put them
            px, depth = cam.project(pos[:, self.vertex_joints].reshape(-1, 3))
            out[:, pl.slice("vertex_px")] = px.reshape(n, -1)
            out[:, pl.slice("vertex_depth")] = depth.reshape(n, -1)
            out[:, pl.slice("vertex_weight")] = 1.0
        nh = len(self.held)
        targets = np.zeros((n, nh + len(self.pins), 3))
        active = np.zeros((n, nh + len(self.pins)))
        for i, joint in enumerate(self.held):
            targets[:, i] = self.input_positions[frames, joint]
            active[:, i] = hold_weights(frames, [c for c in self.contacts if c.joint == joint],
                                        self.fps)
        strength = np.sqrt([p.weight for p in self.pins]) * self.activity
        for k, pin in enumerate(self.pins):
            targets[:, nh + k] = pin.targets(frames, self.input_positions)
        active[:, nh:] = strength
        out[:, pl.slice("contact_target")] = targets.reshape(n, -1)
        out[:, pl.slice("contact_active")] = active
        oriented = [k for k, p in enumerate(self.pins) if p.orientation]
        if oriented:
            out[:, pl.slice("orient_target")] = np.stack(
                [self.input_rotations[frames, self.pins[k].joint].reshape(n, 9)
                 for k in oriented], axis=1).reshape(n, -1)
            out[:, pl.slice("orient_active")] = strength[:, oriented]
        EditProblem._limit_params(self, out, pl, lrot)
        return out

    def within_limits(self, joint: int, frames: np.ndarray, rotations: np.ndarray
                      ) -> np.ndarray:
        from .problem import EditProblem

        return EditProblem.within_limits(self, joint, frames, rotations)

    def displacement_vectors(self, z: np.ndarray) -> np.ndarray:
        from .problem import EditProblem

        return EditProblem.displacement_vectors(self, z)


def pin_frames(pin: Pin, span: tuple[int, int], num_frames: int) -> np.ndarray:
    """The frames a pin's pass solves: its own frames, inside the edit's changed `span` for a
    pin at its input position (elsewhere the motion is the input's), anywhere in the clip for
    a pin at a point."""
    lo, hi = (span if pin.at is None else (0, num_frames - 1))
    return np.arange(max(pin.first, lo), min(pin.last, hi) + 1)


def fade_out(disp: np.ndarray, solved: np.ndarray, allowed: tuple[int, int], margin: int
             ) -> tuple[np.ndarray, np.ndarray]:
    """Displacements on the solved frames extended over `margin` frames beyond each run of
    them (within `allowed`), eased (cos^2) to zero, so the limb does not step where a pin
    starts or ends. Returns (frames, displacements)."""
    solved_set = set(int(f) for f in solved)
    row = {int(f): i for i, f in enumerate(solved)}
    out_frames, out_disp = list(solved), list(disp)
    extra: dict[int, np.ndarray] = {}
    for f in solved:
        for step in (-1, 1):
            if int(f) + step in solved_set:
                continue  # not a run's edge
            for d in range(1, margin + 1):
                t = int(f) + step * d
                if t in solved_set or not allowed[0] <= t <= allowed[1]:
                    break
                ease = np.cos(0.5 * np.pi * d / (margin + 1)) ** 2
                extra[t] = extra.get(t, 0.0) + ease * disp[row[int(f)]]
    for t in sorted(extra):
        out_frames.append(t)
        out_disp.append(extra[t])
    order = np.argsort(out_frames)
    return np.asarray(out_frames)[order], np.asarray(out_disp)[order]


def hold_pins(edited: Motion, pins: list[Pin], span: tuple[int, int],
              input_fk: tuple[np.ndarray, np.ndarray], plan: EditPlan, profile: Profile,
              contacts: list[Contact], settings: Settings
              ) -> tuple[int, bool, str, list[int]]:
    """Hold the pins on `edited` in place, one pass per skeleton tree (pins on the same tree
    are solved together, so one never undoes another); returns (IPOPT iterations, success,
    status, the joints the passes turned)."""
    from .problem import apply_displacement

    sk = edited.skeleton
    margin = max(1, int(round(PIN_EASE_S * edited.fps)))
    iterations, success, status = 0, True, "nothing to solve"
    turned: set[int] = set()
    trees: dict[int, list[Pin]] = {}
    for pin in pins:
        trees.setdefault(([pin.joint] + sk.ancestors(pin.joint))[-1], []).append(pin)
    for group in trees.values():
        tops = [(_limb(sk, p.joint, p.orientation) or [p.joint])[-1] for p in group]
        top = sk.common_ancestor(*tops)
        own = [pin_frames(p, span, edited.num_frames) for p in group]
        # sorted set, not np.unique: numpy 2.x's loads numpy.ma (10-30 ms; see quantiles.py)
        frames = np.array(sorted(set(np.concatenate(own).tolist())), dtype=int)
        if not len(frames):
            continue
        activity = np.stack([np.isin(frames, f).astype(float) for f in own], axis=1)
        problem = PinProblem(group, edited, input_fk[0], input_fk[1], plan, profile,
                             contacts, settings, frames, activity, top)
        if not problem.layout.num_vars:
            continue
        result = ik.solve_frames(problem.layout, problem.parameters(edited.values))
        iterations += result.iterations
        success &= result.success
        status = result.status
        allowed = span if all(p.at is None for p in group) else (0, edited.num_frames - 1)
        ext_frames, ext_disp = fade_out(problem.displacement_vectors(result.z), frames,
                                        allowed, margin)
        apply_displacement(edited, problem, ext_disp, ext_frames)
        turned.update(problem.moving)
    return iterations, success, status, sorted(turned)


def pin_report(pins: list[Pin], after: Motion, input_fk: tuple[np.ndarray, np.ndarray],
               camera=None, t_c: int | None = None) -> list[PinFigure]:
    """Each pin's largest slip (file units and share of height) and, for a rotation pin, its
    largest turn, over its frames; `met` when within PIN_TOLERANCE_OF_HEIGHT (and
    PIN_ORIENT_TOLERANCE_DEG). With a camera, `px`: where the pin holds its joint, projected,
    at t_c (or the pin's nearest frame to it), for pictures."""
    sk = after.skeleton
    height = sk.height()
    out = []
    for pin in pins:
        frames = np.arange(pin.first, pin.last + 1)
        pos, rot = forward_kinematics(sk, after.values[frames])
        slip = np.linalg.norm(pos[:, pin.joint] - pin.targets(frames, input_fk[0]), axis=1)
        error = PinError(float(slip.max(initial=0.0)), float(slip.max(initial=0.0) / height),
                         int(frames[np.argmax(slip)]) if len(slip) else pin.first)
        met = error.of_height <= PIN_TOLERANCE_OF_HEIGHT
        turned = None
        if pin.orientation:
            turn = quat_compose(quat_conjugate(quat_from_matrix(input_fk[1][frames, pin.joint])),
                                quat_from_matrix(rot[:, pin.joint]))
            turned = float(np.degrees(rotation_angle(turn)).max(initial=0.0))
            met &= turned <= PIN_ORIENT_TOLERANCE_DEG
        px = None
        if camera is not None:
            mark = int(np.clip(t_c if t_c is not None else pin.first, pin.first, pin.last))
            at, _ = camera.project(pin.targets(np.array([mark]), input_fk[0]).reshape(1, 3))
            px = [float(v) for v in at[0]]
        out.append(PinFigure(joint=sk.names[pin.joint], frames=[pin.first, pin.last],
                             at=pin.at.tolist() if pin.at is not None else None,
                             orientation=pin.orientation, weight=pin.weight, error=error,
                             orientation_error_deg=turned, met=bool(met), px=px))
    return out
