"""Joint limits of a profile: a rotation's excess over them, and the solver's bounds."""

from __future__ import annotations

import numpy as np

from ..rotations import rotvec_from_matrix
from .model import JointDoF, Profile


def rotation_vectors_deg(local_rotations: np.ndarray) -> np.ndarray:
    """F x J x 3 x 3 local rotation matrices -> F x J x 3 rotation vectors in degrees."""
    mats = np.asarray(local_rotations, dtype=float)
    flat = np.degrees(rotvec_from_matrix(mats.reshape(-1, 3, 3)))
    return flat.reshape(mats.shape[:-2] + (3,))


def limit_excess_deg(dof: JointDoF, rotvec_deg: np.ndarray) -> np.ndarray:
    """F x 3: how far (degrees) each axis of a rotation vector lies past the joint's limits
    (0 inside them and on axes without limits)."""
    phi = np.asarray(rotvec_deg, dtype=float)
    out = np.zeros(phi.shape)
    for axis, (lo, hi) in (dof.limits_deg or {}).items():
        out[..., axis] = np.maximum(phi[..., axis] - hi, lo - phi[..., axis]).clip(0)
    return out


def widened_limits(dof: JointDoF, base_rad: np.ndarray, unlimited: float = np.inf
                   ) -> tuple[np.ndarray, np.ndarray]:
    """F x 3 lower and upper bounds (radians) of a rotation vector: the joint's limits,
    widened to wherever `base_rad` (the edit's input) already is, so an edit never has to
    do better than its input; `unlimited` on axes without limits."""
    base = np.asarray(base_rad, dtype=float)
    lo = np.full(base.shape, -unlimited)
    hi = np.full(base.shape, unlimited)
    for axis, (low, high) in (dof.limits_deg or {}).items():
        lo[..., axis] = np.minimum(np.radians(low), base[..., axis])
        hi[..., axis] = np.maximum(np.radians(high), base[..., axis])
    return lo, hi


def limit_violation_deg(profile: Profile, skeleton, local_rotations: np.ndarray) -> np.ndarray:
    """F x J: how far (degrees) each joint's rotation vector lies outside its limit box.

    The distance is the Euclidean norm of the per-axis excess (0 inside the limits); joints
    without limits are always 0.
    """
    mats = np.asarray(local_rotations, dtype=float)
    if mats.ndim == 3:
        mats = mats[None]
    frames, count = mats.shape[0], mats.shape[1]
    out = np.zeros((frames, count))
    limited = [j for j in range(count) if profile.dof(j).limits_deg]
    if not limited:
        return out
    rv = rotation_vectors_deg(mats[:, limited])
    for k, j in enumerate(limited):
        out[:, j] = np.linalg.norm(limit_excess_deg(profile.dof(j), rv[:, k]), axis=1)
    return out
