"""Checks of a loaded spec against the clip it edits: joint names, frames, ranges, local
frame joints, pins and twists (hard problems raise SpecError, soft ones are warnings)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SpecError
from ..motion.contacts import resolve_effectors
from ..motion.profiles import missing_profile
from ..motion.skeleton import Skeleton
from .model import EditSpec, PinSpec, Spec
from .schema_errors import quoted, suggest


def check_spec_against_motion(spec: Spec, skeleton: Skeleton, num_frames: int) -> list[str]:
    """Check a loaded spec against the clip it edits.

    Raises SpecError (with YAML path and line) for the first hard problem in file order: an
    unknown joint name (with a did-you-mean), a frame or range outside the clip, t_c outside
    its range, a chain whose end joints are equal or unconnected, a joint path asked of the
    chain's top-most joint, a local frame joint that is not a proper ancestor of every joint
    whose path the edit can draw. Returns warnings ("edits[1].stroke: ...") for soft ones.
    """
    problems, warnings = spec_motion_problems(spec, skeleton, num_frames)
    if problems:
        raise problems[0]
    return warnings


def spec_motion_problems(spec: Spec, skeleton: Skeleton, num_frames: int
                         ) -> tuple[list[SpecError], list[str]]:
    """Every edit's, pin's and setting's first problem against the clip, in file order, and
    the warnings (check_spec_against_motion raises the first problem)."""
    problems: list[SpecError] = []
    warnings: list[str] = []
    for edit in spec.edits:
        try:
            warnings += _check_edit(spec, edit, skeleton, num_frames)
        except SpecError as exc:
            problems.append(exc)
    for pin in spec.pins:
        try:
            _check_pin(spec, pin, skeleton, num_frames)
        except SpecError as exc:
            problems.append(exc)
    try:
        for k, name in enumerate(spec.settings.contact_joints or []):
            try:  # contacts also accept a name without its "namespace:" prefix
                resolve_effectors(skeleton, [name])
            except KeyError:
                _need_joint(spec, skeleton, name, f"settings.contact_joints[{k}]")
    except SpecError as exc:
        problems.append(exc)
    profile = spec.profile
    problem = missing_profile(profile) if profile else None
    if problem:  # else found only when the edit runs, and named without the spec's line
        problems.append(SpecError(spec.source, f"settings.profile: '{profile}': {problem}",
                                  spec.line_of("settings.profile")))
    problems.sort(key=lambda e: e.line if e.line is not None else math.inf)
    return problems, warnings


# --------------------------------------------------------------------------- YAML

def _spec_fail(spec: Spec, path: str, message: str) -> None:
    raise SpecError(spec.source, f"{path}: {message}", spec.line_of(path))


def _need_joint(spec: Spec, skeleton: Skeleton, name: str, path: str) -> int:
    if name in skeleton.index:
        return skeleton.index[name]
    guess = suggest(name, skeleton.names)
    _spec_fail(spec, path, f"no joint '{name}' in the skeleton"
               + (f" (did you mean '{guess}'?)" if guess else ""))
    raise AssertionError  # unreachable


def _root_of(skeleton: Skeleton, joint: int) -> int:
    up = skeleton.ancestors(joint)
    return up[-1] if up else joint


def _check_edit(spec: Spec, edit: EditSpec, skeleton: Skeleton, num_frames: int) -> list[str]:
    p = edit.path or f"edits[{edit.index}]"
    if edit.twist is not None:  # before the selection, which a twist may leave implicit
        _check_twist(spec, edit, skeleton)
    sel = edit.select
    names = skeleton.names
    joints = []
    for k, name in enumerate(sel.joints):
        jpath = f"{p}.select[{k}]" if sel.kind in ("chain", "single") \
            else f"{p}.select.{sel.kind}[{k}]"
        joints.append(_need_joint(spec, skeleton, name, jpath))
    local = _need_joint(spec, skeleton, edit.space.local, f"{p}.space.local") \
        if edit.space.local else None
    if edit.target.joint is not None:
        _need_joint(spec, skeleton, edit.target.joint, f"{p}.target.joint_path")

    last = num_frames - 1
    clip = f"frames 0..{last}" if num_frames > 0 else "the clip has no frames"
    if not 0 <= edit.frame <= last:
        _spec_fail(spec, f"{p}.frame", f"frame {edit.frame} is outside the clip ({clip})")
    if edit.frame_range is not None:
        first, end = edit.frame_range
        if first > end:
            _spec_fail(spec, f"{p}.range", f"first frame {first} is after last frame {end}")
        if first < 0 or end > last:
            _spec_fail(spec, f"{p}.range", f"[{first}, {end}] reaches outside the clip "
                       f"({clip})")
        if not first <= edit.frame <= end:
            _spec_fail(spec, f"{p}.range", f"[{first}, {end}] does not contain the edit's "
                       f"frame {edit.frame}")

    drawn = list(joints)  # single, average, relational: every selected joint
    if sel.kind == "chain":
        a, b = joints
        if a == b:
            _spec_fail(spec, f"{p}.select", "the two end joints must be different")
        top = skeleton.common_ancestor(a, b)
        if top is None or _root_of(skeleton, a) != _root_of(skeleton, b):
            _spec_fail(spec, f"{p}.select", f"'{names[a]}' and '{names[b]}' are not connected "
                       "(they are in different skeleton trees)")
        drawn = [j for j in joints if j != top]
        if edit.target.kind == "joint_path" and skeleton.index[edit.target.joint] == top:
            _spec_fail(spec, f"{p}.target.joint_path", f"'{names[top]}' is the chain's "
                       "top-most joint (it is held in place); a joint path is offered only "
                       f"for {quoted(names[j] for j in drawn)}")
    if edit.target.kind == "joint_path":
        drawn = [skeleton.index[edit.target.joint]]
    if local is not None:
        for j in drawn:
            ancestors = skeleton.ancestors(j)
            if local not in ancestors:
                if ancestors:
                    near = quoted(names[a] for a in ancestors[:5])
                    more = ", ..." if len(ancestors) > 5 else ""
                    hint = f" (its ancestors, nearest first: {near}{more})"
                else:
                    hint = f" ('{names[j]}' is a root joint: use the global space)"
                _spec_fail(spec, f"{p}.space.local",
                           f"'{names[local]}' is not an ancestor of '{names[j]}'{hint}")

    for pin in edit.pins:
        _check_pin(spec, pin, skeleton, num_frames)
    warnings = []
    camera = spec.cameras.get(edit.camera)
    if camera is not None and len(edit.stroke) and \
            _misses_image(edit.stroke, camera.width, camera.height):
        warnings.append(f"{p}.stroke: entirely outside the image of camera '{edit.camera}' "
                        f"([0, {camera.width}] x [0, {camera.height}] px)")
    return warnings


def _check_pin(spec: Spec, pin: PinSpec, skeleton: Skeleton, num_frames: int) -> None:
    _need_joint(spec, skeleton, pin.joint, f"{pin.path}.joint")
    if pin.frames is not None and (pin.frames[0] < 0 or pin.frames[1] > num_frames - 1):
        _spec_fail(spec, f"{pin.path}.frames", f"[{pin.frames[0]}, {pin.frames[1]}] reaches "
                   f"outside the clip (frames 0..{num_frames - 1})")


def _check_twist(spec: Spec, edit: EditSpec, skeleton: Skeleton) -> None:
    from ..motion.profiles import bone_direction

    path = f"{edit.path}.twist.joint"
    j = _need_joint(spec, skeleton, edit.twist.joint, path)
    if len(skeleton.joints[j].rotation_order) != 3:
        _spec_fail(spec, path, f"'{edit.twist.joint}' has {len(skeleton.joints[j].rotation_order)}"
                   " rotation channels; a twist needs three")
    if bone_direction(skeleton, j) is None:
        _spec_fail(spec, path, f"'{edit.twist.joint}' has no bone (no child offset or End "
                   "Site) to turn about")


def _misses_image(stroke: np.ndarray, width: float, height: float) -> bool:
    """True when no point or segment of the polyline touches [0, width] x [0, height]."""
    pts = np.asarray(stroke, dtype=float).reshape(-1, 2)
    inside = (pts[:, 0] >= 0) & (pts[:, 0] <= width) & (pts[:, 1] >= 0) & (pts[:, 1] <= height)
    if inside.any() or len(pts) < 2:
        return not inside.any()
    start, delta = pts[:-1], np.diff(pts, axis=0)
    t_in, t_out = np.zeros(len(start)), np.ones(len(start))
    hit = np.ones(len(start), dtype=bool)
    for axis, hi in ((0, width), (1, height)):  # Liang-Barsky clipping of each segment
        for pk, qk in ((-delta[:, axis], start[:, axis]), (delta[:, axis], hi - start[:, axis])):
            hit &= ~((pk == 0) & (qk < 0))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = qk / pk
            t_in = np.where(pk < 0, np.maximum(t_in, r), t_in)
            t_out = np.where(pk > 0, np.minimum(t_out, r), t_out)
    return not np.any(hit & (t_in <= t_out))
