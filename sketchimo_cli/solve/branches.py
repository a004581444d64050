"""Unselected parts keep their world pose (issue 10): a limb that hangs from the middle of an
edited chain (the arms from a spine that bends, the other arm and the head from a chest on a
hand-to-hand line) is outside the selection, so it keeps its world orientation and is only
carried along where its root is attached. The solve does not see these limbs (they hold no
contact, pin or target joint); this turns each one's root back afterwards.

`settings.unselected: follow` leaves them to follow their parent as in plain FK (the paper's
behaviour)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..motion.kinematics import forward_kinematics, local_rotations
from ..motion.profiles import widened_limits
from ..motion.rotations import matrix_from_rotvec, rotvec_from_matrix

if TYPE_CHECKING:
    from ..motion.motion import Motion
    from .problem import EditProblem

UNSELECTED = ("keep_world", "follow")


def branch_roots(problem: EditProblem) -> list[int]:
    """The roots of the limbs hanging from the edited chain's inside: children of a joint
    the selection turns, not on the chain, not part of the solve (no contact, pin or target
    joint below them), with three rotation channels and a joint of their own below (a limb,
    not a leaf helper such as a twist bone). What hangs from the selection's end joints
    follows them and is not a branch."""
    sk = problem.skeleton
    turned = set(problem.plan.moving)
    region = set(problem.region)
    roots = []
    for j in range(len(sk)):
        parent = int(sk.parents[j])
        if parent < 0 or parent not in turned or j in region or j in turned:
            continue
        if len(sk.joints[j].rotation_order) != 3 or not sk.children[j]:
            continue
        roots.append(j)
    return roots


def keep_branches(edited: Motion, problem: EditProblem,
                  rotations_before: np.ndarray) -> list[int]:
    """Turn each branch root (branch_roots) so that its world rotation is the input's on
    every frame where its parent's changed (within its limits, widened to the input's); the
    joints written. `rotations_before` are the input's world rotations (F x J x 3 x 3)."""
    roots = branch_roots(problem)
    if not roots:
        return []
    first, last = problem.first, problem.last
    frames = np.arange(first, last + 1)
    rot_after = forward_kinematics(edited.skeleton, edited.values[frames])[1]
    written = []
    for j in roots:
        parent = int(edited.skeleton.parents[j])
        before_p = rotations_before[frames, parent]
        after_p = rot_after[:, parent]
        changed = np.abs(after_p - before_p).max(axis=(1, 2)) > 1e-12
        if not changed.any():
            continue
        at = frames[changed]
        # world_j = world_parent @ local_j: keep world_j at the input's.
        local = np.transpose(after_p[changed], (0, 2, 1)) @ rotations_before[at, j]
        current = local_rotations(edited.skeleton, edited.values[at], [j])[:, 0]
        dof = problem.profile.dof(j)
        if dof.limits_deg:  # never past the limits further than the input already was
            lo, hi = widened_limits(dof, rotvec_from_matrix(current))
            local = matrix_from_rotvec(np.clip(rotvec_from_matrix(local), lo, hi))
        if np.abs(local - current).max() <= 1e-12:
            continue
        edited.set_rotations(j, at, local)
        written.append(j)
    return written


HOLD_SLIP = 1e-3      # of skeleton height: a held contact slipping more is turned back ...
HOLD_SWEEPS = 8       # ... by at most this many sweeps up its limb (cyclic coordinate descent)


def hold_planted(edited: Motion, problem: EditProblem, positions_before: np.ndarray
                 ) -> list[int]:
    """Turn the limb of each held contact back towards the foot's input world position on
    the frames of the range where it slips more than HOLD_SLIP of the height (limits kept,
    widened to the input's); the joints written. A body line is solved at t_c only and eased
    over the range, which lets a planted foot wander in between; a contact below a line's
    drawn end joint (problem.end_contacts: the toe under the end foot) is held here alone,
    by the end joint's own turn where the stroke placed it (as near as the bones reach)."""
    sk = problem.skeleton
    limbs = set(problem.moving) - set(problem.plan.moving)
    contacts = list(problem.contacts) + list(getattr(problem, "end_contacts", []))
    held = {c.joint for c in contacts}
    ends = set(problem.plan.target.joints)
    limit = HOLD_SLIP * sk.height()
    written: set[int] = set()
    for c in contacts:
        lo, hi = max(c.first, problem.first + 1), min(c.last, problem.last - 1)
        if lo > hi:
            continue
        # the foot's own limb, not the joints above another held contact on it
        above = {a for h in held - {c.joint} for a in sk.ancestors(h)}
        if c in problem.contacts:
            chain = [j for j in sk.ancestors(c.joint) if j in limbs and j not in above]
        else:
            chain = []
            for j in sk.ancestors(c.joint):
                if j not in above and len(sk.joints[j].rotation_order) == 3:
                    chain.append(j)
                if j in ends:
                    break
        frames = np.arange(lo, hi + 1)
        for _ in range(HOLD_SWEEPS):
            pos = forward_kinematics(sk, edited.values[frames])[0][:, c.joint]
            slip = np.linalg.norm(pos - positions_before[frames, c.joint], axis=1) > limit
            if not chain or not slip.any():
                break
            at = frames[slip]
            for j in chain:
                _turn_towards(edited, problem, j, c.joint, at, positions_before[at, c.joint])
                written.add(j)
    return sorted(written)


def _turn_towards(edited: Motion, problem: EditProblem, joint: int, effector: int,
                  frames: np.ndarray, target: np.ndarray) -> None:
    """One descent step: turn `joint` so its effector points at `target` (within the
    joint's limits, widened to wherever the input already was)."""
    sk = edited.skeleton
    pos, rot = forward_kinematics(sk, edited.values[frames])
    a = pos[:, effector] - pos[:, joint]
    b = target - pos[:, joint]
    axis = np.cross(a, b)
    norm = np.linalg.norm(axis, axis=1)
    angle = np.arctan2(norm, np.einsum("ij,ij->i", a, b))
    vec = np.where(norm[:, None] > 1e-12, axis / np.maximum(norm, 1e-12)[:, None], 0.0)
    parent = int(sk.parents[joint])
    parent_rot = rot[:, parent] if parent >= 0 else np.eye(3)
    local = np.swapaxes(parent_rot, -1, -2) @ matrix_from_rotvec(vec * angle[:, None]) \
        @ rot[:, joint]
    dof = problem.profile.dof(joint)
    if dof.limits_deg:
        base = local_rotations(sk, problem.motion.values[frames], [joint])[:, 0]
        lo, hi = widened_limits(dof, rotvec_from_matrix(base))
        local = matrix_from_rotvec(np.clip(rotvec_from_matrix(local), lo, hi))
    edited.set_rotations(joint, frames, local)
