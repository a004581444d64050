"""Re-timing brush math on joint paths (paper Sec. 7.2, Eq. 23-24).

A joint path is a polyline of per-frame positions (n x 3). Re-timing never changes the path's
shape: it changes *when* the joint is where, by moving each frame's arc-length parameter
p_i in [0, 1] along the original polyline and reading the new position off that polyline.
The brushed frames come from a stroke drawn over the projected path (`brushed_mask`).

Everything here is pure numpy / scipy on arrays; the solver turns the returned positions
into soft constraints for the IK optimisation.
"""

from __future__ import annotations

import numpy as np

MIN_REST_SCALE = 0.1
"""Speeding up a brushed stretch steals arc length from the unbrushed rest of the range (the
range's ends are fixed). The rest is never scaled below this fraction of its original length,
i.e. it never moves slower than 10% of its original speed; the brushed weight is capped so."""


def _check_points(points: np.ndarray, name: str = "points", dims: int = 3) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != dims:
        raise ValueError(f"{name} must be an (n x {dims}) array, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return pts


def _check_mask(mask: np.ndarray, n: int, name: str = "brushed") -> np.ndarray:
    m = np.asarray(mask)
    if m.shape != (n,):
        raise ValueError(f"{name} must be a boolean array of length {n}, got shape {m.shape}")
    return m.astype(bool)


def _check_positive(value: float, name: str) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


# --------------------------------------------------------------------------- brushing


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
    path = _check_points(path_px, "path_px", dims=2)
    stroke = _check_points(stroke_px, "stroke_px", dims=2)
    radius = _check_positive(radius_px, "radius_px")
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


def brushed_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The maximal runs of True in mask, as inclusive (first, last) index pairs, in order."""
    m = np.asarray(mask, dtype=bool).ravel()
    padded = np.concatenate(([False], m, [False])).astype(np.int8)
    edges = np.diff(padded)
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return [(int(s), int(e)) for s, e in zip(starts, ends)]


# --------------------------------------------------------------------------- arc length


def arc_length_parameters(points: np.ndarray) -> np.ndarray:
    """Normalised cumulative arc length of the polyline: p_0 = 0, p_{n-1} = 1.

    A path of zero length (a joint that never moves) has no arc-length parametrisation; it
    gets evenly spaced parameters, which is harmless since every parameter maps to the same
    point.
    """
    pts = _check_points(points)
    n = len(pts)
    if n == 0:
        return np.zeros(0)
    if n == 1:
        return np.zeros(1)
    cum = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))))
    total = cum[-1]
    if total <= 0.0:
        return np.linspace(0.0, 1.0, n)
    params = cum / total
    params[-1] = 1.0
    return params


def brushed_segments(brushed: np.ndarray) -> np.ndarray:
    """Segment mask (length n - 1): segment i, between vertices i and i + 1, is brushed when
    both its end vertices are brushed. An isolated brushed vertex thus brushes no segment
    (one frame has no duration to re-time); a run of k vertices brushes its k - 1 segments."""
    m = np.asarray(brushed, dtype=bool)
    return m[:-1] & m[1:]


def retime_parameters(points: np.ndarray, brushed: np.ndarray, weight: float) -> np.ndarray:
    """New arc-length parameters p (length n, p_0 = 0, p_{n-1} = 1) after a re-timing brush.

    What: brushed segments (`brushed_segments`: both vertices brushed) travel w times their
    original arc length per frame, i.e. the joint moves w times faster there (w > 1 speeds
    up, w < 1 slows down); the unbrushed rest of the range absorbs the difference, so the
    range's end frames keep their positions.

    How, and why not Eq. 23 verbatim: Eq. 23 minimises, over the parameter differences
    d_i = p_i - p_{i-1} (with p_0, p_{n-1} fixed), sum_i |sigma_i - d_i|^2 +
    sum_{brushed} |w sigma_i - d_i|^2. Taken literally the brushed segments aim at the mean
    (1 + w) sigma_i / 2 -- only 1.5x faster for w = 2 -- and the compensation is an equal
    *absolute* amount per unbrushed segment, which makes stationary frames (sigma ~ 0, a
    planted foot or a held pose) creep, or run backwards (d < 0, non-monotone time) once the
    brushed excess is large. We keep Eq. 23's form -- a weighted 1D Laplacian least squares
    on the differences with both ends fixed -- but weight it so it does what the brush means:

    * brushed segments: the target w sigma_i replaces the original term and carries a
      weight -> infinity (a hard target), so their speed ratio is exactly w;
    * unbrushed segments: relative error, sum |sigma_i - d_i|^2 / sigma_i.

    The tridiagonal normal equations of this weighted 1D Laplacian decouple (the n - 1
    differences are free except that they sum to p_{n-1} - p_0 = 1): the Lagrange condition
    a_i (d_i - t_i) = mu gives d_i = t_i + mu sigma_i for the unbrushed segments, i.e. the
    rest is scaled uniformly by c = (1 - w S) / (1 - S), S the brushed share of the original
    length. So the rest keeps its own relative speed profile (ease-ins stay ease-ins, held
    frames stay held), and p is monotone non-decreasing by construction.

    Cap: w S can exceed 1 (the brushed part would want more than the whole range). The
    effective weight is capped so that c >= MIN_REST_SCALE, i.e.
    w_eff = min(w, (1 - MIN_REST_SCALE (1 - S)) / S) (always >= 1, so a speed-up never turns
    into a slow-down). Slow-downs (w < 1) need no cap. With nothing brushed, or everything
    brushed (no rest to compensate with, S = 1), the original parameters are returned.

    Raises ValueError for weight <= 0 or mismatched shapes.
    """
    pts = _check_points(points)
    w = _check_positive(weight, "weight")
    mask = _check_mask(brushed, len(pts))
    base = arc_length_parameters(pts)
    n = len(pts)
    if n < 3:
        return base
    sigma = np.diff(base)
    seg = brushed_segments(mask)
    share = float(sigma[seg].sum())
    rest = 1.0 - share
    if share <= 0.0 or rest <= 1e-12 or w == 1.0:
        return base
    w_eff = min(w, (1.0 - MIN_REST_SCALE * rest) / share)
    scale = (1.0 - w_eff * share) / rest
    d = np.where(seg, w_eff * sigma, scale * sigma)
    params = np.concatenate(([0.0], np.cumsum(d)))
    params = np.clip(params, 0.0, 1.0)
    params[-1] = 1.0
    return np.maximum.accumulate(params)


def linearize_parameters(points: np.ndarray, brushed: np.ndarray) -> np.ndarray:
    """Arc-length parameters with the frames of each brushed run evenly spread in arc length.

    The "linearize" brush (Sec. 7.2): within each maximal run of brushed vertices the run's
    first and last parameters stay as they are and the interior vertices are spaced evenly
    between them (constant speed over the run); every other parameter is unchanged, so the
    rest of the range keeps its timing exactly and nothing outside the run moves.
    """
    pts = _check_points(points)
    mask = _check_mask(brushed, len(pts))
    params = arc_length_parameters(pts)
    for first, last in brushed_runs(mask):
        if last - first >= 2:
            params[first:last + 1] = np.linspace(params[first], params[last], last - first + 1)
    return params


def positions_at_parameters(points: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Positions (len(params) x 3) on the ORIGINAL polyline at the given arc-length parameters.

    Linear interpolation along the polyline by normalised arc length (parameters are clipped
    to [0, 1]), so every returned point lies on the original path: re-timing changes when the
    joint is where, never the path's shape. Zero-length segments are skipped over.
    """
    pts = _check_points(points)
    p = np.clip(np.asarray(params, dtype=float).ravel(), 0.0, 1.0)
    if len(pts) == 0:
        raise ValueError("points must have at least one vertex")
    if len(pts) == 1:
        return np.repeat(pts, len(p), axis=0)
    seglen = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = seglen.sum()
    if total <= 0.0:
        return np.repeat(pts[:1], len(p), axis=0)
    cum = np.concatenate(([0.0], np.cumsum(seglen)))
    s = p * total
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(pts) - 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (s - cum[idx]) / seglen[idx]
    t = np.where(seglen[idx] > 0.0, np.clip(t, 0.0, 1.0), 0.0)
    return pts[idx] + t[:, None] * (pts[idx + 1] - pts[idx])


# --------------------------------------------------------------------------- speed


def path_speed(points: np.ndarray, frame_time: float) -> np.ndarray:
    """Per-frame speed |s'(t)| of a path, in file units per second (n values).

    Central differences |s(t+1) - s(t-1)| / (2 dt) inside, one-sided differences at the two
    ends. Used for the speed report and for the speed-bounded range selection of Eq. 24
    (the range grows from the current frame until the speed drops below nu).
    """
    pts = _check_points(points)
    dt = _check_positive(frame_time, "frame_time")
    n = len(pts)
    if n < 2:
        return np.zeros(n)
    vel = np.empty_like(pts)
    vel[1:-1] = (pts[2:] - pts[:-2]) / (2.0 * dt)
    vel[0] = (pts[1] - pts[0]) / dt
    vel[-1] = (pts[-1] - pts[-2]) / dt
    return np.linalg.norm(vel, axis=1)
