"""Exaggeration brush (beyond the paper, which names stylisation by signal processing as future
work): the cartoon animation filter of Wang et al. (SIGGRAPH 2006) on a joint path.

The filter is x* = x - x (*) LoG: the motion minus its Laplacian-of-Gaussian filtered version.
For a Gaussian G of width sigma, x - G x ~ -(sigma^2 / 2) (G x)'' is that LoG term, so we take
the deviation d = x - G x of the path (sketch space without a dynamic space's warp, per
frame of the range) from its low-passed version and scale it by the weight w on the brushed frames:

    x' = x + (w - 1) h d,   h = 1 on the brushed frames, easing (cos^2) to 0 over 2 sigma
                                beyond them and at the range's ends

so w = 1 is the identity, w = 0 leaves the low-passed path (smooths), w = 2 doubles the
deviation. Where the motion starts or stops inside the brushed run the low-passed path leads
or lags it, so the amplified deviation moves the joint the other way first (anticipation) and
past where it stops (follow-through). The new path is met by the IK like any path brush, with
contacts held; the taper and the range's fixed ends leave no seam.

The Gaussian's width is the brush's `sigma_s` (default 0.25 s): it keeps what changes slower
than about 0.7 Hz (gain 0.73 at 0.5 Hz, 0.29 at 1 Hz, 0.06 at 1.5 Hz), so the deviation is a
wave's or a swing's own shape, and the edited path's deviation from its *own* low-passed
version scales with w too (within 2% on the wave example, against 12% at 0.15 s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Brush, BrushGoals, PathFigures, path_figures
from .mask import check_mask, check_points


def low_pass(points: np.ndarray, sigma_frames: float) -> np.ndarray:
    """The path smoothed by a Gaussian of `sigma_frames`. The path is extended past its ends
    by point reflection (2 x_end - x), so a path moving steadily at an end is its own low-pass
    there (edge padding would bend it towards a standstill)."""
    pts = check_points(points)
    n = len(pts)
    if sigma_frames <= 0 or n < 2:
        return pts.copy()
    pad = min(n - 1, int(np.ceil(4.0 * sigma_frames)))
    head = 2 * pts[0] - pts[1:pad + 1][::-1]
    tail = 2 * pts[-1] - pts[-pad - 1:-1][::-1]
    padded = np.concatenate([head, pts, tail])
    smooth = gaussian_filter_nearest(padded, sigma_frames, truncate=4.0)
    return smooth[pad:pad + n]


def gaussian_filter_nearest(x: np.ndarray, sigma: float, truncate: float = 4.0) -> np.ndarray:
    """x (n x d) filtered along its rows by a Gaussian of `sigma` rows cut at `truncate`
    sigma, the ends extended by their edge rows: scipy.ndimage's gaussian_filter1d(x, sigma,
    axis=0, mode="nearest", truncate=truncate), summed in its order (the same values), in
    numpy (scipy.ndimage loads scipy.special with it: 0.2-0.3 s for a few sums)."""
    radius = int(truncate * float(sigma) + 0.5)
    offsets = np.arange(-radius, radius + 1)
    weights = np.exp(-0.5 / (sigma * sigma) * offsets ** 2)
    weights = weights / weights.sum()
    n = len(x)
    padded = np.concatenate([np.repeat(x[:1], radius, axis=0), x,
                             np.repeat(x[-1:], radius, axis=0)])
    out = padded[radius:radius + n] * weights[radius]
    for k in range(radius, 0, -1):  # symmetric weights: the outermost pair first
        out = out + (padded[radius - k:radius - k + n] + padded[radius + k:radius + k + n]) \
            * weights[radius - k]
    return out


def exaggeration_window(brushed: np.ndarray, sigma_frames: float) -> np.ndarray:
    """1 on brushed frames, easing (cos^2) to 0 over 2 sigma beyond each run, and 0 at the
    range's two end frames (which no edit may move)."""
    mask = check_mask(brushed, len(brushed))
    n = len(mask)
    if not mask.any():
        return np.zeros(n)
    taper = max(2.0, 2.0 * sigma_frames)
    idx = np.arange(n)
    brushed_idx = np.flatnonzero(mask)
    dist = np.abs(idx[:, None] - brushed_idx[None, :]).min(axis=1)
    window = np.cos(0.5 * np.pi * np.clip(dist / taper, 0.0, 1.0)) ** 2
    ends = np.minimum(idx, n - 1 - idx)
    window *= np.sin(0.5 * np.pi * np.clip(ends / taper, 0.0, 1.0)) ** 2
    return window


def exaggerate_path(points: np.ndarray, brushed: np.ndarray, weight: float,
                    sigma_frames: float) -> np.ndarray:
    """The path with its deviation from its low-passed version scaled by `weight` on the
    brushed frames (see the module docstring); weight >= 0."""
    if weight < 0 or not np.isfinite(weight):
        raise ValueError(f"weight must be a finite number >= 0, got {weight!r}")
    pts = check_points(points)
    deviation = pts - low_pass(pts, sigma_frames)
    window = exaggeration_window(brushed, sigma_frames)
    return pts + (weight - 1.0) * window[:, None] * deviation


def deviation_rms(path: np.ndarray, reference_low: np.ndarray, mask: np.ndarray) -> float:
    """Root mean square distance of a path from a low-passed path over the masked frames."""
    if not mask.any():
        return 0.0
    return float(np.sqrt(np.mean(np.sum((path - reference_low)[mask] ** 2, axis=1))))


@dataclass
class Exaggeration:
    """RMS deviations from the input's low-passed path (file units) and their ratios."""

    sigma_s: float
    deviation_rms_before: float
    deviation_rms_goal: float
    deviation_rms_after: float
    ratio: float
    own_low_pass_ratio: float


@dataclass(kw_only=True)
class ExaggerateFigures(PathFigures):
    """An exaggerate brush's report block (`exaggerate_brush`): a path brush's and its own."""

    weight: float
    exaggeration: Exaggeration


class ExaggerateBrush(Brush):
    """`exaggerate`: the brushed frames' deviation from the low-passed path scaled by w."""

    name = "exaggerate"
    figures_type = ExaggerateFigures

    def sigma_frames(self, spec, fps: float) -> float:
        return spec.sigma_s * fps

    @staticmethod
    def warp(plan) -> np.ndarray:
        """The dynamic space's per-frame shift of the target's points (zero when static): a
        way of showing the path, not part of the motion, so it is not filtered."""
        return np.asarray(plan.space.warp)[plan.target.frames]

    def goals(self, plan, fps):
        spec = plan.edit.brush
        warp = self.warp(plan)
        moved = exaggerate_path(plan.target.points - warp, plan.brushed, spec.weight,
                                self.sigma_frames(spec, fps)) + warp
        px, depth = plan.camera.project(moved)
        return BrushGoals(px, depth, moved)

    def figures(self, plan, goals, after_points, frame_time):
        spec = plan.edit.brush
        sigma = self.sigma_frames(spec, 1.0 / frame_time)
        warp = self.warp(plan)
        before, after, goal = plan.target.points - warp, after_points - warp, goals.points - warp
        mask = plan.brushed
        low = low_pass(before, sigma)
        rms_before = deviation_rms(before, low, mask)
        rms_after = deviation_rms(after, low, mask)
        rms_goal = deviation_rms(goal, low, mask)
        own = deviation_rms(after, low_pass(after, sigma), mask)
        exaggeration = Exaggeration(
            spec.sigma_s, rms_before, rms_goal, rms_after,
            rms_after / rms_before if rms_before > 0 else 1.0,
            own / deviation_rms(before, low, mask) if rms_before > 0 else 1.0)
        return path_figures(plan, after_points, frame_time, ExaggerateFigures,
                            exaggeration=exaggeration)
