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

from dataclasses import dataclass, field

import numpy as np

from ..sketch.matching import arc_parameters, sample_at
from ..solve.displacement import ease_in_out
from ..solve.result import OPTIONAL, StretchFigures
from .base import BrushGoals, PathBrush, PathFigures, path_figures
from .mask import check_mask, check_points, check_positive

RETIME_EASE_SHARE = 0.2
"""Share of the range at each end over which a time stretch (`stretch_times`) eases in (speed
unchanged at the range's end frames, so the edit meets the untouched frames without a seam)."""

ACCEL_PROMISE = 1.5
"""What re-timing promises: every moving joint's peak acceleration over the range stays within
this many times the input's (the warp is designed against RETIME_ACCEL_RATIO)."""

RETIME_ACCEL_RATIO = 1.25
"""Design bound of the re-timing warp: the re-timed path's peak acceleration (its second
difference per frame) is at most this many times the input path's peak over the range. The
edit's promise, measured on every moving joint of the output, is 1.5x; the margin is for the
solve and for the joints the path drags along."""

CURVE_SHARE = 0.7
"""Share of that bound left to the path's own curvature at the new speed (|x''| r^2); the rest
is for changing the speed (|x'| r'), so a speed change ramps in as fast as the bound allows."""

RETIME_FLOOR_S = 1.0
"""Floor of the bound for nearly straight paths (whose input acceleration is ~0, so no ratio
to it can hold): the speed may change by the path's top speed over this many seconds."""

CURVE_SMOOTH_S = 0.02
"""The curvature that caps a speed-up is read off the path smoothed over this many seconds
(a Gaussian): capture noise at 120 fps would otherwise cap it everywhere."""

MIN_REST_SCALE = 0.1
"""Speeding up a brushed stretch steals time from the unbrushed rest of the range (the range's
ends and length are fixed): the rest never plays slower than this share of its speed."""

MAX_REST_SCALE = 10.0
"""A slow-down's rest never plays faster than this many times its speed."""

WARP_ITERATIONS = 40
"""Bisection steps for the rest's speed and, when the bound needs it, the brush's weight."""


# --------------------------------------------------------------------------- arc length


def brushed_segments(brushed: np.ndarray) -> np.ndarray:
    """Segment mask (length n - 1): segment i, between vertices i and i + 1, is brushed when
    both its end vertices are brushed. An isolated brushed vertex thus brushes no segment
    (one frame has no duration to re-time); a run of k vertices brushes its k - 1 segments."""
    m = np.asarray(brushed, dtype=bool)
    return m[:-1] & m[1:]


def _lipschitz(q: np.ndarray, slope: np.ndarray, below: bool) -> np.ndarray:
    """The largest function under q (below=True; else the smallest above it) that changes by at
    most slope[i] between vertices i and i + 1 (a min-plus / max-plus envelope in two passes)."""
    cum = np.concatenate(([0.0], np.cumsum(slope)))
    if below:
        fwd = np.minimum.accumulate(q - cum) + cum
        return np.minimum.accumulate((fwd + cum)[::-1])[::-1] - cum
    fwd = np.maximum.accumulate(q + cum) - cum
    return np.maximum.accumulate((fwd - cum)[::-1])[::-1] + cum


class _WarpLimits:
    """Where a path may run faster and how fast its speed may change (a phase-plane bound).

    In original frames u, a warp playing the path at rate r(u) = sqrt(q(u)) has acceleration
    x'' q + x' q' / 2. The bound A = max(RETIME_ACCEL_RATIO * input peak, floor) is split:
    q <= CURVE_SHARE * A / |x''| (never under 1: the input's own speed is always allowed) and
    |q'| <= 2 (A - |x''| q_cap) / |x'|, |x'| and |x''| taken over each vertex's neighbours.
    """

    def __init__(self, pts: np.ndarray, fps: float):
        step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        self.peak = float(np.linalg.norm(pts[2:] - 2.0 * pts[1:-1] + pts[:-2], axis=1).max())
        # Padded by point reflection through the end points (a straight continuation), so the
        # smoothing bends nothing at the range's ends.
        sigma = CURVE_SMOOTH_S * fps
        half = int(np.ceil(4 * sigma))
        pad = min(len(pts) - 1, half)
        ext = np.concatenate([2 * pts[:1] - pts[pad:0:-1], pts,
                              2 * pts[-1:] - pts[-2:-pad - 2:-1]])
        kernel = np.exp(-0.5 * (np.arange(-half, half + 1) / max(sigma, 1e-9)) ** 2)
        kernel /= kernel.sum()
        smooth = np.stack([np.convolve(ext[:, d], kernel, mode="same")
                           for d in range(pts.shape[1])], axis=1)[pad:pad + len(pts)]
        acc = np.zeros(len(pts))
        acc[1:-1] = np.linalg.norm(smooth[2:] - 2.0 * smooth[1:-1] + smooth[:-2], axis=1)
        acc[0], acc[-1] = acc[1], acc[-2]
        edge_frames = RETIME_FLOOR_S * fps
        near = np.maximum(acc, np.maximum(np.roll(acc, 1), np.roll(acc, -1)))
        near[0], near[-1] = acc[:2].max(), acc[-2:].max()
        bound = max(RETIME_ACCEL_RATIO * self.peak, float(step.max()) / max(edge_frames, 1.0))
        self.bound = bound
        with np.errstate(divide="ignore"):
            cap = np.where(near > 0, CURVE_SHARE * bound / np.maximum(near, 1e-300), np.inf)
        self.cap = np.maximum(cap, 1.0)
        vel = np.maximum(step, np.concatenate(([0.0], step[:-1])))
        vel = np.maximum(vel, np.concatenate((step[1:], [0.0])))       # per segment, +-1
        used = np.where(near > 0, near * np.where(near > 0, self.cap, 0.0), 0.0)
        spare = np.maximum(bound - np.minimum(used, bound), 0.0)
        spare = np.minimum(spare[:-1], spare[1:])
        with np.errstate(divide="ignore"):
            slope = np.where(vel > 0, 2.0 * spare / np.maximum(vel, 1e-300), np.inf)
        self.slope = np.minimum(slope, 1e6)


def _durations(q: np.ndarray) -> np.ndarray:
    """New duration (frames) of each original frame interval played at rates sqrt(q)."""
    r = np.sqrt(q)
    return 2.0 / (r[:-1] + r[1:])


def _rate_profile(limits: _WarpLimits, mask: np.ndarray, w: float, k: float) -> np.ndarray:
    """q = rate^2 per original frame: w^2 on the brushed frames, k^2 on the rest, 1 at the
    range's ends, within the limits. The speed change ramps in outside the brushed frames."""
    q = np.where(mask, np.minimum(w * w, limits.cap), k * k)   # what each frame can take
    q[0] = q[-1] = 1.0
    slope = limits.slope
    q = _lipschitz(q, slope, below=w < 1.0)          # ramps grow out of the brushed frames
    q = np.minimum(q, limits.cap)
    q[0] = q[-1] = 1.0
    q = _lipschitz(q, slope, below=True)
    q = _lipschitz(q, slope, below=False) if w < 1.0 else q
    q = np.clip(q, MIN_REST_SCALE ** 2, limits.cap)
    q[0] = q[-1] = 1.0
    return q


def _solve_rest(limits: _WarpLimits, mask: np.ndarray, w: float) -> tuple[np.ndarray, bool]:
    """The profile whose total duration is the range's (the rest absorbs the brushed change),
    and whether that was possible at this weight."""
    n_seg = len(mask) - 1
    lo, hi = (MIN_REST_SCALE, 1.0) if w > 1.0 else (1.0, MAX_REST_SCALE)
    total = lambda k: float(_durations(_rate_profile(limits, mask, w, k)).sum())  # noqa: E731
    if (total(lo) - n_seg) * (total(hi) - n_seg) > 0.0:
        return _rate_profile(limits, mask, w, lo if w > 1.0 else hi), False
    for _ in range(WARP_ITERATIONS):
        mid = 0.5 * (lo + hi)
        longer = total(mid) > n_seg
        # Longer than the range: the rest must run faster (raise k).
        lo, hi = (mid, hi) if longer else (lo, mid)
    return _rate_profile(limits, mask, w, 0.5 * (lo + hi)), True


def _times(q: np.ndarray) -> np.ndarray:
    """The original (fractional) frame each new frame shows: the inverse of the new times of
    the original frames, scaled so the range keeps its length exactly."""
    new_time = np.concatenate(([0.0], np.cumsum(_durations(q))))
    n_seg = len(q) - 1
    new_time *= n_seg / new_time[-1]
    new_time[-1] = n_seg
    out = np.interp(np.arange(n_seg + 1, dtype=float), new_time, np.arange(n_seg + 1.0))
    out[0], out[-1] = 0.0, float(n_seg)
    return out


def _at_times(pts: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Positions of the path (linear between frames) at fractional frames."""
    idx = np.arange(len(pts), dtype=float)
    return np.stack([np.interp(times, idx, pts[:, d]) for d in range(pts.shape[1])], axis=1)


def peak_acceleration_ratio(before: np.ndarray, after: np.ndarray) -> float:
    """Peak second difference of `after` over the input's peak (`before`, same frames), the
    range's end frames included against a straight continuation of the input past them."""
    def acc(p, ref):
        ext = np.concatenate([2.0 * ref[:1] - ref[1:2], p, 2.0 * ref[-1:] - ref[-2:-1]])
        return np.linalg.norm(ext[2:] - 2.0 * ext[1:-1] + ext[:-2], axis=1)
    base = float(np.linalg.norm(before[2:] - 2.0 * before[1:-1] + before[:-2], axis=1).max())
    return float(acc(after, before).max()) / max(base, 1e-300)


def retime_warp(points: np.ndarray, brushed: np.ndarray, weight: float,
                fps: float = 60.0) -> tuple[np.ndarray, float]:
    """The re-timing warp: for each frame of the range (n), the original fractional frame it
    shows, and the weight actually applied.

    What: the brushed frames' part of the path plays `weight` times as fast (w > 1 speeds up,
    w < 1 slows down); the unbrushed rest of the range plays at a common rate k that absorbs
    the change, so the range keeps its end frames and its length. Paper Eq. 23 scales each
    frame's arc-length step in place instead; where the path turns back (a swinging hand) that
    puts the turn on a frame that moves fast and the joint reverses within one frame
    (acceleration 11x the input's). A time warp keeps every turn as smooth as it was.

    How: the rate^2 profile q(u) over the original frames (`_rate_profile`) is w^2 on the
    brushed frames and k^2 on the rest, 1 at the range's ends, limited by `_WarpLimits` so the
    warped path's acceleration stays within RETIME_ACCEL_RATIO of the input's peak: where the
    path curves hard a speed-up is capped, and speed changes ramp in (outside the brushed
    frames, inside the range) as fast as that bound allows. k comes from bisection on the total
    duration; when no k fits (a slow-down whose rest would have to run too fast), or the warped
    path still exceeds the bound, the weight moves towards 1 (bisection on log w), so the
    applied weight says what was possible. `fps` is the clip's frame rate (the bound's floor
    and the curvature's smoothing are in seconds).

    Nothing brushed (no brushed segment), everything brushed, w = 1 or fewer than three frames:
    the identity. Raises ValueError for weight <= 0 or mismatched shapes.
    """
    pts = check_points(points)
    w = check_positive(weight, "weight")
    mask = check_mask(brushed, len(pts))
    n = len(pts)
    identity = np.arange(n, dtype=float)
    seg = brushed_segments(mask) if n >= 2 else np.zeros(0, bool)
    if n < 3 or w == 1.0 or not seg.any() or seg.all():
        return identity, 1.0
    limits = _WarpLimits(pts, fps)
    if limits.peak <= 0.0 and limits.bound <= 0.0:
        return identity, 1.0                       # a still path: nothing to re-time

    def attempt(weight_now: float) -> tuple[np.ndarray, bool]:
        q, fits = _solve_rest(limits, mask, weight_now)
        times = _times(q)
        ok = fits and peak_acceleration_ratio(pts, _at_times(pts, times)) * limits.peak \
            <= RATIO_SLACK * limits.bound
        return times, ok

    times, ok = attempt(w)
    if ok:
        return times, w
    lo, hi = 0.0, 1.0                               # share of log w applied
    best = identity
    for _ in range(WARP_ITERATIONS // 2):
        mid = 0.5 * (lo + hi)
        t_mid, ok = attempt(float(np.exp(mid * np.log(w))))
        if ok:
            lo, best = mid, t_mid
        else:
            hi = mid
    return best, float(np.exp(lo * np.log(w)))


RATIO_SLACK = 1.1
"""The warped path's discrete peak may pass the design bound by this factor (sampling the
piecewise-linear path between frames) before the weight is reduced."""


def retime_parameters(points: np.ndarray, brushed: np.ndarray, weight: float,
                      fps: float = 60.0) -> np.ndarray:
    """New arc-length parameters p (length n, p_0 = 0, p_{n-1} = 1) after a re-timing brush:
    each frame's place on the original polyline under `retime_warp`."""
    pts = check_points(points)
    times, _ = retime_warp(pts, brushed, weight, fps)
    return np.interp(times, np.arange(len(pts), dtype=float), arc_parameters(pts))


def brushed_duration(brushed: np.ndarray, times: np.ndarray) -> tuple[float, float]:
    """Frames the brushed part of the path lasts before and after a warp (from its first to
    its last brushed frame; new times by inverting the warp)."""
    idx = np.flatnonzero(brushed)
    if len(idx) < 2:
        return 0.0, 0.0
    new = np.interp([idx[0], idx[-1]], times, np.arange(len(times), dtype=float))
    return float(idx[-1] - idx[0]), float(new[1] - new[0])


def speed_ratio(brushed: np.ndarray, times: np.ndarray) -> float:
    """How many times as fast the brushed part of the path plays after the warp (1: unchanged
    or nothing to measure)."""
    before, after = brushed_duration(brushed, times)
    return before / after if before > 0 and after > 0 else 1.0


@dataclass
class BrushedDuration:
    """Frames from the first to the last brushed frame's place, before and after."""

    before: float
    after: float


@dataclass(kw_only=True)
class RetimeFigures(PathFigures):
    """A retime brush's report block (`retime_brush`): the warp's figures when it keeps the
    length, `keep_length` (false) and `stretch` when it is a time stretch."""

    weight: float
    weight_applied: float | None = field(default=None, metadata=OPTIONAL)
    speed_ratio: float | None = field(default=None, metadata=OPTIONAL)
    brushed_frames_duration: BrushedDuration | None = field(default=None, metadata=OPTIONAL)
    peak_acceleration_ratio: float | None = field(default=None, metadata=OPTIONAL)
    keep_length: bool | None = field(default=None, metadata=OPTIONAL)
    stretch: StretchFigures | None = field(default=None, metadata=OPTIONAL)


class RetimeBrush(PathBrush):
    """`retime`: the brushed part of the path plays `weight` times as fast (Eq. 23, as a
    time warp within an acceleration bound)."""

    name = "retime"
    speed_range = True
    figures_type = RetimeFigures

    def _warp(self, plan, fps):
        return retime_warp(plan.target.points, plan.brushed, plan.edit.brush.weight, fps)

    def goals(self, plan, fps):
        times, _ = self._warp(plan, fps)
        moved = _at_times(plan.target.points, times)
        px, depth = plan.camera.project(moved)
        asked = plan.edit.brush.weight
        got = speed_ratio(plan.brushed, times)
        short = abs(np.log(asked)) - abs(np.log(got))       # of the speed change, in log
        warnings = [] if short <= max(0.1 * abs(np.log(asked)), 0.01) else [
            f"{plan.edit.path}: re-timing weight {asked:g} reached {got:.2f}x on the brushed "
            f"frames: more would take the path's acceleration past {ACCEL_PROMISE:g}x the "
            "input's (a longer range, or a stretch where the path curves less, gives it room)"]
        return BrushGoals(px, depth, moved, warnings)

    def moved_points(self, points, brushed, spec):
        return sample_at(points, retime_parameters(points, brushed, spec.weight))

    def figures(self, plan, goals, after_points, frame_time):
        times, applied = self._warp(plan, 1.0 / frame_time)
        return path_figures(
            plan, after_points, frame_time, RetimeFigures, weight_applied=applied,
            speed_ratio=speed_ratio(plan.brushed, times),
            brushed_frames_duration=BrushedDuration(*brushed_duration(plan.brushed, times)),
            peak_acceleration_ratio=peak_acceleration_ratio(plan.target.points, after_points))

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
