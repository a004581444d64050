"""Hierarchical cubic B-spline displacement maps (Lee & Shin 1999; paper Eq. 12).

A level-h map over the range [a, b] uses 2^(h+2) uniform knot intervals (at most one per
frame); only the basis
functions whose support lies inside [a, b] are kept, so the map and its first two derivatives
vanish at both end frames and beyond: those frames stay untouched and there is no seam.
"""

from __future__ import annotations

import numpy as np

LEVEL1_SPACING_S = 16 / 60  # knot spacing of level 1 on long ranges (level 3: 4 frames at 60 fps)
RIDGE = 1e-8  # keeps under-determined fits (few constrained frames) well posed
# Weight of the map's own second differences in the fit, at 60 fps: attenuates the jaggies of
# a hand-drawn stroke (a 67 ms wiggle to 1/9) while 330 ms shapes pass at 98%. It scales with
# (fps / 60)^4 so the cut-off stays the same in seconds at any frame rate.
CURVATURE_PENALTY_60FPS = 2.0
SHORT_RANGE_S = 0.25     # seconds: ranges shorter than this are fitted without damping
EASE_SHARE = 0.1         # of the range: goals ease in over this share at each end ...
EASE_MAX_S = 0.5         # ... but over at most this many seconds (long ranges)
EASE_MIN = 3.0           # ... and over at least this many frames


def level_intervals(level: int, first: int, last: int, fps: float = 60.0) -> int:
    """Knot intervals at a level: at least 2^(h+2) (8 at level 1, doubling per level) and at
    least one per LEVEL1_SPACING_S / 2^(h-1) seconds (so a long range keeps the detail a short
    one has), at most one per frame, never under 4 (the fewest that leave one interior basis
    function)."""
    span = last - first
    spacing = max(LEVEL1_SPACING_S / 2 ** (level - 1) * fps, 1.0)
    return max(4, min(max(2 ** (level + 2), int(np.ceil(span / spacing))), span))


def basis_matrix(frames: np.ndarray, first: int, last: int, intervals: int) -> np.ndarray:
    """Values of the interior cubic B-splines at frames (len(frames) x intervals-3).

    The knots are uniform with three padding knots each side, so [first, last] is the base
    interval and the six basis functions that reach past an end are dropped. On a uniform
    knot interval the four non-zero cubic B-splines are fixed polynomials of the fraction
    (what scipy's BSpline.design_matrix computes by de Boor's recursion).
    """
    step = (last - first) / intervals
    t = np.asarray(frames, dtype=float)
    out = np.zeros((len(t), intervals + 3))    # every basis function; the six outer dropped
    rows = np.flatnonzero((t > first) & (t < last))
    if len(rows):
        u = (t[rows] - first) / step
        span = np.minimum(np.floor(u), intervals - 1).astype(int)
        f = u - span
        g = 1.0 - f
        values = (g * g * g / 6.0, ((3.0 * f - 6.0) * f * f + 4.0) / 6.0,
                  (((-3.0 * f + 3.0) * f + 3.0) * f + 1.0) / 6.0, f * f * f / 6.0)
        for k, value in enumerate(values):
            out[rows, span + k] = value
    return out[:, 3:-3]


def fit_displacement(frames: np.ndarray, values: np.ndarray, first: int, last: int,
                     intervals: int, fps: float = 60.0, smooth: bool = True,
                     damping: np.ndarray | None = None, weights: np.ndarray | None = None
                     ) -> np.ndarray:
    """Penalised least-squares map (`intervals` knot intervals) through displacements (n x d) at
    `frames`, plus (when `smooth`) the curvature penalty on its second differences over the
    range, weighted per frame of the range by `damping` (0: undamped there; None: 1 all
    over); returns the map's coefficients (m x d)."""
    basis = basis_matrix(frames, first, last, intervals)
    dense = basis_matrix(np.arange(first, last + 1), first, last, intervals)
    curvature = np.diff(dense, 2, axis=0)
    if damping is not None:  # the second difference centred on each inner frame
        curvature = curvature * np.sqrt(np.asarray(damping, dtype=float)[1:-1])[:, None]
    # Ranges shorter than a few cut-off periods have no jaggies to damp: fit them freely.
    short = (last - first) < SHORT_RANGE_S * fps
    penalty = CURVATURE_PENALTY_60FPS * (fps / 60.0) ** 4 if smooth and not short else 0.0
    weighted = basis if weights is None else basis * np.asarray(weights, dtype=float)[:, None]
    lhs = weighted.T @ basis + penalty * curvature.T @ curvature \
        + RIDGE * np.eye(basis.shape[1])
    return np.linalg.solve(lhs, weighted.T @ values)


def evaluate_displacement(coefficients: np.ndarray, frames: np.ndarray, first: int, last: int,
                          intervals: int) -> np.ndarray:
    """The map at frames (n x d): exactly zero at and outside the range's end frames."""
    basis = basis_matrix(frames, first, last, intervals)
    return basis @ coefficients


def ease_in_out(frames: np.ndarray, first: int, last: int, share: float = EASE_SHARE,
                longest: float | None = None) -> np.ndarray:
    """How much of an edit's change each frame (fractional frames allowed) is asked to take:
    1 inside the range, easing (sin^2) to 0 over `share` of it (at least EASE_MIN frames, at
    most `longest` frames when given) at both ends.

    The range's end frames cannot move; a stroke whose length differs from the path's asks
    for an offset that grows linearly from them (the arc-length correspondence drifts), which
    would make a velocity pop at the range boundary. Easing the goal in keeps the edit C1.
    """
    span = last - first
    width = max(share * span, min(EASE_MIN, span / 4.0))  # short ranges: ease over a quarter
    if longest is not None:
        width = max(min(width, longest), min(EASE_MIN, span / 4.0))
    dist = np.minimum(frames - first, last - frames) / width
    return np.sin(0.5 * np.pi * np.clip(dist, 0.0, 1.0)) ** 2
