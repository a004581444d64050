"""Vectorised forward kinematics over all frames, in the file's own axes and units.

Per joint: translation first (OFFSET, with position channels replacing its components), then
the rotation channels composed in the order listed (Zrotation Xrotation Yrotation = Rz Rx Ry).
"""

from __future__ import annotations

import numpy as np

from .rotations import euler_matrices
from .skeleton import Skeleton


def local_rotations(skeleton: Skeleton, values: np.ndarray,
                    joints: list[int] | None = None) -> np.ndarray:
    """Each joint's local rotation matrix per frame: F x J x 3 x 3 (F x len(joints) x 3 x 3
    for only some joints).

    Joints are grouped by rotation order and each group's Euler angles are turned into
    matrices in one batched operation, so any order, and any count from 0 to 3, is handled
    alike.
    """
    wanted = list(range(len(skeleton))) if joints is None else list(joints)
    where = {j: k for k, j in enumerate(wanted)}
    groups = [(order, [j for j in group if j in where])
              for order, group in _order_groups(skeleton).items()]
    groups = [(order, group) for order, group in groups if group]
    if len(groups) == 1 and groups[0][1] == wanted:  # one order for all: no copy
        order, group = groups[0]
        return euler_matrices(order, _radians(skeleton, values, group, frames_first=True))
    out = np.empty((values.shape[0], len(wanted), 3, 3))
    out[:] = np.eye(3)
    for order, group in groups:
        out[:, [where[j] for j in group]] = euler_matrices(
            order, _radians(skeleton, values, group, frames_first=True))
    return out


def _radians(skeleton: Skeleton, values: np.ndarray, group: list[int],
             frames_first: bool) -> np.ndarray:
    """The group's rotation channels in radians, axis slot first: len(order) x F x n
    (`frames_first`) or len(order) x n x F."""
    cols = np.array([skeleton.rotation_columns(j) for j in group], dtype=int)
    radians = np.radians(values[:, cols])          # F x n x len(order)
    return np.moveaxis(radians, -1, 0) if frames_first else radians.T


def _order_groups(skeleton: Skeleton) -> dict[str, list[int]]:
    """Joints with rotation channels, grouped by their rotation order."""
    groups: dict[str, list[int]] = {}
    for j, joint in enumerate(skeleton.joints):
        if joint.rotation_order:
            groups.setdefault(joint.rotation_order, []).append(j)
    return groups


def local_translations(skeleton: Skeleton, values: np.ndarray) -> np.ndarray:
    """Each joint's translation in its parent's frame per frame: F x J x 3."""
    out = np.broadcast_to(skeleton.offsets, (values.shape[0], len(skeleton), 3)).copy()
    for j in range(len(skeleton)):
        for axis, col in skeleton.position_columns(j).items():
            out[:, j, axis] = values[:, col]
    return out


def forward_kinematics(skeleton: Skeleton, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F x J x 3) and rotations (F x J x 3 x 3) of every joint.

    Composed joint by joint over all frames at once, in joint-major arrays (each joint's
    frames contiguous, so each step is one contiguous batched product); the same values
    as world_transforms of local_rotations and local_translations, bit for bit."""
    values = np.atleast_2d(np.asarray(values, dtype=float))
    count, frames = len(skeleton), values.shape[0]
    groups = list(_order_groups(skeleton).items())
    if len(groups) == 1 and len(groups[0][1]) == count:
        order, group = groups[0]
        rotations = euler_matrices(order, _radians(skeleton, values, group, False))
    else:
        rotations = np.empty((count, frames, 3, 3))
        rotations[:] = np.eye(3)
        for order, group in groups:
            rotations[group] = euler_matrices(order, _radians(skeleton, values, group, False))
    positions = np.empty((count, frames, 3))
    positions[:] = skeleton.offsets[:, None, :]
    for j in range(count):
        for axis, col in skeleton.position_columns(j).items():
            positions[j, :, axis] = values[:, col]
    for j, parent in enumerate(skeleton.parents):
        if parent >= 0:
            positions[j] = positions[parent] + np.einsum("fab,fb->fa", rotations[parent],
                                                         positions[j])
            np.matmul(rotations[parent], rotations[j], out=rotations[j])
    return (np.ascontiguousarray(positions.transpose(1, 0, 2)),
            np.ascontiguousarray(rotations.transpose(1, 0, 2, 3)))


def world_transforms(skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray,
                     in_place: bool = False, joints: list[int] | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations from local ones (F x J x 3 x 3, F x J x 3).

    Joints are composed in file order (parents come first), each one batched over frames;
    the inputs are overwritten only `in_place`. With `joints` (sorted, holding every
    ancestor of each), only those are composed: the other joints' rows are left as given.
    """
    if not in_place:
        rotations, translations = rotations.copy(), translations.copy()
    positions = translations
    for j in range(len(skeleton)) if joints is None else joints:
        parent = skeleton.parents[j]
        if parent >= 0:
            positions[:, j] = positions[:, parent] + np.einsum(
                "fab,fb->fa", rotations[:, parent], positions[:, j])
            rotations[:, j] = rotations[:, parent] @ rotations[:, j]
    return positions, rotations


def joint_positions(skeleton: Skeleton, values: np.ndarray) -> np.ndarray:
    """World positions only (F x J x 3)."""
    return forward_kinematics(skeleton, values)[0]
