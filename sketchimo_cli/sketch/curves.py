"""Curve numerics in plain numpy, so a path edit and its report load no scipy (issue 16:
scipy.interpolate, scipy.spatial and scipy.linalg cost 0.1-0.3 s to import, more than the
work they did here). Each gives what the scipy routine it replaces gave, to rounding."""

from __future__ import annotations

import numpy as np


def spline_through(values: np.ndarray, per_step: int) -> np.ndarray:
    """The not-a-knot cubic spline through points at parameters 0, 1, ..., n-1 (as scipy's
    CubicSpline(t, values, axis=0) with its default boundary), sampled `per_step` times per
    step: n x d in, (per_step (n-1) + 1) x d out."""
    n = len(values)
    return spline_at(values, np.linspace(0.0, n - 1.0, per_step * (n - 1) + 1))


def spline_at(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The not-a-knot cubic spline through points at parameters 0, 1, ..., n-1 (as scipy's
    CubicSpline(t, values, axis=0)), evaluated at parameters `t` in [0, n-1]: len(t) x d."""
    y = np.asarray(values, dtype=float)
    n = len(y)
    t = np.asarray(t, dtype=float)
    if n < 3:
        return y[0] + t[:, None] * (y[-1] - y[0]) if n == 2 else y[:1].repeat(len(t), 0)
    slope = np.diff(y, axis=0)
    if n == 3:  # not-a-knot through 3 points: the parabola through them
        s = np.array([(-3 * y[0] + 4 * y[1] - y[2]) / 2, (y[2] - y[0]) / 2,
                      (y[0] - 4 * y[1] + 3 * y[2]) / 2])
    else:
        s = _not_a_knot_slopes(slope)
    i = np.minimum(t.astype(int), n - 2)
    u = (t - i)[:, None]
    c1 = (slope[i] - s[i]) - (s[i] + s[i + 1] - 2 * slope[i])
    c0 = s[i] + s[i + 1] - 2 * slope[i]
    return ((c0 * u + c1) * u + s[i]) * u + y[i]


def _not_a_knot_slopes(slope: np.ndarray) -> np.ndarray:
    """First derivatives at unit-spaced knots of the not-a-knot spline (n >= 4 knots): the
    tridiagonal system CubicSpline solves, by forward elimination and back substitution."""
    n = len(slope) + 1
    lower = np.ones(n)          # row i: lower[i] s[i-1] + diag[i] s[i] + upper[i] s[i+1]
    diag = np.full(n, 4.0)
    upper = np.ones(n)
    rhs = np.empty((n, slope.shape[1]))
    rhs[1:-1] = 3 * (slope[:-1] + slope[1:])
    diag[0], upper[0] = 1.0, 2.0
    rhs[0] = (5 * slope[0] + slope[1]) / 2
    lower[-1], diag[-1] = 2.0, 1.0
    rhs[-1] = (slope[-2] + 5 * slope[-1]) / 2
    d, r = diag.tolist(), rhs.tolist()
    lo, up = lower.tolist(), upper.tolist()
    for k in range(1, n):
        m = lo[k] / d[k - 1]
        d[k] -= m * up[k - 1]
        r[k] = [a - m * b for a, b in zip(r[k], r[k - 1])]
    out = [None] * n
    out[-1] = [a / d[-1] for a in r[-1]]
    for k in range(n - 2, -1, -1):
        out[k] = [(a - up[k] * b) / d[k] for a, b in zip(r[k], out[k + 1])]
    return np.array(out)


def solve_banded_spd(ab: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for a symmetric positive definite banded A in upper form (as
    scipy.linalg.solveh_banded: ab[u + i - j, j] = A[i, j]), by banded Cholesky."""
    u, n = ab.shape[0] - 1, ab.shape[1]
    a = ab.tolist()
    chol = [[0.0] * n for _ in range(u + 1)]   # same layout: chol[u + i - j][j] = U[i, j]
    for j in range(n):
        for i in range(max(0, j - u), j + 1):
            acc = a[u + i - j][j]
            for k in range(max(0, j - u), i):
                acc -= chol[u + k - i][i] * chol[u + k - j][j]
            if i == j:
                if acc <= 0.0:
                    raise np.linalg.LinAlgError("matrix is not positive definite")
                chol[u][j] = acc ** 0.5
            else:
                chol[u + i - j][j] = acc / chol[u][i]
    y = np.asarray(b, dtype=float).tolist()
    for j in range(n):  # U^T y = b
        acc = y[j]
        for k in range(max(0, j - u), j):
            acc -= chol[u + k - j][j] * y[k]
        y[j] = acc / chol[u][j]
    for i in range(n - 1, -1, -1):  # U x = y
        acc = y[i]
        for j in range(i + 1, min(n, i + u + 1)):
            acc -= chol[u + i - j][j] * y[j]
        y[i] = acc / chol[u][i]
    return np.array(y)


PAIR_BUDGET = 64   # point pairs per query a round may examine before a k-d tree is cheaper


def nearest_distances(queries: np.ndarray, points: np.ndarray, cell: float = 0.5
                      ) -> np.ndarray:
    """Distance from each query to its nearest point (exact, as a k-d tree query gives it).
    Points are binned in square cells; a query searches the 3 x 3 block of cells around it,
    which holds its nearest point whenever that is nearer than the block's edge; the
    queries left search again with cells twice as wide (`cell` is the first width: half a
    pixel holds a few of densify's points). Queries far from every point (a block would
    hold too many points) go to scipy's k-d tree, loaded only then."""
    q = np.asarray(queries, dtype=float).reshape(-1, 2)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    out = np.full(len(q), np.inf)
    if not len(q) or not len(p):
        return out
    if not (np.isfinite(q).all() and np.isfinite(p).all()):
        return _tree_distances(q, p)
    lo = np.minimum(p.min(axis=0), q.min(axis=0))
    span = float(np.max(np.maximum(p.max(axis=0), q.max(axis=0)) - lo))
    width = max(cell, span / 4096)
    todo = np.arange(len(q))
    while len(todo):
        found = _block_search(q[todo], p, lo, width)
        if found is None:   # far from the points: a tree is cheaper
            out[todo] = _tree_distances(q[todo], p)
            break
        best, reach = found
        near = best <= reach * reach * (1 - 1e-9)
        out[todo[near]] = np.sqrt(best[near])
        todo = todo[~near]
        width *= 2.0
    return out


def farthest_distance(queries: np.ndarray, point_sets: list[np.ndarray],
                      stride: int = 16) -> float:
    """max over the queries of the distance to the nearest point of any set (the directed
    Hausdorff distance), exact: the queries of a dense polyline are measured every
    `stride`-th first, and of the rest only those that the triangle inequality (a query's
    distance is at most a measured neighbour's plus the distance between them) does not
    already put below the largest distance found."""
    q = np.asarray(queries, dtype=float).reshape(-1, 2)
    if not len(q) or not any(len(p) for p in point_sets):
        return float(np.inf) if len(q) else 0.0

    def distances(rows: np.ndarray) -> np.ndarray:
        return np.min([nearest_distances(q[rows], p, cell=2.0) for p in point_sets], axis=0)

    if len(q) <= 4 * stride:
        return float(distances(np.arange(len(q))).max())
    measured = np.arange(0, len(q), stride)
    if measured[-1] != len(q) - 1:
        measured = np.append(measured, len(q) - 1)
    near = distances(measured)
    best = float(near.max())
    everything = np.arange(len(q))
    while True:
        # every query's bound from its measured neighbours either side
        left = np.searchsorted(measured, everything, "right") - 1
        right = np.minimum(left + 1, len(measured) - 1)
        bound = np.minimum(near[left] + np.linalg.norm(q - q[measured[left]], axis=1),
                           near[right] + np.linalg.norm(q - q[measured[right]], axis=1))
        unmeasured = np.ones(len(q), dtype=bool)
        unmeasured[measured] = False     # (np.setdiff1d would load numpy.ma: 10-30 ms)
        rest = np.flatnonzero((bound * (1 + 1e-9) + 1e-9 > best) & unmeasured)
        stride //= 4
        if stride <= 1 or len(rest) <= 4 * stride:
            break
        # many queries left: measure every stride-th of them first, to tighten the bounds
        pick = rest[::stride]
        found = distances(pick)
        best = max(best, float(found.max()))
        order = np.argsort(np.concatenate([measured, pick]), kind="stable")
        measured = np.concatenate([measured, pick])[order]
        near = np.concatenate([near, found])[order]
    if len(rest):
        best = max(best, float(distances(rest).max()))
    return best


def _tree_distances(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    from scipy.spatial import cKDTree

    return cKDTree(p).query(q)[0]


def _block_search(q: np.ndarray, p: np.ndarray, lo: np.ndarray, width: float
                  ) -> tuple[np.ndarray, np.ndarray] | None:
    """Per query, the squared distance to the nearest point in the 3 x 3 block of cells
    around it (inf where the block is empty) and how far the block reaches (every point
    outside it is farther); None when the blocks hold over PAIR_BUDGET points per query."""
    pc = np.floor((p - lo) / width).astype(np.int64)
    qf = (q - lo) / width
    qc = np.floor(qf).astype(np.int64)
    inside = np.minimum(qf - qc, 1.0 - (qf - qc)).min(axis=1)  # to the own cell's edge
    reach = width * (1.0 + np.maximum(inside, 0.0))
    stride = int(max(pc[:, 1].max(), qc[:, 1].max())) + 3
    keys = (pc[:, 0] + 1) * stride + pc[:, 1] + 1
    order = np.argsort(keys, kind="stable")
    sorted_keys, sorted_p = keys[order], p[order]
    columns = []
    for dx in (-1, 0, 1):  # a column of 3 cells is one run of keys
        column = (qc[:, 0] + 1 + dx) * stride + qc[:, 1] + 1
        start = np.searchsorted(sorted_keys, column - 1, "left")
        columns.append((start, np.searchsorted(sorted_keys, column + 1, "right") - start))
    if sum(int(count.sum()) for _, count in columns) > PAIR_BUDGET * len(q) + 100_000:
        return None
    best = np.full(len(q), np.inf)
    for start, count in columns:
        hit = np.flatnonzero(count)
        if not len(hit):
            continue
        counts = count[hit]
        owner = np.repeat(hit, counts)
        first = np.cumsum(counts) - counts
        idx = np.repeat(start[hit] - first, counts) + np.arange(counts.sum())
        diff = q[owner] - sorted_p[idx]
        d2 = diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1]
        best[hit] = np.minimum(best[hit], np.minimum.reduceat(d2, first))
    return best, reach
