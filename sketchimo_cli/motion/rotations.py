"""Batched rotation conversions in plain numpy (matrices, rotation vectors, quaternions x y z w,
Euler angles), so the edit path never imports scipy.spatial (which loads scipy.sparse, qhull
and k-d trees at start-up). The formulas follow scipy's Rotation (Shepperd's method for
matrix -> quaternion, the same small-angle series), so results agree to rounding.
"""

from __future__ import annotations

import numpy as np

AXES = "XYZ"


def axis_rotations(axis: int, radians: np.ndarray) -> np.ndarray:
    """Rotation matrices (... x 3 x 3) about one coordinate axis (0, 1, 2) by `radians`."""
    c, s = np.cos(radians), np.sin(radians)
    out = np.zeros(np.shape(radians) + (3, 3))
    j, k = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_matrices(order: str, radians: np.ndarray) -> np.ndarray:
    """R = R_a(t0) R_b(t1) ... for intrinsic Euler angles (len(order) x ..., radians): ... x 3
    x 3. Works on the nine entries as separate arrays (a structural zero stays a plain 0):
    each further axis mixes two columns."""
    cos, sin = np.cos(radians), np.sin(radians)
    first = AXES.index(order[0])
    m: list[list] = [[0.0] * 3 for _ in range(3)]          # m[row][col]
    j, k = (first + 1) % 3, (first + 2) % 3
    m[first][first] = 1.0
    m[j][j], m[k][k], m[j][k], m[k][j] = cos[0], cos[0], -sin[0], sin[0]
    for slot in range(1, len(order)):
        axis = AXES.index(order[slot])
        j, k = (axis + 1) % 3, (axis + 2) % 3
        c, s = cos[slot], sin[slot]
        for row in m:
            row[j], row[k] = _mix(row[j], c, row[k], s), _mix(row[k], c, row[j], -s)
    out = np.empty(cos.shape[1:] + (3, 3))
    for r in range(3):
        for col in range(3):
            out[..., r, col] = m[r][col]
    return out


def _mix(a, c, b, s):
    """a * c + b * s where a or b may be a structural 0 or 1 (plain floats)."""
    terms = [x * y if not isinstance(x, float) or x != 1.0 else y
             for x, y in ((a, c), (b, s)) if not isinstance(x, float) or x != 0.0]
    if not terms:
        return 0.0
    return terms[0] + terms[1] if len(terms) == 2 else terms[0]


def quat_from_matrix(matrices: np.ndarray) -> np.ndarray:
    """Unit quaternions (n x 4, x y z w) of rotation matrices (n x 3 x 3)."""
    m = np.asarray(matrices, dtype=float).reshape(-1, 3, 3)
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    trace = diag.sum(axis=1)
    choice = np.argmax(np.concatenate([diag, trace[:, None]], axis=1), axis=1)
    q = np.empty((len(m), 4))
    rows = np.flatnonzero(choice == 3)
    q[rows, 0] = m[rows, 2, 1] - m[rows, 1, 2]
    q[rows, 1] = m[rows, 0, 2] - m[rows, 2, 0]
    q[rows, 2] = m[rows, 1, 0] - m[rows, 0, 1]
    q[rows, 3] = 1 + trace[rows]
    for i in range(3):
        rows = np.flatnonzero(choice == i)
        j, k = (i + 1) % 3, (i + 2) % 3
        q[rows, i] = 1 - trace[rows] + 2 * m[rows, i, i]
        q[rows, j] = m[rows, j, i] + m[rows, i, j]
        q[rows, k] = m[rows, k, i] + m[rows, i, k]
        q[rows, 3] = m[rows, k, j] - m[rows, j, k]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def matrix_from_quat(quats: np.ndarray) -> np.ndarray:
    """Rotation matrices (n x 3 x 3) of quaternions (n x 4, x y z w; normalised here)."""
    q = np.asarray(quats, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    out = np.empty((len(q), 3, 3))
    out[:, 0, 0] = xx - yy - zz + ww
    out[:, 1, 0] = 2 * (xy + zw)
    out[:, 2, 0] = 2 * (xz - yw)
    out[:, 0, 1] = 2 * (xy - zw)
    out[:, 1, 1] = -xx + yy - zz + ww
    out[:, 2, 1] = 2 * (yz + xw)
    out[:, 0, 2] = 2 * (xz + yw)
    out[:, 1, 2] = 2 * (yz - xw)
    out[:, 2, 2] = -xx - yy + zz + ww
    return out


def quat_from_rotvec(rotvecs: np.ndarray) -> np.ndarray:
    """Quaternions (n x 4) of rotation vectors (n x 3, radians)."""
    v = np.asarray(rotvecs, dtype=float).reshape(-1, 3)
    angle = np.linalg.norm(v, axis=1)
    small = angle <= 1e-3
    a2 = angle * angle
    safe = np.where(small, 1.0, angle)
    scale = np.where(small, 0.5 - a2 / 48 + a2 * a2 / 3840, np.sin(0.5 * safe) / safe)
    return np.concatenate([scale[:, None] * v, np.cos(0.5 * angle)[:, None]], axis=1)


def rotvec_from_quat(quats: np.ndarray) -> np.ndarray:
    """Rotation vectors (n x 3, radians, angle in [0, pi]) of quaternions (n x 4)."""
    q = np.asarray(quats, dtype=float).reshape(-1, 4)
    q = np.where(q[:, 3:4] < 0, -q, q)
    vec_norm = np.linalg.norm(q[:, :3], axis=1)
    angle = 2 * np.arctan2(vec_norm, q[:, 3])
    small = angle <= 1e-3
    a2 = angle * angle
    safe = np.where(small, 1.0, angle)
    scale = np.where(small, 2 + a2 / 12 + 7 * a2 * a2 / 2880, safe / np.sin(0.5 * safe))
    return scale[:, None] * q[:, :3]


def matrix_from_rotvec(rotvecs: np.ndarray) -> np.ndarray:
    """Rotation matrices (n x 3 x 3) of rotation vectors (n x 3, radians)."""
    return matrix_from_quat(quat_from_rotvec(rotvecs))


def rotvec_from_matrix(matrices: np.ndarray) -> np.ndarray:
    """Rotation vectors (n x 3, radians) of rotation matrices (n x 3 x 3)."""
    return rotvec_from_quat(quat_from_matrix(matrices))


def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton products p q (n x 4, x y z w): the rotation q first, then p."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    pv, pw, qv, qw = p[..., :3], p[..., 3:], q[..., :3], q[..., 3:]
    vec = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate([vec, pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)], axis=-1)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse rotation of unit quaternions."""
    return np.asarray(q, dtype=float) * np.array([-1.0, -1.0, -1.0, 1.0])


def quat_compose(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Unit quaternions of q then p, normalised (as scipy's Rotation p * q)."""
    r = quat_multiply(p, q)
    return r / np.linalg.norm(r, axis=-1, keepdims=True)


def quat_slerp(p: np.ndarray, q: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Spherical interpolation from p (alpha 0) to q (alpha 1), n x 4 each: p exp(alpha
    log(p^-1 q)), as scipy's Slerp between two key rotations."""
    turn = rotvec_from_quat(quat_compose(quat_conjugate(p), q))
    return quat_compose(p, quat_from_rotvec(turn * np.asarray(alpha, dtype=float)[:, None]))


def rotation_angle(quats: np.ndarray) -> np.ndarray:
    """Rotation angles (radians, in [0, pi]) of quaternions (n x 4), as scipy's magnitude()."""
    q = np.asarray(quats, dtype=float).reshape(-1, 4)
    return 2 * np.arctan2(np.linalg.norm(q[:, :3], axis=1), np.abs(q[:, 3]))


def euler_from_matrix(matrices: np.ndarray, order: str, gimbal_cos: float = 1e-7) -> np.ndarray:
    """Intrinsic Euler angles (n x 3, radians) with R = R_a(t0) R_b(t1) R_c(t2) for an order
    like "ZXY" (Tait-Bryan) or "ZXZ" (proper). At gimbal lock the third angle is 0.

    The middle angle comes from atan2 (never asin/acos), so it stays exact near +-90 degrees.
    """
    m = np.asarray(matrices, dtype=float).reshape(-1, 3, 3)
    a, b = AXES.index(order[0]), AXES.index(order[1])
    proper = order[0] == order[2]
    c = 3 - a - b if proper else AXES.index(order[2])
    sign = 1.0 if (b - a) % 3 == 1 else -1.0    # parity of (a, b, c)
    out = np.empty((len(m), 3))
    if proper:
        sin_mid = np.hypot(m[:, a, b], m[:, a, c])
        out[:, 1] = np.arctan2(sin_mid, m[:, a, a])
        out[:, 0] = np.arctan2(m[:, b, a], -sign * m[:, c, a])
        out[:, 2] = np.arctan2(m[:, a, b], sign * m[:, a, c])
        locked = sin_mid < gimbal_cos
    else:
        cos_mid = np.hypot(m[:, a, a], m[:, a, b])
        out[:, 1] = np.arctan2(sign * m[:, a, c], cos_mid)
        out[:, 0] = np.arctan2(-sign * m[:, b, c], m[:, c, c])
        out[:, 2] = np.arctan2(-sign * m[:, a, b], m[:, a, a])
        locked = cos_mid < gimbal_cos
    if np.any(locked):  # R = R_a(t0) R_b(t1): R e_b = R_a(t0) e_b
        out[locked, 0] = np.arctan2(sign * m[locked, c, b], m[locked, b, b])
        out[locked, 2] = 0.0
    return out
