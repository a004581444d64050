"""Stroke conditioning: a hand-drawn stroke made fit for matching (before Eq. 11).

Three steps, all in pixels of the edit's camera:

1. Repeated points are dropped.
2. A *hook* at either end is dropped: where the pen lands or lifts it often flicks a few
   pixels in another direction. A start (end) hook is the stretch before (after) the sharpest
   corner within the first (last) HOOK_SHARE of the stroke's length, when that corner turns
   by more than HOOK_ANGLE_DEG (`end_turn`; where none does, a flick turning back by more
   than HOOK_BACK_DEG against the chord over twice its own length: the long chord misses a
   flick before the stroke's own turn), unless the target the stroke is matched to
   turns that sharply itself within the same share of its own length at that end and the
   hook follows it there: the stroke's end lies nearer the target's end than the hook's
   corner does (a hand path that reverses near its end is drawn so on purpose; a looping
   path that merely turns near its end does not make a flick off it part of the drawing:
   `hooks_follow`). Hooks shorter than HOOK_MIN_PX are jitter, not hooks.
3. Jitter is removed by a Gaussian-weighted local-linear fit along the arc length (a
   LOESS of degree 1: no shrinkage on straight runs, the end points are fitted too) after
   resampling by arc length to RESAMPLE_PX spacing. Its scale sigma is
   max(smooth_px, median spacing of the drawn points), at most a twentieth of the length.
   A sharp turn (over CORNER_DEG, read over CORNER_REACH x sigma) is not smoothed across:
   each stretch between turns is fitted on its own, so the turn keeps its tip and the
   stroke its length (rounding a reversal off shortens the stroke and pushes frames along
   it, against the timing correspondence: sketch.matching). CORNER_DEG is 60 degrees (far
   over what +-2 px of jitter turns chords 2 sigma long): on a stroke of uneven spacing
   sigma reaches 8-9 px, and a kick's 89-degree turn smoothed across came out 4.5 px
   inside its tip; fitted on either side it lies 1.8 px off. A turn short of a reversal
   (LINE_CORNER_DEG) is taken for a corner only END_REACH x sigma or more from the
   stroke's ends (nearer, one side would be fitted to a few drawn points and their jitter
   alone) and ALONE_REACH x sigma from any other turn (two such turns that near are one
   round bend read twice, which a fast path's frames follow better smoothed across), and,
   once the stroke's target is matched, only where that target's own path (its frames on
   screen) has such a corner near it: turning over CORNER_DEG over the same chords, and by
   TIGHT_TURN of that over chords TIGHT_SHARE as long (a round bend turns less over shorter
   chords). Where the frames round the turn off, a corner kept in the stroke is one the
   edit cannot meet (Bandai kicks and a LaFAN1 head turned exit 3 at 3.2-4.1 px, the rest
   met at 0.05 px mean; smoothed across, 1.9-2.7 px, exit 0). A
   body line's stroke, smoothed at its caps (below), is cut at reversals only.
   A stroke whose estimated jitter (`estimate_jitter`, read at a fixed pixel scale, so a
   stroke with a point every 0.5 px reads the jitter one with a point every 10 px does) is
   under `clean_limit` (CLEAN_PX, more where the drawn points lie further apart than the
   estimate's window) is an exported or synthetic polyline and is kept as drawn, corners
   included: smoothing it could only cut them.
   A body line's stroke draws straight bones meeting at corners a bone apart: its scale
   varies along it (`line_sigma_caps`), at each joint at most LINE_SIGMA_SHARE of its
   shorter bone and what rounds the joint's turn off by LINE_ROUND_PX (at least
   LINE_SIGMA_MIN_PX), growing away from the joint, so long bones are smoothed at the
   stroke's own scale (one cap for the line, a third of its shortest bone, smoothed a
   hand-to-foot line at 2 px everywhere for a clavicle seen end-on: 2.8-2.9 px of shape).

`settings.stroke.smooth_px = 0` turns step 3 off, `settings.stroke.hooks: false` step 2.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..quantiles import median

HOOK_SHARE = 0.03        # of the stroke's length: a hook is at most this long ...
HOOK_REACH_PX = 16.0     # ... or this many pixels where that is more (a flick has its own size)
HOOK_MAX_SHARE = 0.25    # ... but never more than this share of the length ...
HOOK_MIN_PX = 2.0        # ... and at least this long (pixels)
HOOK_ANGLE_DEG = 75.0    # the turn at a hook's corner is sharper than this
HOOK_BACK_DEG = 120.0    # ... or, read over twice the hook's own length, than this
TURN_TIE_DEG = 15.0      # corners turning within this of the sharpest: the farthest out is it
CLEAN_PX = 0.1          # estimated jitter (pixels) under which a stroke is not smoothed
JITTER_WINDOW_PX = 2.0  # the jitter estimate reads the drawn points this near on each side
JITTER_MAX_SIDE = 16    # ... at most this many on each side
RESAMPLE_PX = 1.0        # spacing of the resampled stroke (pixels) ...
MAX_POINTS = 4000        # ... but at most this many points
DEFAULT_SMOOTH_PX = 4.0
CORNER_DEG = 60.0        # a turn sharper than this is smoothed on each side apart ...
CORNER_REACH = 2.0       # ... read over chords this many smoothing scales long
LINE_CORNER_DEG = 100.0  # ... on a body line's stroke (smoothed at its own caps), a reversal
END_REACH = 4.0          # ... one short of a reversal no nearer an end than this many scales
ALONE_REACH = 4.0        # ... nor, under a reversal, this near another such turn
TIGHT_SHARE = 0.35       # ... and (its target known) where the target's path turns too, over
TIGHT_TURN = 0.85        # ... chords this share as long by this share of its turn (a corner)
LINE_SIGMA_SHARE = 1 / 3  # a body line's stroke is smoothed at most this share of its shortest bone
LINE_SIGMA_MIN_PX = 2.0   # ... but at least this scale (pixels)
LINE_PLACE_WINDOW = 0.1   # of the stroke's length: a joint is looked for this near its fraction
LINE_PLACE_SHARE = 0.015  # ... and may lie this far from where the stroke passes nearest it
LINE_ROUND_PX = 0.5       # a body line's stroke is smoothed to round a joint's turn by at most this


@dataclass
class Conditioned:
    """A conditioned stroke and what was done to it."""

    points: np.ndarray           # n x 2 pixels
    raw: np.ndarray              # the stroke as given
    sigma_px: float              # smoothing scale used (0: not smoothed)
    jitter_px: float             # estimated jitter of the drawn points
    hooks_px: tuple[float, float]  # length dropped at the start and at the end (0: none)

    def to_dict(self) -> dict:
        return {"raw_px": self.raw.tolist(), "conditioned_px": self.points.tolist(),
                "smooth_sigma_px": self.sigma_px, "jitter_px": self.jitter_px,
                "hook_removed_px": {"start": self.hooks_px[0], "end": self.hooks_px[1]}}


def _dedupe(points: np.ndarray) -> np.ndarray:
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
    return points[keep]


def _cumulative(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _at(points: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc-length positions s (clipped to the stroke)."""
    s = np.clip(s, 0.0, arc[-1])
    return np.stack([np.interp(s, arc, points[:, d]) for d in range(2)], axis=-1)


def estimate_jitter(points: np.ndarray) -> float:
    """Robust jitter estimate (pixels, the standard deviation of a drawn point's offset
    across the stroke), read at a fixed pixel scale: each interior drawn point's distance
    from the quadratic (in arc length) fitted to the drawn points within JITTER_WINDOW_PX of
    it along the stroke on either side (at least its two neighbours on each side where the
    points lie further apart), leaving the point out; each distance over the spread a
    leave-one-out fit gives a point's own deviation (sqrt(1 + h), h its fitted value's
    variance factor), and the median of those over that of a normal deviation's size. A
    smooth curve reads about 0 (its curvature is in the quadratic) however it is sampled;
    hand jitter reads its size whether the pen left a point every 0.5 px (a tablet, Grease
    Pencil) or every 14 px (the estimate once read the two neighbours on each side only, so
    0.3 px of noise a point every 0.5 px, which lengthens the stroke by 11-15%, read
    0.09-0.106 px, under CLEAN_PX, on 8 of 10 such strokes)."""
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n < 5:
        return 0.0
    arc = _cumulative(pts)
    idx = np.arange(2, n - 2)
    # Neighbours within the window on each side (at least 2, at most JITTER_MAX_SIDE).
    back = np.clip(idx - np.searchsorted(arc, arc[idx] - JITTER_WINDOW_PX, "left"),
                   2, JITTER_MAX_SIDE)
    ahead = np.clip(np.searchsorted(arc, arc[idx] + JITTER_WINDOW_PX, "right") - 1 - idx,
                    2, JITTER_MAX_SIDE)
    back, ahead = np.minimum(back, idx), np.minimum(ahead, n - 1 - idx)
    offsets = np.concatenate([np.arange(-JITTER_MAX_SIDE, 0), np.arange(1, JITTER_MAX_SIDE + 1)])
    use = ((offsets[None, :] < 0) & (-offsets[None, :] <= back[:, None])) | \
        ((offsets[None, :] > 0) & (offsets[None, :] <= ahead[:, None]))
    near_idx = np.clip(idx[:, None] + offsets[None, :], 0, n - 1)
    s = np.where(use, arc[near_idx] - arc[idx][:, None], 0.0)      # m x k, centred at s_i
    scale = np.maximum(np.abs(s).max(axis=1, keepdims=True), 1e-9)
    u = s / scale
    w = use.astype(float)
    basis = np.stack([np.ones_like(u), u, u * u], axis=2)       # m x k x 3
    gram = np.einsum("mk,mka,mkb->mab", w, basis, basis) + 1e-9 * np.eye(3)
    near = pts[near_idx]                                        # m x k x 2
    coef = np.linalg.solve(gram, np.einsum("mk,mka,mkd->mad", w, basis, near))
    h = np.linalg.inv(gram)[:, 0, 0]                            # variance of the fit at u = 0
    residual = np.linalg.norm(pts[idx] - coef[:, 0, :], axis=1) / np.sqrt(1.0 + h)
    # The offset across the stroke (along it the arc length takes it up) is normal-like:
    # its size's median is 0.6745 of its standard deviation.
    return float(median(residual) / 0.6745)


def clean_limit(points: np.ndarray) -> float:
    """The jitter (pixels) under which a stroke is kept as drawn: CLEAN_PX where its points
    lie within the estimate's window, rising to 2 x CLEAN_PX where they lie 2 windows or
    more apart (the estimate reads them over their own spacing, where a smooth curve sampled
    that sparsely reads up to about 0.18 px: the frames of a fast kick 8-20 px apart)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return CLEAN_PX
    spacing = float(median(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    return CLEAN_PX * float(np.clip(spacing / JITTER_WINDOW_PX, 1.0, 2.0))


def hook_reach(length: float) -> float:
    """How far from a stroke's end (pixels) a hook's corner may lie: HOOK_SHARE of its length
    or HOOK_REACH_PX, whichever is more, at most HOOK_MAX_SHARE of it. A pen lands or lifts
    with a flick of 5-15 px whatever the stroke's length: 3% alone missed 9-14 px hooks on
    strokes under 450 px (a Bandai hands path 131 px long followed a 12 px hook, 7.6 px off)."""
    return min(max(HOOK_SHARE * length, HOOK_REACH_PX), HOOK_MAX_SHARE * length)


def _near_turns(pts: np.ndarray, arc: np.ndarray, cuts: np.ndarray, corner: np.ndarray,
                inc: np.ndarray) -> np.ndarray:
    """The turn (degrees) at each cut between the chord into it (`inc`) and the chord to the
    first later point 2-4 x HOOK_MIN_PX from it (as far as the cut is from the start, within
    that; 0 where there is none): by distance, not arc length, which a slow pen's jitter
    piles up where it lands and lifts. A hook turns right at its corner; a cut on a
    straight leg sees the stroke go on straight (a reversal of the stroke's own a few px
    further on turned the longer chords: the exact wave_hand_raise stroke lost 15.8 px)."""
    out = np.zeros(len(cuts))
    for i, (cut, at) in enumerate(zip(cuts, corner)):
        after = pts[arc > cut]
        near = min(max(cut, 2 * HOOK_MIN_PX), 4 * HOOK_MIN_PX)
        reach = np.flatnonzero(np.linalg.norm(after - at, axis=1) >= near)
        if len(reach):
            out_chord = after[reach[0]] - at
            norms = np.linalg.norm(inc[i]) * np.linalg.norm(out_chord)
            cosine = float(inc[i] @ out_chord) / max(norms, 1e-12)
            out[i] = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    return out


def end_turn(points: np.ndarray) -> tuple[float, float]:
    """The sharpest corner within the first hook_reach of a polyline's length: its arc
    length from the start and its turn in degrees ((0, 0) when there is no candidate); of
    corners turning within TURN_TIE_DEG of the sharpest, the one farthest from the start
    (every point of a straight flick sees the flick's turn; its corner is its far end). The
    turn is that between the chord from the start to the corner (a fairly straight flick,
    at least HOOK_MIN_PX long) and the chord from the corner over the next 2 x HOOK_SHARE
    of the length (at least 3 x the flick); a corner past HOOK_SHARE turns so right after
    it too, over a chord 4-8 px long (`_near_turns`)."""
    pts = _dedupe(np.asarray(points, dtype=float))
    if len(pts) < 3:
        return 0.0, 0.0
    arc = _cumulative(pts)
    share = HOOK_SHARE * arc[-1]
    cuts = arc[(arc >= HOOK_MIN_PX) & (arc <= hook_reach(float(arc[-1])))]
    if not len(cuts):
        return 0.0, 0.0
    corner = _at(pts, arc, cuts)
    inc = corner - pts[0]

    def turn_over(reach):
        out = _at(pts, arc, cuts + reach) - corner
        norms = np.linalg.norm(inc, axis=1) * np.linalg.norm(out, axis=1)
        cosine = np.einsum("ij,ij->i", inc, out) / np.maximum(norms, 1e-12)
        return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))), norms > 0

    turn, valid = turn_over(np.maximum(2 * share, 3 * cuts))
    valid &= np.linalg.norm(inc, axis=1) >= 0.5 * cuts
    # A corner past HOOK_SHARE (a pen-sized flick on a short stroke) is one where it lies:
    # the stroke turns as sharply within a few px after it. The long chord alone
    # also turns on the straight leg before a reversal of the stroke's own (a LaFAN1 hand
    # drawn out and back, 65 px: its last 12.6 px read as a hook).
    far = cuts > share
    if far.any():
        valid &= ~far | (_near_turns(pts, arc, cuts, corner, inc) > HOOK_ANGLE_DEG)
    if not valid.any():
        return 0.0, 0.0

    def corner_of(turn):
        sharpest = float(np.max(np.where(valid, turn, -np.inf)))
        # Cuts on a straight flick all see its turn: the corner is the one farthest out.
        near = valid & (turn >= sharpest - TURN_TIE_DEG)
        best = int(np.argmax(np.where(near, np.linalg.norm(inc, axis=1), -np.inf)))
        return float(cuts[best]), float(turn[best])

    found = corner_of(turn)
    if found[1] > HOOK_ANGLE_DEG:
        return found
    # A flick straight back, read over twice its own length: the long chord misses it where
    # the stroke itself turns soon after (a kick's foot path turning up 15 px after the
    # start: 52 degrees over 6% of the length, 127 over twice the flick).
    back, _ = turn_over(np.maximum(2 * cuts, 4 * HOOK_MIN_PX))
    back = np.where(back > HOOK_BACK_DEG, back, 0.0)
    flick = corner_of(back)
    return flick if flick[1] > HOOK_BACK_DEG else found


def hook_lengths(points: np.ndarray) -> tuple[float, float]:
    """Arc length of a hook at the start and at the end of a stroke (0: none)."""
    out = []
    for pts in (points, points[::-1]):
        cut, angle = end_turn(pts)
        out.append(cut if angle > HOOK_ANGLE_DEG else 0.0)
    return out[0], out[1]


def hooks_follow(points: np.ndarray, target_px: np.ndarray) -> tuple[bool, bool]:
    """Whether a hook at the start and at the end of a stroke follows the target (a polyline
    in the stroke's direction): the stroke's end lies nearer the target's end than the
    hook's corner does (a pen that traces the target's own reversal), not a flick off it."""
    pts = _dedupe(np.asarray(points, dtype=float))
    target = np.asarray(target_px, dtype=float)
    out = []
    for stroke, tgt in ((pts, target), (pts[::-1], target[::-1])):
        cut = end_turn(stroke)[0]
        corner = _at(stroke, _cumulative(stroke), np.array([cut]))[0]
        out.append(bool(cut > 0 and np.linalg.norm(stroke[0] - tgt[0])
                        < np.linalg.norm(corner - tgt[0])))
    return out[0], out[1]


def drop_hooks(points: np.ndarray, keep: tuple[bool, bool] = (False, False)
               ) -> tuple[np.ndarray, tuple[float, float]]:
    """The stroke without a hook at either end (unless `keep` says to keep that end's), and
    the lengths dropped."""
    start, end = hook_lengths(points)
    start, end = (0.0 if keep[0] else start), (0.0 if keep[1] else end)
    if not start and not end:
        return points, (0.0, 0.0)
    arc = _cumulative(points)
    lo, hi = start, arc[-1] - end
    inner = points[(arc > lo) & (arc < hi)]
    ends = _at(points, arc, np.array([lo, hi]))
    return np.vstack([ends[:1], inner, ends[1:]]), (start, end)


def _local_linear(values: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian-weighted local-linear smoothing of uniformly spaced samples (n x d); sigma in
    samples. Near the ends the window is cut and the line fit keeps the ends unbiased."""
    n = len(values)
    half = int(np.ceil(3 * sigma))
    if half < 1 or n < 3:
        return values.copy()
    m = np.arange(-half, half + 1, dtype=float)
    w = np.exp(-0.5 * (m / sigma) ** 2)
    ones = np.ones(n)

    def conv(x, kernel):  # sum_j kernel(j - i) x_j, zero outside the stroke
        return np.convolve(x, kernel[::-1])[half:half + n]

    s0, s1, s2 = conv(ones, w), conv(ones, w * m), conv(ones, w * m * m)
    det = s0 * s2 - s1 * s1
    out = np.empty_like(values)
    for d in range(values.shape[1]):
        t0, t1 = conv(values[:, d], w), conv(values[:, d], w * m)
        out[:, d] = np.where(det > 1e-12, (s2 * t0 - s1 * t1) / np.where(det > 1e-12, det, 1),
                             t0 / s0)
    return out


def _path_turn_near(path: np.ndarray, point: np.ndarray, reach_px: float) -> float:
    """The sharpest turn (degrees) of a polyline within 2 x reach_px (along it) of its place
    nearest `point`, read between chords reach_px back and ahead (as `_corners` reads a
    stroke's)."""
    pts = _dedupe(np.asarray(path, dtype=float))
    arc = _cumulative(pts)
    if len(pts) < 2 or arc[-1] <= 2 * reach_px:
        return 0.0
    step = max(reach_px / 8.0, arc[-1] / MAX_POINTS)
    dense = _at(pts, arc, np.arange(0.0, arc[-1] + 0.5 * step, step))
    near = int(np.argmin(np.linalg.norm(dense - point, axis=1)))
    reach = max(int(round(reach_px / step)), 1)
    idx = np.arange(max(near - 2 * reach, reach), min(near + 2 * reach, len(dense) - reach - 1) + 1)
    if len(idx) == 0:
        return 0.0
    inc = dense[idx] - dense[idx - reach]
    out = dense[idx + reach] - dense[idx]
    norms = np.linalg.norm(inc, axis=1) * np.linalg.norm(out, axis=1)
    cosine = np.einsum("ij,ij->i", inc, out) / np.maximum(norms, 1e-12)
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))).max())


def _corners(samples: np.ndarray, sigma: float, corner_deg: float = CORNER_DEG,
             target_px: np.ndarray | None = None) -> list[int]:
    """Sharp turns of a stroke resampled at unit spacing (sigma in samples): where the chords
    CORNER_REACH x sigma back and ahead (on the stroke lightly smoothed, to read directions
    through the jitter) turn by more than `corner_deg`, the sharpest first, one per reach.
    With `target_px` (the matched target's path), a turn short of a reversal counts only
    where that path turns by more than `corner_deg` itself near the turn's place."""
    n = len(samples)
    reach = max(int(round(CORNER_REACH * sigma)), 2)
    if n < 2 * reach + 3:
        return []
    light = _local_linear(samples, 0.5 * sigma)
    idx = np.arange(reach, n - reach)
    inc = light[idx] - light[idx - reach]
    out = light[idx + reach] - light[idx]
    norms = np.linalg.norm(inc, axis=1) * np.linalg.norm(out, axis=1)
    cosine = np.einsum("ij,ij->i", inc, out) / np.maximum(norms, 1e-12)
    turn = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
    taken = np.zeros(n, dtype=bool)
    found = {}
    for k in np.argsort(-turn, kind="stable"):
        if turn[k] <= corner_deg:
            break
        j = int(idx[k])
        if not taken[max(0, j - reach):j + reach + 1].any():
            taken[j] = True
            found[j] = float(turn[k])
    # A turn under a reversal is a corner only away from the stroke's ends (END_REACH x
    # sigma: a stretch shorter fitted on its own would be the few drawn points there and
    # their jitter) and from other turns (ALONE_REACH x sigma: two turns that near are a
    # round bend read twice, a fast hand's 120-degree U-turn 60 degrees at either side of
    # it, which a path's frames follow smoothed across).
    alone = max(int(np.ceil(ALONE_REACH * sigma)), reach)
    margin = int(np.ceil(END_REACH * sigma))
    # ... and, with the target's path, only where that path turns as sharply there itself
    # (a fast path's frames round a corner its frames do not draw: a corner kept there is
    # one the edit cannot meet; smoothed across, as for a turn under CORNER_DEG, it can).
    keys = sorted(found)
    spacing = float(np.linalg.norm(np.diff(samples, axis=0), axis=1).mean())
    return [j for j in keys if found[j] > LINE_CORNER_DEG
            or (margin <= j < n - margin
                and not any(0 < abs(i - j) <= alone for i in keys)
                and (target_px is None or _target_corner(target_px, samples[j],
                                                         reach * spacing, corner_deg)))]


def _target_corner(path: np.ndarray, point: np.ndarray, reach_px: float,
                   corner_deg: float) -> bool:
    """Whether a target's path has a corner near `point`: it turns by more than corner_deg
    over chords reach_px long, and over chords TIGHT_SHARE as long by TIGHT_TURN of that
    still (a corner turns as much however short the chords; a round bend the frames draw
    turns less the shorter they are: a LaFAN1 head's U-turn 91 degrees over 7 px chords,
    65 over 2.5 px; a Bandai kick's 82 and 83)."""
    full = _path_turn_near(path, point, reach_px)
    return full > corner_deg and \
        _path_turn_near(path, point, TIGHT_SHARE * reach_px) >= TIGHT_TURN * full


def _smooth_between_corners(samples: np.ndarray, sigma: np.ndarray,
                            corner_deg: float = CORNER_DEG,
                            target_px: np.ndarray | None = None) -> np.ndarray:
    """Local-linear smoothing (sigma in samples, per sample) of each stretch between sharp
    turns on its own, so a turn keeps its tip (smoothing across it would round it off,
    shortening the stroke); each turn's point is the mean of the two stretches' fitted ends.
    Turns are read at the smallest scale."""
    cuts = _corners(samples, float(np.min(sigma)), corner_deg, target_px)
    bounds = [0, *cuts, len(samples) - 1]
    out = samples.copy()
    tips: dict[int, list[np.ndarray]] = {}
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        piece = _varying_local_linear(samples[lo:hi + 1], sigma[lo:hi + 1])
        out[lo:hi + 1] = piece
        tips.setdefault(lo, []).append(piece[0])
        tips.setdefault(hi, []).append(piece[-1])
    for j in cuts:
        out[j] = np.mean(tips[j], axis=0)
    return out


def _varying_local_linear(values: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Local-linear smoothing whose scale varies along the samples: each sample blends the
    fits at the two neighbouring scales of a grid a factor sqrt(2) apart (in log scale), so
    a line stays a line and a sample's kernel is its own scale."""
    lo, hi = float(np.min(sigma)), float(np.max(sigma))
    if hi - lo <= 1e-9 * max(hi, 1.0):
        return _local_linear(values, lo)
    steps = int(np.ceil(np.log(hi / lo) / np.log(np.sqrt(2.0))))
    grid = lo * (hi / lo) ** (np.arange(steps + 1) / steps)
    fits = np.stack([_local_linear(values, g) for g in grid])
    pos = np.interp(np.log(sigma), np.log(grid), np.arange(len(grid)))
    k = np.minimum(np.floor(pos).astype(int), len(grid) - 2)
    w = (pos - k)[:, None]
    rows = np.arange(len(values))
    return (1.0 - w) * fits[k, rows] + w * fits[k + 1, rows]


def condition_stroke(stroke: np.ndarray, smooth_px: float = DEFAULT_SMOOTH_PX,
                     hooks: bool = True, keep: tuple[bool, bool] = (False, False),
                     max_sigma_px: float = np.inf,
                     sigma_cap: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
                     jitter_px: float | None = None,
                     target_px: np.ndarray | None = None) -> Conditioned:
    """Condition a drawn stroke (n x 2 pixels): drop repeats and hooks (not at an end
    `keep` names: where the matched target turns as sharply itself), remove jitter at a
    scale of at most `max_sigma_px`, and along the stroke at most `sigma_cap` of each
    sample's arc-length fraction on the stroke its hooks left (px; `sigma_cap(points,
    fractions)`, a body line's: `line_sigma_caps`). `sigma_px` reports
    the largest scale used. `jitter_px`: the same stroke's estimate_jitter, already read
    (a stroke conditioned again for its target need not be read twice). `target_px`: the
    matched target's path (frames on screen): a turn short of a reversal is kept as a corner
    only where that path turns as sharply near it (without it, wherever `_corners` finds one)."""
    raw = np.asarray(stroke, dtype=float).reshape(-1, 2)
    pts = _dedupe(raw)
    if len(pts) < 2:
        return Conditioned(pts.copy(), raw, 0.0, 0.0, (0.0, 0.0))
    jitter = estimate_jitter(pts) if jitter_px is None else jitter_px
    drawn = jitter >= clean_limit(pts)
    hook = (0.0, 0.0)
    if hooks:
        pts, hook = drop_hooks(pts, keep)
    arc = _cumulative(pts)
    total = float(arc[-1])
    sigma = 0.0
    if smooth_px > 0 and drawn and total > 0:
        spacing = float(median(np.diff(arc)))
        sigma = min(max(smooth_px, spacing), total / 20.0, max_sigma_px)
        step = max(RESAMPLE_PX, total / MAX_POINTS)
        count = max(int(np.ceil(total / step)) + 1, 16)
        samples = _at(pts, arc, np.linspace(0.0, total, count))
        scale = np.full(count, sigma)
        if sigma_cap is not None:
            scale = np.minimum(scale, sigma_cap(pts, np.linspace(0.0, 1.0, count)))
        pts = _smooth_between_corners(samples, scale / (total / (count - 1)),
                                      CORNER_DEG if sigma_cap is None else LINE_CORNER_DEG,
                                      target_px)
        pts = _dedupe(pts)
        sigma = float(scale.max())
    return Conditioned(pts, raw, float(sigma), jitter, hook)


def line_joint_sigmas(px: np.ndarray) -> np.ndarray:
    """Per joint of a body line, the largest smoothing scale at its place on the stroke
    (pixels): LINE_SIGMA_SHARE of its shorter bone, at most what rounds its turn off by
    LINE_ROUND_PX, at least LINE_SIGMA_MIN_PX (see line_sigma_caps)."""
    line = np.asarray(px, dtype=float)
    v = np.diff(line, axis=0)
    bones = np.linalg.norm(v, axis=1)
    if len(bones) < 1:
        return np.full(len(line), np.inf)
    shorter = np.minimum(np.concatenate([[bones[0]], bones]), np.concatenate([bones, [bones[-1]]]))
    unit = v / np.maximum(bones, 1e-12)[:, None]
    cos = np.clip(np.einsum("ij,ij->i", unit[:-1], unit[1:]), -1.0, 1.0)
    half_turn = np.concatenate([[0.0], 0.5 * np.arccos(cos), [0.0]])   # ends do not turn
    rounding = LINE_ROUND_PX / np.maximum(0.8 * np.tan(np.minimum(half_turn, 1.5)), 1e-9)
    return np.maximum(np.minimum(LINE_SIGMA_SHARE * shorter, rounding), LINE_SIGMA_MIN_PX)


def line_sigma_caps(px: np.ndarray, reverse: bool = False
                    ) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The largest smoothing scale along a body line's stroke (pixels, at arc-length
    fractions of a stroke drawn over the line, from its last joint when `reverse`): at each
    joint, placed where the stroke passes nearest it within LINE_PLACE_WINDOW of its
    arc-length fraction, its line_joint_sigmas scale (a local-linear fit cuts a corner
    turning by theta by about 0.8 sigma tan(theta / 2)); away from the joint, growing by a
    third of the distance (a kernel that narrow does not reach the corner) past
    LINE_PLACE_SHARE of the stroke's length (how far the joint may lie from that place).
    Along a bone, far from both its joints, the stroke is a straight line drawn by hand and
    is smoothed at the stroke's own scale."""
    line = np.asarray(px, dtype=float)
    bones = np.linalg.norm(np.diff(line, axis=0), axis=1)
    if len(bones) < 1 or bones.sum() <= 0:
        return lambda points, u: np.full(len(u), np.inf)
    fractions = np.concatenate([[0.0], np.cumsum(bones)]) / bones.sum()
    if reverse:
        fractions = 1.0 - fractions
    at_joint = line_joint_sigmas(line)

    def cap(points: np.ndarray, u: np.ndarray) -> np.ndarray:
        arc = _cumulative(points)
        length = float(arc[-1])
        grid = np.linspace(0.0, 1.0, max(int(length), 2) + 1)
        dense = _at(points, arc, grid * length)
        places = []
        for joint, f in zip(line, fractions):
            near = np.abs(grid - f) <= LINE_PLACE_WINDOW
            dist = np.where(near, np.linalg.norm(dense - joint, axis=1), np.inf)
            places.append(grid[int(np.argmin(dist))])
        away = np.abs(np.asarray(u, dtype=float)[:, None] - np.array(places)[None, :]) * length
        grown = (away - LINE_PLACE_SHARE * length) / 3.0
        return np.maximum(at_joint[None, :], grown).min(axis=1)

    return cap
