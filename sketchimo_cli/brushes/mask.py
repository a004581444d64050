"""Which part of a target a brush stroke covers, and shared argument checks for the brushes
(a path's speed is motion.speed.joint_speed)."""

from __future__ import annotations

import numpy as np


def check_points(points: np.ndarray, name: str = "points", dims: int = 3) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != dims:
        raise ValueError(f"{name} must be an (n x {dims}) array, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return pts


def check_mask(mask: np.ndarray, n: int, name: str = "brushed") -> np.ndarray:
    m = np.asarray(mask)
    if m.shape != (n,):
        raise ValueError(f"{name} must be a boolean array of length {n}, got shape {m.shape}")
    return m.astype(bool)


def check_positive(value: float, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _point_segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (n x k) from each of n points to each of k segments a[j]-b[j]; a segment of
    zero length is its end point."""
    ab = b - a                                                     # k x d
    ap = points[:, None, :] - a[None, :, :]                        # n x k x d
    len2 = np.einsum("kd,kd->k", ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.einsum("nkd,kd->nk", ap, ab) / len2
    t = np.where(len2 > 0.0, np.clip(t, 0.0, 1.0), 0.0)
    closest = a[None, :, :] + t[:, :, None] * ab[None, :, :]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def brushed_mask(path_px: np.ndarray, stroke_px: np.ndarray, radius_px: float) -> np.ndarray:
    """Which path vertices the brush stroke covers.

    A vertex (its projected 2D point, in pixels) is brushed when its distance to the stroke
    polyline -- the nearest point on any stroke *segment*, not just the nearest stroke
    vertex, so sparse stroke samples still sweep a continuous band -- is <= radius_px.
    A one-point stroke is a dab: a disc of radius radius_px. The mask is returned exactly as
    computed; separate runs are all kept (a user may brush two stretches in one stroke).

    Raises ValueError for a radius <= 0 or an empty stroke.
    """
    path = check_points(path_px, "path_px", dims=2)
    stroke = check_points(stroke_px, "stroke_px", dims=2)
    radius = check_positive(radius_px, "radius_px")
    if len(stroke) == 0:
        raise ValueError("stroke_px must have at least one point")
    if len(path) == 0:
        return np.zeros(0, dtype=bool)
    if len(stroke) == 1:
        a = b = stroke
    else:
        a, b = stroke[:-1], stroke[1:]
    dist = _point_segment_distances(path, a, b).min(axis=1)
    return dist <= radius
