"""Deriving joint axes from data (used to write the built-ins, and by the tests to check
them): bone directions, swing-twist splits, hinge-axis fits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..rotations import (
    matrix_from_rotvec,
    quat_conjugate,
    quat_from_matrix,
    quat_multiply,
    rotvec_from_matrix,
    rotvec_from_quat,
)
from .model import JointDoF


def bone_direction(skeleton, joint: int) -> np.ndarray | None:
    """Unit direction of the joint's bone in its local frame: its first child's OFFSET (or its
    End Site's), or None when that is zero-length or the joint is a leaf without End Site."""
    kids = skeleton.children[joint]
    if kids:
        off = np.asarray(skeleton.offsets[kids[0]], dtype=float)
    elif skeleton.joints[joint].end_sites:
        off = np.asarray(skeleton.joints[joint].end_sites[0][0], dtype=float)
    else:
        return None
    n = float(np.linalg.norm(off))
    return off / n if n > 1e-9 else None


def swing_twist(rotations: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split local rotations (N x 3 x 3) as R = swing @ twist, twist about `axis`.

    Returns the swing rotation vectors (N x 3, degrees, perpendicular to `axis`) and the twist
    angles (N, degrees, about `axis`).
    """
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    q = quat_from_matrix(np.asarray(rotations).reshape(-1, 3, 3))  # x y z w
    along = q[:, :3] @ axis
    tw = np.concatenate([along[:, None] * axis, q[:, 3:4]], axis=1)
    norm = np.linalg.norm(tw, axis=1, keepdims=True)
    tw = np.where(norm > 1e-12, tw / np.maximum(norm, 1e-12), np.array([0, 0, 0, 1.0]))
    swing = quat_multiply(q, quat_conjugate(tw))
    return np.degrees(rotvec_from_quat(swing)), np.degrees(rotvec_from_quat(tw)) @ axis


def displacement_axes(dof: JointDoF, rotations: np.ndarray,
                      bone: np.ndarray | None) -> np.ndarray:
    """The DoF axes for a displacement applied on the right, R_new = R @ exp(v) (paper Eq. 5).

    Returns N x k x 3 for N rotations. Profile axes are fixed in the joint's local (parent-side)
    frame: captured knees and elbows fit R = exp(angle * axis) @ twist far better than
    twist @ exp(angle * axis) (Mixamo knee: swing share 0.9995 against 0.98). When the original
    has twist T about the bone, bending about `axis` is R @ exp(t * T^-1 axis); this returns
    T^-1 axis for hinges. Two-DoF axes span the plane normal to the bone, which T maps onto
    itself, and ball / fixed joints have nothing to turn, so those are returned as they are.
    """
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    axes = np.broadcast_to(dof.axes, (rotations.shape[0],) + dof.axes.shape).copy()
    if dof.kind != "hinge" or bone is None:
        return axes
    _, twist = swing_twist(rotations, bone)
    untwist = matrix_from_rotvec(-np.radians(twist)[:, None] * bone / np.linalg.norm(bone))
    return np.einsum("nab,nb->na", untwist, axes[:, 0])[:, None, :]


@dataclass(frozen=True, eq=False)
class AxisFit:
    """The principal rotation axis of some observed local rotations.

    `swing_share` is the fraction of the bending (swing, twist about the bone removed) the axis
    explains, as squared rotation angle; `total_share` the fraction of the whole rotation
    (twist included); `angles` the observed rotation about the axis per sample (degrees).
    """

    axis: np.ndarray
    swing_share: float
    total_share: float
    angles: np.ndarray


def axis_share(rotvecs: np.ndarray, axis: np.ndarray) -> float:
    """Fraction of sum |rotvec|^2 that lies along `axis` (1 when there is no rotation)."""
    rotvecs = np.asarray(rotvecs, dtype=float).reshape(-1, 3)
    total = float(np.sum(rotvecs**2))
    if total <= 1e-12:
        return 1.0
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return float(np.sum((rotvecs @ axis) ** 2) / total)


def fit_hinge_axis(rotations: np.ndarray, bone: np.ndarray | None) -> AxisFit:
    """Principal axis (SVD of rotation vectors) of local rotations N x 3 x 3.

    With a `bone` direction the twist about the bone is removed first: a hinge cannot represent
    it (the solver keeps it from the original motion), and in some families (Mixamo forearms) it
    is larger than the bending itself, which would otherwise pull the axis towards the bone. The
    sign is chosen so the mean rotation about the axis is positive (flexion positive).
    """
    rotations = np.asarray(rotations).reshape(-1, 3, 3)
    full = np.degrees(rotvec_from_matrix(rotations))
    swing = swing_twist(rotations, bone)[0] if bone is not None else full
    _, s, vt = np.linalg.svd(swing, full_matrices=False)
    axis = vt[0]
    if float(np.mean(swing @ axis)) < 0:
        axis = -axis
    return AxisFit(axis=axis, swing_share=axis_share(swing, axis),
                   total_share=axis_share(full, axis), angles=swing @ axis)
