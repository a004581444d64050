"""Vectorised forward kinematics over all frames, in the file's own axes and units.

Per joint: translation first (OFFSET, with position channels replacing its components), then
the rotation channels composed in the order listed (Zrotation Xrotation Yrotation = Rz Rx Ry).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .skeleton import Skeleton


def local_rotations(skeleton: Skeleton, values: np.ndarray) -> np.ndarray:
    """Each joint's local rotation matrix per frame: F x J x 3 x 3.

    The k-th rotation channel of every joint is turned into matrices in one batched scipy call
    (a rotation vector along that channel's axis); the per-slot matrices are then multiplied in
    channel order, so any order, and any count from 0 to 3, is handled alike.
    """
    frames, count = values.shape[0], len(skeleton)
    orders = [j.rotation_order for j in skeleton.joints]
    out = np.broadcast_to(np.eye(3), (frames, count, 3, 3))
    for slot in range(max((len(o) for o in orders), default=0)):
        rotvec = np.zeros((frames, count, 3))
        for j, order in enumerate(orders):
            if slot < len(order):
                col = skeleton.rotation_columns(j)[slot]
                rotvec[:, j, "XYZ".index(order[slot])] = np.radians(values[:, col])
        mats = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix()
        out = out @ mats.reshape(frames, count, 3, 3)
    out = np.ascontiguousarray(out)
    return out if out.flags.writeable else out.copy()  # no rotation channel, no frames


def local_translations(skeleton: Skeleton, values: np.ndarray) -> np.ndarray:
    """Each joint's translation in its parent's frame per frame: F x J x 3."""
    out = np.broadcast_to(skeleton.offsets, (values.shape[0], len(skeleton), 3)).copy()
    for j in range(len(skeleton)):
        for axis, col in skeleton.position_columns(j).items():
            out[:, j, axis] = values[:, col]
    return out


def forward_kinematics(skeleton: Skeleton, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F x J x 3) and rotations (F x J x 3 x 3) of every joint.

    Joints of the same tree depth are composed together, one numpy operation per depth level.
    """
    values = np.atleast_2d(np.asarray(values, dtype=float))
    rotations = local_rotations(skeleton, values)
    positions = local_translations(skeleton, values)
    for level in skeleton.depth_levels()[1:]:
        parents = skeleton.parents[level]
        positions[:, level] = positions[:, parents] + np.einsum(
            "fjab,fjb->fja", rotations[:, parents], positions[:, level])
        rotations[:, level] = rotations[:, parents] @ rotations[:, level]
    return positions, rotations


def joint_positions(skeleton: Skeleton, values: np.ndarray) -> np.ndarray:
    """World positions only (F x J x 3)."""
    return forward_kinematics(skeleton, values)[0]
