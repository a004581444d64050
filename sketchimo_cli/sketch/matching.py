"""Target choice (paper Eq. 11) and stroke correspondence (Sec. 6.1)."""

from __future__ import annotations

import numpy as np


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
