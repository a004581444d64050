"""Hierarchical cubic B-spline displacement maps (Lee & Shin 1999; paper Eq. 12).

A level-h map over the range [a, b] uses 2^(h+2) uniform knot intervals (at most one per
frame); only the basis
functions whose support lies inside [a, b] are kept, so the map and its first two derivatives
vanish at both end frames and beyond: those frames stay untouched and there is no seam.
"""

from __future__ import annotations

import numpy as np

LEVEL1_SPACING_S = 16 / 60  # knot spacing of level 1 on long ranges (level 3: 4 frames at 60 fps)
DENSE_MAX = 96  # basis functions up to which the fit solves its normal equations densely
PAD = 3  # basis_rows' first column can be -3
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
    start, values = basis_rows(frames, first, last, intervals)
    out = np.zeros((len(start), intervals + 3))  # every basis function; the six outer dropped
    rows = np.arange(len(start))
    for k in range(4):
        out[rows, start + 3 + k] = values[:, k]
    return out[:, 3:-3]


def basis_rows(frames: np.ndarray, first: int, last: int, intervals: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """basis_matrix in compact form: per frame, the column of its first of four non-zero
    basis values (from -3: columns outside 0 .. intervals-4 are the dropped ones, their
    values zeroed) and the four values (n x 4; all zero at and outside the range ends)."""
    step = (last - first) / intervals
    t = np.asarray(frames, dtype=float)
    values = np.zeros((len(t), 4))
    # frames at or outside the ends: no value, the column of the nearer end's span
    start = np.where(t <= first, -3, intervals - 4).astype(int)
    rows = np.flatnonzero((t > first) & (t < last))
    if len(rows):
        u = (t[rows] - first) / step
        span = np.minimum(np.floor(u), intervals - 1).astype(int)
        f = u - span
        g = 1.0 - f
        values[rows] = np.stack((g * g * g / 6.0, ((3.0 * f - 6.0) * f * f + 4.0) / 6.0,
                                 (((-3.0 * f + 3.0) * f + 3.0) * f + 1.0) / 6.0,
                                 f * f * f / 6.0), axis=1)
        start[rows] = span - 3
    columns = start[:, None] + np.arange(4)
    values[(columns < 0) | (columns > intervals - 4)] = 0.0
    return start, values


def fit_displacement(frames: np.ndarray, values: np.ndarray, first: int, last: int,
                     intervals: int, fps: float = 60.0, smooth: bool = True,
                     damping: np.ndarray | None = None, weights: np.ndarray | None = None
                     ) -> np.ndarray:
    """Penalised least-squares map (`intervals` knot intervals) through displacements (n x d) at
    `frames`, plus (when `smooth`) the curvature penalty on its second differences over the
    range, weighted per frame of the range by `damping` (0: undamped there; None: 1 all
    over); returns the map's coefficients (m x d).

    The normal equations are banded (each frame meets four basis functions, a second
    difference of the map six or seven): they are built and solved in band form (banded
    Cholesky), the same system as the dense one to rounding (tested against it)."""
    m = intervals - 3
    if m <= DENSE_MAX:
        return _fit_dense(frames, values, first, last, intervals, fps, smooth, damping, weights)
    values = np.asarray(values, dtype=float)
    start, basis = basis_rows(frames, first, last, intervals)
    weighted = basis if weights is None else basis * np.asarray(weights, dtype=float)[:, None]
    # Ranges shorter than a few cut-off periods have no jaggies to damp: fit them freely.
    short = (last - first) < SHORT_RANGE_S * fps
    penalty = CURVATURE_PENALTY_60FPS * (fps / 60.0) ** 4 if smooth and not short else 0.0
    terms = [(start, weighted, basis)]
    if penalty:
        # Second differences of the map over the range's frames, each row compact: the
        # columns from its first frame's first basis function on.
        d_start, dense = basis_rows(np.arange(first, last + 1), first, last, intervals)
        rows = len(dense) - 2
        if rows > 0:
            width = int(np.max(d_start[2:] - d_start[:-2], initial=0)) + 4
            curvature = np.zeros((rows, width))
            at = np.arange(rows)
            for shift, coef in ((0, 1.0), (1, -2.0), (2, 1.0)):
                offset = d_start[shift:shift + rows] - d_start[:rows]
                for k in range(4):
                    curvature[at, offset + k] += coef * dense[shift:shift + rows, k]
            if damping is not None:  # the second difference centred on each inner frame
                curvature = curvature * np.sqrt(np.asarray(damping, dtype=float)[1:-1])[:, None]
            scaled = curvature * penalty
            terms.append((d_start[:rows], scaled, curvature))
    # Entries on dropped columns are zero (basis_rows), so the products are accumulated
    # without masks, on columns shifted by PAD, and the padding cut off.
    band = max(a.shape[1] for _, a, _ in terms)
    lower = np.zeros((band, m))   # lower[d, i] = lhs[i + d, i]
    for begin, left, right in terms:
        width = left.shape[1]
        for d in range(width):
            columns = (begin[:, None] + np.arange(width - d) + PAD).ravel()
            products = (left[:, :width - d] * right[:, d:]).ravel()
            lower[d] += np.bincount(columns, products, minlength=m + width + PAD)[PAD:m + PAD]
    lower[0] += RIDGE
    columns = (start[:, None] + np.arange(4) + PAD).ravel()
    rhs = np.stack([np.bincount(columns, (weighted * column[:, None]).ravel(),
                                minlength=m + 4 + PAD)[PAD:m + PAD]
                    for column in values.T], axis=1)
    return solve_banded_spd_lower(lower, rhs)


def _fit_dense(frames: np.ndarray, values: np.ndarray, first: int, last: int,
               intervals: int, fps: float, smooth: bool, damping: np.ndarray | None,
               weights: np.ndarray | None) -> np.ndarray:
    """fit_displacement with dense normal equations (faster for a few basis functions)."""
    basis = basis_matrix(frames, first, last, intervals)
    dense = basis_matrix(np.arange(first, last + 1), first, last, intervals)
    curvature = np.diff(dense, 2, axis=0)
    if damping is not None:  # the second difference centred on each inner frame
        curvature = curvature * np.sqrt(np.asarray(damping, dtype=float)[1:-1])[:, None]
    short = (last - first) < SHORT_RANGE_S * fps
    penalty = CURVATURE_PENALTY_60FPS * (fps / 60.0) ** 4 if smooth and not short else 0.0
    weighted = basis if weights is None else basis * np.asarray(weights, dtype=float)[:, None]
    lhs = weighted.T @ basis + penalty * curvature.T @ curvature \
        + RIDGE * np.eye(basis.shape[1])
    return np.linalg.solve(lhs, weighted.T @ values)


BLOCK = 32  # rows per block of the banded Cholesky (numpy's LAPACK on each block)


def solve_banded_spd_lower(lower: np.ndarray, rhs: np.ndarray, block: int = BLOCK
                           ) -> np.ndarray:
    """X with A X = rhs (m x d) for a symmetric positive definite banded A given by its
    lower bands (lower[d, i] = A[i + d, i]), by block Cholesky: A is block tridiagonal in
    blocks of `block` rows (at least the band), so A = L L^T with L block bidiagonal."""
    u, n = lower.shape[0] - 1, lower.shape[1]
    size = max(block, u, 1)
    edges = list(range(0, n, size)) + [n]

    def dense(r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """A[r0:r1, c0:c1] for r0 >= c0 (on or below the diagonal block)."""
        i = np.arange(r0, r1)[:, None]
        j = np.arange(c0, c1)[None, :]
        d = i - j
        inside = (d >= 0) & (d <= u)
        return np.where(inside, lower[np.clip(d, 0, u), np.broadcast_to(j, d.shape)], 0.0)

    diag_blocks, couplings = [], []   # L_kk, and L_{k,k-1} (None for the first)
    coupling = None
    for k in range(len(edges) - 1):
        s0, s1 = edges[k], edges[k + 1]
        a_kk = dense(s0, s1, s0, s1)
        a_kk = np.tril(a_kk) + np.tril(a_kk, -1).T
        if coupling is not None:
            a_kk = a_kk - coupling @ coupling.T
        l_kk = np.linalg.cholesky(a_kk)
        diag_blocks.append(l_kk)
        couplings.append(coupling)
        if k + 2 < len(edges):
            below = dense(s1, edges[k + 2], s0, s1)        # A_{k+1,k}
            coupling = np.linalg.solve(l_kk, below.T).T    # A_{k+1,k} L_kk^-T
    y = np.array(rhs, dtype=float)
    for k, (l_kk, c) in enumerate(zip(diag_blocks, couplings)):   # L y = rhs
        s0, s1 = edges[k], edges[k + 1]
        part = y[s0:s1] if c is None else y[s0:s1] - c @ y[edges[k - 1]:s0]
        y[s0:s1] = np.linalg.solve(l_kk, part)
    for k in range(len(diag_blocks) - 1, -1, -1):                 # L^T x = y
        s0, s1 = edges[k], edges[k + 1]
        part = y[s0:s1]
        if k + 1 < len(diag_blocks):
            part = part - couplings[k + 1].T @ y[s1:edges[k + 2]]
        y[s0:s1] = np.linalg.solve(diag_blocks[k].T, part)
    return y


def evaluate_displacement(coefficients: np.ndarray, frames: np.ndarray, first: int, last: int,
                          intervals: int) -> np.ndarray:
    """The map at frames (n x d): exactly zero at and outside the range's end frames."""
    if intervals - 3 <= DENSE_MAX:
        return basis_matrix(frames, first, last, intervals) @ coefficients
    start, basis = basis_rows(frames, first, last, intervals)
    coefficients = np.asarray(coefficients, dtype=float)
    out = np.zeros((len(start), coefficients.shape[1]))
    m = coefficients.shape[0]
    for k in range(4):
        col = start + k
        ok = (col >= 0) & (col < m)
        out[ok] += basis[ok, k, None] * coefficients[col[ok]]
    return out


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
