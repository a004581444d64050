"""Re-timing brush math on joint paths (paper Sec. 7.2, Eq. 23-24).

A joint path is a polyline of per-frame positions (n x 3). Re-timing never changes the path's
shape: it changes *when* the joint is where, by moving each frame's arc-length parameter
p_i in [0, 1] along the original polyline and reading the new position off that polyline.
The brushed frames come from a stroke drawn over the projected path
(brushes.mask.brushed_mask).

Everything here is pure numpy / scipy on arrays; the solver turns the returned positions
into soft constraints for the IK optimisation.
"""

from __future__ import annotations

import numpy as np

from ..sketch.matching import arc_parameters, sample_at
from ..solve.displacement import ease_in_out
from .base import BrushGoals, PathBrush
from .mask import check_mask, check_points, check_positive

RETIME_EASE_SHARE = 0.2
"""Share of the range at each end over which a re-timing eases in (speed unchanged at the
range's end frames, so the edit meets the untouched frames without a velocity seam)."""

RETIME_EDGE_S = 0.25
"""Seconds over which the speed change ramps in outside each brushed run (no seam there)."""

MIN_REST_SCALE = 0.1
"""Speeding up a brushed stretch steals arc length from the unbrushed rest of the range (the
range's ends are fixed). The rest is never scaled below this fraction of its original length,
i.e. it never moves slower than 10% of its original speed; the brushed weight is capped so."""


# --------------------------------------------------------------------------- arc length


def brushed_segments(brushed: np.ndarray) -> np.ndarray:
    """Segment mask (length n - 1): segment i, between vertices i and i + 1, is brushed when
    both its end vertices are brushed. An isolated brushed vertex thus brushes no segment
    (one frame has no duration to re-time); a run of k vertices brushes its k - 1 segments."""
    m = np.asarray(brushed, dtype=bool)
    return m[:-1] & m[1:]


def edge_ramps(seg: np.ndarray, edge: int) -> np.ndarray:
    """How much of the brushed speed change each segment takes: 1 on brushed segments,
    falling off (cos^2) over `edge` segments outside each brushed run, else 0."""
    g = seg.astype(float)
    if edge <= 0:
        return g
    ramp = 0.5 * (1.0 + np.cos(np.pi * np.arange(1, edge + 1) / (edge + 1)))
    n = len(g)
    for k in np.flatnonzero(seg):
        lo, hi = max(k - edge, 0), min(k + edge, n - 1)
        left = ramp[: k - lo][::-1]
        g[lo:k] = np.maximum(g[lo:k], left)
        g[k + 1:hi + 1] = np.maximum(g[k + 1:hi + 1], ramp[: hi - k])
    return g


def retime_parameters(points: np.ndarray, brushed: np.ndarray, weight: float,
                      edge: int = 0) -> np.ndarray:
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

    * brushed segments: the target (1 + (w - 1) h_i) sigma_i replaces the original term and
      carries a weight -> infinity (a hard target): exactly w times faster, except that the
      change eases in over the range's first and last RETIME_EASE_SHARE
      (h_i = displacement.ease_in_out at the segment's middle: 1 inside, 0 at the ends);
    * unbrushed segments: error relative to sigma_i h_i, sum |sigma_i - d_i|^2 /
      (sigma_i h_i).

    The differences are free except that they sum to p_{n-1} - p_0 = 1, so the Lagrange
    condition gives d_i = sigma_i (1 + mu h_i) for the unbrushed segments, with
    mu = -(w - 1) B / A, B and A the h-weighted original lengths of the brushed part and of
    the rest. The rest keeps its own speed profile scaled by 1 + mu h_i (held frames stay
    held), the speed at the range's two ends is unchanged (h -> 0), and p is monotone.

    Cap: a big speed-up would make 1 + mu h_i negative (time running backwards). The
    effective weight is capped so the rest never runs below MIN_REST_SCALE of its speed:
    w_eff = min(w, 1 + (1 - MIN_REST_SCALE) A / B) (always >= 1, so a speed-up never turns
    into a slow-down). Slow-downs (w < 1) need no cap. With nothing brushed, or nothing left
    to compensate with, the original parameters are returned.

    Edges: with `edge` > 0 the speed change also ramps in over that many segments outside
    each brushed run (`edge_ramps`, g_i from 1 to 0): d_i = sigma_i (1 + ((w - 1) g_i +
    mu (1 - g_i)) h_i), mu again from the sum. The joint then speeds up or slows down
    gradually where it enters and leaves the brushed run (no velocity seam there).

    Raises ValueError for weight <= 0 or mismatched shapes.
    """
    pts = check_points(points)
    w = check_positive(weight, "weight")
    mask = check_mask(brushed, len(pts))
    base = arc_parameters(pts)
    n = len(pts)
    if n < 3:
        return base
    sigma = np.diff(base)
    seg = brushed_segments(mask)
    share = float(sigma[seg].sum())
    rest = 1.0 - share
    if share <= 0.0 or rest <= 1e-12 or w == 1.0:
        return base
    # Both the change and its compensation ease in from the range's ends, so the speed there
    # stays what it was (no seam where the edit meets the untouched frames).
    hat = ease_in_out(np.arange(n - 1) + 0.5, 0, n - 1, RETIME_EASE_SHARE)
    g = edge_ramps(seg, edge)
    brushed_eased = float((sigma * hat * g).sum())
    absorb = float((sigma * hat * (1.0 - g)).sum())
    if absorb <= 1e-12 or brushed_eased <= 1e-12:
        return base
    w_eff = min(w, 1.0 + (1.0 - MIN_REST_SCALE) * absorb / brushed_eased)
    mu = -(w_eff - 1.0) * brushed_eased / absorb
    d = sigma * (1.0 + ((w_eff - 1.0) * g + mu * (1.0 - g)) * hat)
    cum = np.concatenate(([0.0], np.cumsum(d)))
    return cum / cum[-1]  # exactly 0 and 1 at the ends; held frames at the end stay held


class RetimeBrush(PathBrush):
    """`retime`: the brushed frames move `weight` times faster along the path (Eq. 23)."""

    name = "retime"
    speed_range = True

    def goals(self, plan, fps):
        # As PathBrush.goals, with the speed change ramped in over RETIME_EDGE_S at fps,
        # and over at most a third of the shortest brushed run.
        seg = brushed_segments(plan.brushed)
        runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], seg.astype(int), [0]]))))
        shortest = int(runs[::2].min()) if len(runs) else 0
        edge = max(1, min(int(round(RETIME_EDGE_S * fps)), shortest // 3))
        points = plan.target.points
        moved = sample_at(points, retime_parameters(points, plan.brushed,
                                                    plan.edit.brush.weight, edge))
        px, depth = plan.camera.project(moved)
        return BrushGoals(px, depth, moved)

    def moved_points(self, points, brushed, spec):
        return sample_at(points, retime_parameters(points, brushed, spec.weight))

    def stretches(self, spec):
        return not spec.keep_length   # a time stretch (keep_length: false)


MIN_STRETCH_STEP = 0.1
"""A time stretch never plays an old frame interval in less than this share of a new one."""


def stretch_times(brushed: np.ndarray, weight: float) -> np.ndarray:
    """The old (fractional) frame offset, 0..n-1, of each new frame of a range of n frames
    whose brushed frames play `weight` times as fast (a time stretch, keep_length: false).

    Each brushed frame lasts 1 / weight new frames, the others 1, so the range becomes
    round(sum) frames (40 frames at weight 0.5 -> 80). Its end frames stay its end frames;
    inside, the old intervals (brushed when both ends are) last 1 + k (1 / weight - 1) h_i,
    h_i easing in over RETIME_EASE_SHARE of the range at each end (the speed at the range's
    ends stays what it was: no seam) and k scaling the change so the total comes out right.
    """
    mask = check_mask(brushed, len(brushed))
    w = check_positive(weight, "weight")
    n = len(mask)
    if n < 2:
        return np.arange(n, dtype=float)
    n_new = max(2, int(round(float(np.where(mask, 1.0 / w, 1.0).sum()))))
    extra = (np.where(brushed_segments(mask), 1.0 / w, 1.0) - 1.0) * \
        ease_in_out(np.arange(n - 1) + 0.5, 0, n - 1, RETIME_EASE_SHARE)
    steps = np.ones(n - 1)
    if abs(extra.sum()) > 1e-12:
        steps = steps + (n_new - n) / extra.sum() * extra
    steps = np.maximum(steps, MIN_STRETCH_STEP)
    steps *= (n_new - 1) / steps.sum()
    new_time = np.concatenate(([0.0], np.cumsum(steps)))
    new_time[-1] = n_new - 1
    times = np.interp(np.arange(n_new, dtype=float), new_time, np.arange(n, dtype=float))
    times[-1] = n - 1
    return times
