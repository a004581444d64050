"""Target choice (paper Eq. 11), stroke correspondence (Sec. 6.1) and shape distances.

Correspondence gives each target vertex a parameter s in [0, 1] along the (conditioned)
stroke. `arc_length` is the paper's: s is the vertex's own arc-length parameter u on the
target. `timing` (the default) starts from the same u, so every frame keeps its normalised
place along the path, and, on a hand-drawn stroke (one conditioning smoothed), lets each
vertex slide to the nearest stroke point within TIMING_SLACK of it (the along-path error a
hand leaves that smoothing did not remove; an exact polyline keeps its plain arc-length
points); the
slides are smoothed over the vertices (a Whittaker smoother whose cut-off is a tenth of the
target, at least 4 vertices), pinned to 0 at both ends, and s is made monotone.
"""

from __future__ import annotations

import numpy as np

CORRESPONDENCES = ("timing", "arc_length")
TIMING_SLACK = 0.015     # of the stroke's length: how far a vertex may slide along it
SLIDE_SAMPLES = 31       # candidate stroke points searched per vertex


def arc_parameters(points: np.ndarray) -> np.ndarray:
    """Each vertex's parameter in [0, 1] by accumulated edge length (uniform if degenerate)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return np.zeros(len(pts))
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(lengths.sum())
    if total <= 1e-12:
        return np.linspace(0.0, 1.0, len(pts))
    return np.concatenate([[0.0], np.cumsum(lengths)]) / total


def sample_at(points: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Points on a polyline at arc-length parameters in [0, 1] (linear between vertices)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) == 1:
        return np.repeat(pts, len(params), axis=0)
    u = arc_parameters(pts)
    return np.stack([np.interp(params, u, pts[:, d]) for d in range(pts.shape[1])], axis=1)


def match_cost(target_px: np.ndarray, stroke_px: np.ndarray, samples: int = 5
               ) -> tuple[float, bool]:
    """Eq. 11 cost of a projected target against a stroke, and whether the stroke matched
    in reverse: five evenly spaced arc-length samples of each, both stroke directions."""
    params = np.linspace(0.0, 1.0, samples)
    target = sample_at(target_px, params)
    forward = sample_at(stroke_px, params)
    backward = forward[::-1]
    cost_fwd = float(np.linalg.norm(target - forward))
    cost_bwd = float(np.linalg.norm(target - backward))
    return (cost_bwd, True) if cost_bwd < cost_fwd else (cost_fwd, False)


def choose_target(costs: list[float], depths: list[float], tie_px: float) -> int:
    """The lowest-cost candidate; candidates within tie_px of it go to the nearer one."""
    best = min(costs)
    tied = [i for i, c in enumerate(costs) if c - best <= tie_px]
    return min(tied, key=lambda i: (depths[i], i))


def correspond(target_px: np.ndarray, stroke_px: np.ndarray, reverse: bool) -> np.ndarray:
    """Stroke point for each target vertex at the vertex's own arc-length parameter."""
    stroke = np.asarray(stroke_px, dtype=float)
    if reverse:
        stroke = stroke[::-1]
    return sample_at(stroke, arc_parameters(target_px))


def correspondence_parameters(target_px: np.ndarray, stroke_px: np.ndarray, reverse: bool,
                              method: str = "timing", slack: float = TIMING_SLACK
                              ) -> np.ndarray:
    """Each target vertex's parameter along the stroke (drawn in its own direction when
    `reverse`), by `method` (see the module docstring); `slack` is how far (of the stroke's
    length) `timing` may slide a vertex."""
    u = arc_parameters(target_px)
    if method == "arc_length" or len(u) < 3 or slack <= 0:
        return u
    stroke = np.asarray(stroke_px, dtype=float)
    if reverse:
        stroke = stroke[::-1]
    offsets = np.linspace(-slack, slack, SLIDE_SAMPLES)
    cand = np.clip(u[:, None] + offsets[None, :], 0.0, 1.0)
    pts = sample_at(stroke, cand.ravel()).reshape(len(u), SLIDE_SAMPLES, 2)
    dist = np.linalg.norm(pts - np.asarray(target_px, dtype=float)[:, None, :], axis=2)
    # Ties (a straight stretch) go to the smallest slide.
    dist += 1e-9 * np.abs(offsets)[None, :]
    slide = cand[np.arange(len(u)), np.argmin(dist, axis=1)] - u
    slide = whittaker(slide, max(4.0, 0.1 * len(u)), pinned=True)
    s = np.clip(u + np.clip(slide, -slack, slack), 0.0, 1.0)
    s[0], s[-1] = u[0], u[-1]
    return np.maximum.accumulate(s)


def whittaker(values: np.ndarray, period: float, pinned: bool = False) -> np.ndarray:
    """Whittaker smoothing (second differences) of a sequence, cutting off wiggles shorter
    than about `period` samples; `pinned` holds both end values."""
    from scipy.linalg import solveh_banded  # lazily: the CLI starts without scipy

    n = len(values)
    if n < 3:
        return np.asarray(values, dtype=float).copy()
    lam = (period / (2 * np.pi)) ** 4
    weight = np.ones(n)
    if pinned:
        weight[0] = weight[-1] = 1e8
    # Upper banded form of W + lam D^T D (D the second-difference matrix).
    diag = np.full(n, 6.0)
    diag[[0, -1]] = 1.0
    diag[[1, -2]] = 5.0 if n > 3 else 4.0
    if n == 3:
        diag[1] = 4.0
    off1 = np.full(n - 1, -4.0)
    off1[[0, -1]] = -2.0
    off2 = np.ones(n - 2)
    ab = np.zeros((3, n))
    ab[2] = weight + lam * diag
    ab[1, 1:] = lam * off1
    ab[0, 2:] = lam * off2
    return solveh_banded(ab, weight * np.asarray(values, dtype=float))


def densify(polyline: np.ndarray, spacing: float = 0.25, most: int = 20000) -> np.ndarray:
    """Points along a polyline at about `spacing` (at most `most` of them), vertices kept."""
    pts = np.asarray(polyline, dtype=float)
    if len(pts) < 2:
        return pts.copy()
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(seg.sum())
    step = max(spacing, total / most)
    out = [pts[:1]]
    for a, b, length in zip(pts[:-1], pts[1:], seg):
        k = max(1, int(np.ceil(length / step)))
        t = np.arange(1, k + 1)[:, None] / k
        out.append(a + t * (b - a))
    return np.vstack(out)


def curve_distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point to a polyline (to a dense sampling of it: within 0.01 px)."""
    from scipy.spatial import cKDTree

    dense = densify(polyline)
    return cKDTree(dense).query(np.asarray(points, dtype=float))[0]


def shape_distances(curves_a: list[np.ndarray], curve_b: np.ndarray) -> dict:
    """Symmetric Hausdorff distance between a curve (given as one or more polylines that
    may each represent it: b's points take the nearest) and polyline b, and the mean
    distance of the first polyline's vertices to b (all in the same units)."""
    b = np.asarray(curve_b, dtype=float)
    first = np.asarray(curves_a[0], dtype=float)
    a_to_b = curve_distances(densify(first), b)
    dense_b = densify(b)
    b_to_a = np.min([curve_distances(dense_b, np.asarray(c, dtype=float)) for c in curves_a],
                    axis=0)
    return {"hausdorff": float(max(a_to_b.max(), b_to_a.max())),
            "mean": float(curve_distances(first, b).mean())}
