"""Target choice (paper Eq. 11), stroke correspondence (Sec. 6.1) and shape distances.

Correspondence gives each target vertex a parameter s in [0, 1] along the (conditioned)
stroke. `arc_length` is the paper's: s is the vertex's own arc-length parameter u on the
target. `timing` (the default) starts from the same u, so every frame keeps its normalised
place along the path, and, on a hand-drawn stroke (one conditioning smoothed), lets each
vertex slide to the nearest stroke point within TIMING_SLACK of it (the along-path error a
hand and the smoothing leave: a stroke is never quite the path's length, and a hips path
held by planted feet cannot take the difference as a push along the walk; an exact polyline
keeps its plain arc-length points); the slides are smoothed over the vertices (a Whittaker
smoother whose cut-off is a tenth of the target, at least 4 vertices), pinned to 0 at both
ends, and s is made monotone; the frame nearest a sharp turn of the stroke goes onto its
tip where that moves it by at most SNAP_SHARE (an exact polyline's too: a redrawn path's
frames do not keep their arc-length places, so its tip would fall between two frames'
places, both cutting it: a 400-frame LaFAN1 hand path's hairpin read 3.6 px). The slack
is small because what it slides is timing: the figure `timing_shift` measures (issue 10:
at most 2% of the path's length).
"""

from __future__ import annotations

import numpy as np

from ..quantiles import median
from .curves import farthest_distance, nearest_distances, solve_banded_spd

CORRESPONDENCES = ("timing", "arc_length")
TIMING_SLACK = 0.006     # of the stroke's length: how far a vertex may slide along it
SLIDE_SAMPLES = 31       # candidate stroke points searched per vertex
CORNER_DEG = 90.0        # a stroke turn this sharp gets the nearest frame on its tip
END_GAP = 0.02           # of the length: a shorter gap at an end is left to the slide
MEET_SHARE = 0.2         # ... and meets it nearer than this share of the ends' distance
END_OFF_PX = 1.0         # ... the end left over lying at least this far off the other (px)
WOBBLE_SHARE = 0.5       # or nearer than this share, a hand's end wobbling off the path ...
WOBBLE_PX = 4.0          # ... where the end left over lies at least this far off the other (px)
WOBBLE_JITTER_PX = 0.4   # ... on a stroke whose jitter reads at least this (px: a hand's)
END_SHARE = 0.1          # of the length: how far a stroke may run past or stop short of an end
TIMING_FLOOR_PX = 100.0  # the timing figure measures shorter paths against this length (px)
SNAP_SAMPLES = 20000     # at most this many places along a stroke are looked at for turns
SNAP_SHARE = 0.014       # of the stroke's length (at least TIMING_FLOOR_PX): how far a frame
#                          may be moved onto a sharp turn (2% of timing less TIMING_SLACK)
STILL_SHARE = 0.1        # of the stroke's length: a shorter path barely moves (spread_still)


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
    in reverse: five evenly spaced arc-length samples of each, both stroke directions. A
    path that barely moves (spread_still) has no direction of its own to match: its stroke
    is taken as drawn, in time order."""
    params = np.linspace(0.0, 1.0, samples)
    target = sample_at(target_px, params)
    forward = sample_at(stroke_px, params)
    backward = forward[::-1]
    cost_fwd = float(np.linalg.norm(target - forward))
    cost_bwd = float(np.linalg.norm(target - backward))
    if spread_still(target_px, np.asarray(stroke_px, dtype=float)) is not None:
        return cost_fwd, False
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
                              method: str = "timing", slack: float = TIMING_SLACK,
                              wobble: bool = True) -> np.ndarray:
    """Each target vertex's parameter along the stroke (drawn in its own direction when
    `reverse`), by `method` (see the module docstring); `slack` is how far (of the stroke's
    length) `timing` may slide a vertex; `wobble`: see register_ends."""
    u = arc_parameters(target_px)
    stroke = np.asarray(stroke_px, dtype=float)
    if reverse:
        stroke = stroke[::-1]
    spread = spread_still(target_px, stroke)
    if spread is not None:
        return spread
    if method == "arc_length" or len(u) < 3:
        return u
    total = float(np.sum(np.linalg.norm(np.diff(stroke, axis=0), axis=1)))
    most = SNAP_SHARE * max(total, TIMING_FLOOR_PX) / max(total, 1e-12)
    if slack <= 0:  # an exact polyline: arc length, but a sharp turn still gets its frame
        return snap_to_corners(u, stroke, most=most)
    u_b, u_e, s_b, s_e = register_ends(target_px, stroke, wobble=wobble)
    # Frames the stroke covers keep their place along the part of the stroke that meets
    # the target; frames past a stroke that stops short sit at its end (see covered_frames).
    base = s_b + (s_e - s_b) * np.clip((u - u_b) / max(u_e - u_b, 1e-9), 0.0, 1.0)
    offsets = np.linspace(-slack, slack, SLIDE_SAMPLES)
    cand = np.clip(base[:, None] + offsets[None, :], s_b, s_e)
    pts = sample_at(stroke, cand.ravel()).reshape(len(u), SLIDE_SAMPLES, 2)
    dist = np.linalg.norm(pts - np.asarray(target_px, dtype=float)[:, None, :], axis=2)
    # Ties (a straight stretch) go to the smallest slide.
    dist += 1e-9 * np.abs(offsets)[None, :]
    slide = cand[np.arange(len(u)), np.argmin(dist, axis=1)] - base
    slide = whittaker(slide, max(4.0, 0.1 * len(u)), pinned=True)
    s = np.clip(base + np.clip(slide, -slack, slack), s_b, s_e)
    s[0], s[-1] = base[0], base[-1]
    return snap_to_corners(np.maximum.accumulate(s), stroke, most=most)


def spread_still(target_px: np.ndarray, stroke: np.ndarray) -> np.ndarray | None:
    """For a path that barely moves (shorter than STILL_SHARE of its stroke: a planted foot
    drawn out and back), whose vertices' arc-length places are its jitter and which has no
    timing to keep: parameters (the stroke in the path's direction) spread evenly in time
    along the stroke, the vertex nearest each sharp turn on its tip (snap_to_corners, by
    under half a spacing) and the others between spread evenly again; None for any other
    path (either correspondence). A planted CMU foot's 7 frames drawn out and back 39 px
    sat at their 2 px path's places: the stroke's tip fell between two frames, 12 px from
    both."""
    target = np.asarray(target_px, dtype=float)
    n = len(target)
    if n < 3 or len(stroke) < 2 or polyline_length(target) >= STILL_SHARE * polyline_length(stroke):
        return None
    even = np.linspace(0.0, 1.0, n)
    snapped = snap_to_corners(even, np.asarray(stroke, dtype=float))
    # a sorted set, not np.union1d: numpy 2.x's loads numpy.ma (10-30 ms; see quantiles.py)
    anchors = np.array(sorted({0, n - 1, *np.flatnonzero(snapped != even).tolist()}))
    return np.interp(np.arange(n), anchors, snapped[anchors])


def timing_shift(before_px: np.ndarray, after_px: np.ndarray, full: np.ndarray,
                 stroke: np.ndarray | None = None,
                 ends: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0),
                 covered: np.ndarray | None = None, ease: np.ndarray | None = None
                 ) -> tuple[float, float]:
    """How far a path's frames moved along it (issue 10's timing figure): the largest change
    of a frame's normalised place along the path, over the frames the stroke asks for in
    full, and apart over the eased range ends (where the edit blends back to the input).

    With the `stroke` the edit followed (in the path's direction, `ends` its registration:
    register_ends), a frame's place on the edited path is where it lies along the stroke
    (the stroke parameter of its nearest point, looked for within PLACE_WINDOW of where its
    input place asks it to be), against its input place (arc length from the range's first
    frame over the path's length), both over the part of path and stroke that meet; frames
    the stroke does not reach (`covered` false) are not measured. An eased frame (its `ease`
    weight w under 1) is asked w of the way from its input point to its stroke point, so its
    place is asked w of the way from where its input point lies along the stroke.
    Without a stroke, both places are arc length along the chords between frames. Chords
    are a poor ruler for an edited path: frames within a pixel of their stroke points on a
    slow stretch add chord length of their own (a 61-frame arm path read 1.85% for frames
    placed within 0.6%), and the eased ends add the bridge between path and stroke (a
    9-frame hips path whose full frames sit on their stroke places read 2.2%).
    Paths shorter than TIMING_FLOOR_PX are measured against that length: on a 1.6 px path
    a 0.3 px shift, a fifth of a pixel of jitter, is no change of timing."""
    full = np.asarray(full, dtype=bool)
    before = np.asarray(before_px, dtype=float)
    after = np.asarray(after_px, dtype=float)
    if stroke is None:
        shift = np.abs(arc_parameters(after) - arc_parameters(before))
        lengths = [polyline_length(before), polyline_length(after)]
        shift = shift * max(lengths) / max(*lengths, TIMING_FLOOR_PX)
        measured = np.ones(len(before), dtype=bool)
    else:
        u_b, u_e, s_b, s_e = ends
        asked = (arc_parameters(before) - u_b) / max(u_e - u_b, 1e-12)
        expected = s_b + (s_e - s_b) * np.clip(asked, 0.0, 1.0)
        if ease is not None:  # eased frames: asked part of the way from the input frame
            w = np.clip(np.asarray(ease, dtype=float), 0.0, 1.0)
            expected = (1.0 - w) * stroke_places(stroke, before, expected) + w * expected
        placed = stroke_places(stroke, after, expected)
        part = (s_e - s_b) * polyline_length(np.asarray(stroke, dtype=float))
        shift = np.abs(placed - expected) * polyline_length(np.asarray(stroke, dtype=float)) \
            / max(part, TIMING_FLOOR_PX)
        measured = np.ones(len(before), dtype=bool) if covered is None \
            else np.asarray(covered, dtype=bool)
    return (float(shift[full & measured].max(initial=0.0)),
            float(shift[~full & measured].max(initial=0.0)))


PLACE_WINDOW = 0.1  # of the stroke's length: where a frame's place on the stroke is looked for
PLACE_TIE_PX = 3.0  # stretches passing this much farther than the nearest are as near (the
#                     gate's 3 px: a frame that near two stretches, at a crossing, meets both)
PLACE_CHUNK = 1 << 14  # points x stretches looked at in one numpy pass (cache, not results)
PLACE_SPACING_PX = 1.0  # the stroke's segments cut this fine for its stretches (the
#                         conditioned stroke's own spacing: conditioning.RESAMPLE_PX)


def stroke_places(stroke: np.ndarray, points: np.ndarray, expected: np.ndarray,
                  window: float = PLACE_WINDOW) -> np.ndarray:
    """Each point's place along a polyline (the arc-length parameter of its nearest point
    there; of stretches passing within PLACE_TIE_PX as near, the one nearest `expected`), looked
    for within `window` of its `expected` parameter (a looping path passes the same spot
    twice)."""
    dense = densify(np.asarray(stroke, dtype=float), PLACE_SPACING_PX)
    u = arc_parameters(dense)
    points = np.asarray(points, dtype=float)
    expected = np.asarray(expected, dtype=float)
    lo = np.maximum(np.searchsorted(u, expected - window) - 1, 0)
    hi = np.minimum(np.searchsorted(u, expected + window) + 1, len(u))
    count = hi - 1 - lo                          # each point's stretches of the stroke
    out = np.clip(expected, 0.0, 1.0)            # (none: the expected place itself)
    width = int(count.max(initial=0))
    if width <= 0:
        return out
    chunk = max(1, PLACE_CHUNK // width)
    xs, ys = dense[:, 0].copy(), dense[:, 1].copy()
    for start in range(0, len(points), chunk):   # all points at once, a chunk at a time
        rows = slice(start, start + chunk)
        idx = np.minimum(lo[rows, None] + np.arange(width), len(u) - 2)
        inside = np.arange(width) < count[rows, None]
        ax, ay = xs[idx], ys[idx]
        dx, dy = xs[idx + 1] - ax, ys[idx + 1] - ay
        px, py = points[rows, 0, None], points[rows, 1, None]
        t = np.clip(((px - ax) * dx + (py - ay) * dy)
                    / np.maximum(dx * dx + dy * dy, 1e-24), 0.0, 1.0)
        ex, ey = ax + t * dx - px, ay + t * dy - py
        near = np.where(inside, np.sqrt(ex * ex + ey * ey), np.inf)
        at = u[idx] + t * (u[idx + 1] - u[idx])
        # Of the nearest points of the stroke's stretches (local minima of the distance),
        # those within PLACE_TIE_PX of the nearest: the one nearest the expected place (a
        # point off a sharp turn's tip or on a crossing is about as near to both stretches).
        edge = np.full((len(near), 1), np.inf)
        padded = np.concatenate([edge, near, edge], axis=1)
        local = (near <= padded[:, :-2]) & (near <= padded[:, 2:])
        tied = local & (near <= near.min(axis=1, keepdims=True) + PLACE_TIE_PX)
        cost = np.where(tied, np.abs(at - expected[rows, None]), np.inf)
        pick = at[np.arange(len(at)), np.argmin(cost, axis=1)]
        out[rows] = np.where(count[rows] > 0, pick, out[rows])
    return out


def polyline_length(points: np.ndarray) -> float:
    """The length of a polyline (n x d)."""
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def turn_deg(points: np.ndarray, total: float, at: np.ndarray, chord: float) -> np.ndarray:
    """A polyline's turn (degrees) at arc lengths `at` (its length is `total`), between the
    chords `chord` long before and after each."""
    a, b, c = (sample_at(points, np.clip(x / total, 0.0, 1.0))
               for x in (at - chord, at, at + chord))
    inc, out = b - a, c - b
    cos = np.einsum("ij,ij->i", inc, out) / np.maximum(
        np.linalg.norm(inc, axis=1) * np.linalg.norm(out, axis=1), 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def snap_to_corners(params: np.ndarray, stroke: np.ndarray, turn_deg: float = CORNER_DEG,
                    most: float = np.inf) -> np.ndarray:
    """Monotone parameters with the one nearest each sharp turn of the stroke moved onto it
    (by under half a vertex's spacing and at most `most`: a frame of a short range pushed
    along the path onto a turn is a change of timing), so that a fast path meets the
    stroke's turn with a frame instead of cutting it. A turn: over +- twice the median
    vertex spacing along the stroke, the direction changes by more than `turn_deg`, at its
    local maximum."""
    out = params.copy()
    total = float(np.sum(np.linalg.norm(np.diff(stroke, axis=0), axis=1)))
    step = float(median(np.diff(params))) if len(params) > 1 else 0.0
    if not np.isfinite(total) or total <= 0 or step <= 0 or len(params) < 3:
        return out
    reach = 2.0 * step
    # a sample per pixel of the stroke, at most SNAP_SAMPLES (an absurd stroke millions of
    # pixels long is looked at no closer than a 20000-px one)
    grid = np.linspace(0.0, 1.0, int(min(max(total, 16.0), SNAP_SAMPLES)) + 1)
    mid = grid[(grid > params[0] + reach) & (grid < params[-1] - reach)]
    if not len(mid):
        return out
    a, b, c = (sample_at(stroke, x) for x in (mid - reach, mid, mid + reach))
    inc, away = b - a, c - b
    norms = np.linalg.norm(inc, axis=1) * np.linalg.norm(away, axis=1)
    turn = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", inc, away)
                                        / np.maximum(norms, 1e-12), -1.0, 1.0)))
    sharp = (turn > turn_deg) & (turn >= _local_max(turn))
    for found in mid[sharp]:
        corner = _apex(stroke, found, reach)
        i = int(np.argmin(np.abs(out - corner)))
        if 0 < i < len(out) - 1 and out[i - 1] <= corner <= out[i + 1] \
                and abs(corner - out[i]) <= most:
            out[i] = corner
    return out


def _apex(stroke: np.ndarray, at: float, reach: float) -> float:
    """The tip of a sharp turn found at parameter `at` over chords `reach` long: the stroke
    point within +-reach farthest from the line between the chords' ends (the turn test's
    own maximum lies off the tip of a hairpin shorter than its chords)."""
    params = np.linspace(max(at - reach, 0.0), min(at + reach, 1.0), 81)
    pts = sample_at(stroke, params)
    chord = pts[-1] - pts[0]
    length = float(np.linalg.norm(chord))
    if length <= 1e-9:
        dist = np.linalg.norm(pts - pts[0], axis=1)
    else:
        rel = pts - pts[0]
        dist = np.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / length
    return float(params[int(np.argmax(dist))])


def _local_max(values: np.ndarray, half: int = 8) -> np.ndarray:
    """Each sample's largest value within +-half samples."""
    padded = np.pad(values, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return windows.max(axis=1)


def register_ends(target_px: np.ndarray, stroke_px: np.ndarray, share: float = END_SHARE,
                  least: float = END_GAP, wobble: bool = True
                  ) -> tuple[float, float, float, float]:
    """Where a hand-drawn stroke and a target meet at their ends: (u_b, u_e) on the target
    and (s_b, s_e) on the stroke (arc-length parameters, stroke in the target's direction).
    A stroke that runs past the target's end ends there at s_e, the stroke point within the
    last `share` of the stroke nearest the target's end; one that stops short ends at u_e,
    the target point within the last `share` of the target nearest the stroke's end (the
    same at the start), where they meet: nearer than MEET_SHARE of the distance between
    the two ends, inside the window, the end left over lying off the other curve (not
    meeting it by the same test, nor lying within END_OFF_PX of it: a hand's jitter, where
    the two ends already meet, is no gap, and a hips path looping back near its end passed
    0.1 px from a stroke ending 0.8 px from the path's end, which read 8.5% short), or, a
    hand's end wobbling off the path, nearer than WOBBLE_SHARE of it where the end left
    over lies more than WOBBLE_PX off the other curve (a fast pen's end 2.5 px off a path
    it stopped 10 px short of did not meet it within the fifth, 2 px; not with `wobble`
    false: a stroke whose jitter reads under WOBBLE_JITTER_PX, a vector tool's bezier, whose
    end is as drawn); where both read so, the closer meeting. Gaps under
    `least` of the length are no gap: a stroke drawn offset from a sloped end reads as a
    gap of about 1-1.5%, and 2% is the timing the issue keeps."""
    target = np.asarray(target_px, dtype=float)
    stroke = np.asarray(stroke_px, dtype=float)
    cand = np.linspace(0.0, share, 201)
    out = []
    for flip in (False, True):
        tgt, stk = (target[::-1], stroke[::-1]) if flip else (target, stroke)
        apart = float(np.linalg.norm(stk[0] - tgt[0]))
        gaps, meets = [], []
        for curve, point, other in ((stk, tgt[0], tgt), (tgt, stk[0], stk)):
            dist = np.linalg.norm(sample_at(curve, cand) - point, axis=1)
            k = int(np.argmin(dist))
            # They meet there: much nearer than the ends are apart, inside the window, and
            # the end left over does not meet the other curve so (a looping path that
            # passes the stroke's end again is not a stroke that stops short).
            inside = 0 < k < len(cand) - 1
            left = curve_distances(curve[:1], other)[0] if inside else 0.0
            met = inside and dist[k] <= MEET_SHARE * apart \
                and left > max(MEET_SHARE * apart, END_OFF_PX)
            # A hand's end wobbling a few pixels off the path: a looser meeting, where
            # the end left over lies clearly off the other curve.
            met = met or (wobble and inside and dist[k] <= WOBBLE_SHARE * apart
                          and left > max(MEET_SHARE * apart, WOBBLE_PX))
            gaps.append(float(cand[k]) if met and cand[k] > least else 0.0)
            meets.append(float(dist[k]))
        s, u = gaps
        # The stroke runs past, or stops short: where both read so, the closer meeting.
        s, u = (s, 0.0) if s and (not u or meets[0] <= meets[1]) else (0.0, u)
        out.append((s, u))
    (s_b, u_b), (s_e, u_e) = out
    return u_b, 1.0 - u_e, s_b, 1.0 - s_e


def covered_vertices(target_px: np.ndarray, stroke_px: np.ndarray, reverse: bool,
                     method: str = "timing", slack: float = TIMING_SLACK,
                     wobble: bool = True) -> np.ndarray:
    """Which target vertices the stroke reaches (all, but with `timing` on a hand-drawn
    stroke that stops short of an end: not the vertices past its end; see register_ends)."""
    u = arc_parameters(target_px)
    stroke = np.asarray(stroke_px, dtype=float)
    if method == "arc_length" or len(u) < 3 or slack <= 0 \
            or spread_still(target_px, stroke) is not None:
        return np.ones(len(u), dtype=bool)
    u_b, u_e, _, _ = register_ends(target_px, stroke[::-1] if reverse else stroke,
                                   wobble=wobble)
    return (u >= u_b - 1e-12) & (u <= u_e + 1e-12)


def stroke_points(target_px: np.ndarray, oriented_stroke: np.ndarray, params: np.ndarray,
                  covered: np.ndarray) -> np.ndarray:
    """Each vertex's stroke point: on the stroke at its parameter where covered; past a
    stroke that stops short, the vertex moved as the last covered vertex moved (the path
    beyond keeps its shape and joins the stroke's end)."""
    target = np.asarray(target_px, dtype=float)
    points = sample_at(oriented_stroke, params)
    idx = np.flatnonzero(covered)
    if len(idx) == 0 or len(idx) == len(target):
        return points
    first, last = int(idx[0]), int(idx[-1])
    points[:first] = target[:first] + (points[first] - target[first])
    points[last + 1:] = target[last + 1:] + (points[last] - target[last])
    return points


def whittaker(values: np.ndarray, period: float, pinned: bool = False) -> np.ndarray:
    """Whittaker smoothing (second differences) of a sequence, cutting off wiggles shorter
    than about `period` samples; `pinned` holds both end values."""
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
    return solve_banded_spd(ab, weight * np.asarray(values, dtype=float))


def densify(polyline: np.ndarray, spacing: float = 0.25, most: int = 20000) -> np.ndarray:
    """Points along a polyline at about `spacing` (at most `most` of them), vertices kept."""
    pts = np.asarray(polyline, dtype=float)
    if len(pts) < 2:
        return pts.copy()
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    total = float(seg.sum())
    step = max(spacing, total / most)
    k = np.maximum(1, np.ceil(seg / step).astype(int))   # points per segment, its end kept
    which = np.repeat(np.arange(len(seg)), k)
    t = (np.arange(len(which)) - np.repeat(np.cumsum(k) - k, k) + 1) / k[which]
    a = pts[:-1][which]
    return np.vstack([pts[:1], a + t[:, None] * (pts[1:][which] - a)])


def curve_distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point to a polyline (to a dense sampling of it: within 0.01 px)."""
    return nearest_distances(np.asarray(points, dtype=float), densify(polyline))


def shape_distances(curves_a: list[np.ndarray], curve_b: np.ndarray) -> dict:
    """Symmetric Hausdorff distance between a curve (given as one or more polylines that
    may each represent it: b's points take the nearest; a's own farthest point is read on
    the representation that lies nearer b) and polyline b, and the mean distance of the
    first polyline's vertices to b (all in the same units), and apart the farthest of b's
    points from the curve (`b_to_a`: how much of b it covers). A path's representations (its
    frames' chords, a spline through them) share its frame points, so every frame counts
    either way; they differ only between frames, where a fast path's chord cuts a turn
    the motion and a stroke drawn from it follow."""
    b = np.asarray(curve_b, dtype=float)
    first = np.asarray(curves_a[0], dtype=float)
    dense_b = densify(b)
    dense_a = [densify(np.asarray(c, dtype=float)) for c in curves_a]
    a_to_b = farthest_distance(dense_a[0], [dense_b])
    b_to_a = farthest_distance(dense_b, dense_a)
    if a_to_b > b_to_a:  # only then can another reading change the figure
        a_to_b = min([a_to_b] + [farthest_distance(a, [dense_b]) for a in dense_a[1:]])
    return {"hausdorff": float(max(a_to_b, b_to_a)),
            "mean": float(curve_distances(first, b).mean()), "b_to_a": float(b_to_a)}
