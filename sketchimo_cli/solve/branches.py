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
