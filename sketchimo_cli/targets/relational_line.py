"""Relational line (paper Sec. 4.4): a joint set at t_c, its change carried over the range.

A line of three or more joints is a polyline whose inner joints are its corners, and the
lengths between joints are free (they are not bones): a stroke drawn over it is read by its
shape (shape_goals), each inner joint at the stroke's corner for it, not at its arc-length
fraction, which slides a joint that did not move (the head between two hands that turned)
along the stroke. Two-joint lines keep the paper's arc-length ends."""

from __future__ import annotations

import numpy as np

from ..sketch.matching import arc_parameters, polyline_length, sample_at, turn_deg
from ..sketch.selection import selection_joints
from ..solve.displacement import EASE_MAX_S, ease_in_out
from .base import TargetDefinition, TargetKind, shown_at_tc

CORNER_DEG = 30.0
"""A stroke turning more sharply than this (between chords half the shorter stretch next to
a joint long) has a corner there: an inner joint of the line goes on it."""
TIP_FIT_TRIM = 0.25
"""Of each stretch of the stroke between two joints: left out at both ends of the straight
line fitted to it to find a corner's tip (where a hand and the smoothing round it off)."""
TIP_FIT_MIN_PX = 8.0
"""A stretch shorter than this (pixels) is too short to say which way it runs."""
TIP_PARALLEL_DEG = 20.0
"""Stretches whose lines are within this of parallel (a turn back) meet at no usable point."""
TIP_STEPS = 24
"""Places tried for a corner's goal between the stroke's tip and where its sides meet."""
TIP_SLACK_PX = 0.1
"""A corner's goal stays nearer the stroke's tip where that fits its sides within this much
as well (each pixel off the stroke is a pixel of the line's mean distance to it)."""




def _corner_candidates(stroke: np.ndarray, total: float, expected: float, chord: float,
                       reach: float) -> list[float]:
    """The arc lengths of the stroke's corners within `reach` of arc length `expected`: the
    peaks over CORNER_DEG of its turn between chords `chord` long, each the sharpest within
    `chord` of it (read a chord further on either side, so that the side of a corner just
    out of reach is not taken for one)."""
    lo, hi = max(expected - reach - chord, chord), min(expected + reach + chord, total - chord)
    if chord <= 0 or hi <= lo:
        return []
    grid = np.linspace(lo, hi, max(int(hi - lo) + 1, 3))
    turn = turn_deg(stroke, total, grid, chord)
    peaks: list[float] = []
    for i in np.argsort(-turn, kind="stable"):
        if turn[i] <= CORNER_DEG:
            break
        if all(abs(grid[i] - at) > chord for at in peaks):
            peaks.append(float(grid[i]))
    return sorted(at for at in peaks if abs(at - expected) <= reach)


def _assign_corners(cands: list[list[float]], expected: np.ndarray, gaps: np.ndarray,
                    miss: np.ndarray) -> list[float | None]:
    """One corner or none per inner joint, the joints kept in order and each corner more than
    the smaller of two joints' `gaps` past the one before: the choice that puts the joints
    nearest their expected arc lengths (a joint left without a corner costs `miss`, its
    reach), so each joint takes the corner near its place, not the sharpest one in reach
    (the mixamo arms line: the left shoulder took the right one's corner, 21 px off its
    own)."""
    n = len(cands)
    misses = np.concatenate([[0.0], np.cumsum(miss)])   # misses[b] - misses[a]: joints a..b-1
    # best[(j, c)]: least cost of joints 0..j with j on its corner c, and where it came from.
    best: dict[tuple[int, int], tuple[float, tuple[int, int] | None]] = {}
    for j in range(n):
        for c, at in enumerate(cands[j]):
            here = abs(at - expected[j])
            options = [(misses[j] + here, None)]
            for (i, ci), (cost, _) in best.items():
                if i < j and at - cands[i][ci] > min(gaps[i], gaps[j]):
                    options.append((cost + misses[j] - misses[i + 1] + here, (i, ci)))
            best[(j, c)] = min(options, key=lambda o: o[0])
    end = min([(misses[n], None)] + [(cost + misses[n] - misses[i + 1], (i, c))
                                     for (i, c), (cost, _) in best.items()],
              key=lambda o: o[0])[1]
    picks: list[float | None] = [None] * n
    while end is not None:
        picks[end[0]] = cands[end[0]][end[1]]
        end = best[end][1]
    return picks


def shape_parameters(line_px: np.ndarray, stroke: np.ndarray) -> np.ndarray:
    """Each joint's parameter along a stroke (in the line's direction): the ends at the
    stroke's ends, each inner joint at a corner of the stroke near its arc-length place
    (_assign_corners) at the corner's tip (_tips), the others between their placed
    neighbours by the line's own proportions."""
    return shape_goals(line_px, stroke)[0]


def shape_goals(line_px: np.ndarray, stroke: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """shape_parameters, and each joint's goal point: its stroke point, or for a joint on a
    corner a point between the stroke's tip there and where the straight sides next to it
    meet (_corner_goal): a hand rounds or cuts a corner it draws, so its tip lies inside
    the corner the line's straight stretches make (the CMU hands-head line: 8 px inside)."""
    stroke = np.asarray(stroke, dtype=float)
    line = np.asarray(line_px, dtype=float)
    length = polyline_length(stroke)
    if len(line) < 3 or length <= 0:
        params = arc_parameters(line)
        return params, sample_at(stroke, params)
    along = arc_parameters(line) * length
    stretch = np.diff(along)
    n = len(along)
    chords = 0.5 * np.minimum(stretch[:-1], stretch[1:])
    reach = 2.0 * chords
    cands = [_corner_candidates(stroke, length, along[k + 1], chords[k], reach[k])
             for k in range(n - 2)]
    picks = _assign_corners(cands, along[1:-1], chords, reach)
    placed = {0: 0.0, n - 1: length}
    placed.update({k + 1: at for k, at in enumerate(picks) if at is not None})
    corners = sorted(placed)[1:-1]
    s = _tips(stroke, _between(placed, along), corners)
    params = np.clip(s / length, 0.0, 1.0)
    points = sample_at(stroke, params)
    for k in corners:
        points[k] = _corner_goal(stroke, length, s, points, k)
    return params, points


def _between(placed: dict[int, float], along: np.ndarray) -> np.ndarray:
    """Arc positions: the placed joints where placed, the others between their placed
    neighbours by the line's own proportions."""
    keys = sorted(placed)
    s = np.array([placed.get(k, np.nan) for k in range(len(along))])
    for i, m in zip(keys[:-1], keys[1:]):
        span = along[m] - along[i]
        for k in range(i + 1, m):
            w = (along[k] - along[i]) / span if span > 0 else (k - i) / (m - i)
            s[k] = placed[i] + w * (placed[m] - placed[i])
    return s


def _stretch_line(stroke: np.ndarray, total: float, lo: float, hi: float):
    """A point on and the direction of the straight line fitted (total least squares) to the
    stroke between arc lengths lo and hi, TIP_FIT_TRIM left out at each end."""
    trim = TIP_FIT_TRIM * (hi - lo)
    pts = sample_at(stroke, np.linspace(lo + trim, hi - trim, max(int(hi - lo), 8)) / total)
    centre = pts.mean(axis=0)
    return centre, np.linalg.svd(pts - centre, full_matrices=False)[2][0]


def _meet(stroke: np.ndarray, total: float, s: np.ndarray, k: int) -> np.ndarray | None:
    """Where the straight lines fitted to the stroke's stretches on either side of joint k
    meet, or None (a stretch too short, or the lines near parallel: a turn back)."""
    if min(s[k] - s[k - 1], s[k + 1] - s[k]) < TIP_FIT_MIN_PX:
        return None
    (c1, d1), (c2, d2) = (_stretch_line(stroke, total, s[k - 1], s[k]),
                          _stretch_line(stroke, total, s[k], s[k + 1]))
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) <= np.sin(np.radians(TIP_PARALLEL_DEG)):
        return None
    gap = c2 - c1
    return c1 + (gap[0] * d2[1] - gap[1] * d2[0]) / cross * d1


def _tips(stroke: np.ndarray, s: np.ndarray, corners: list[int]) -> np.ndarray:
    """Arc positions `s` with each corner joint moved to its corner's tip, within the chord it
    was found with and between its neighbours: the stroke point nearest where the lines
    fitted to the stretches on either side meet (a rounded corner's tip), or, for a turn
    back (the lines near parallel), the stroke point farthest from the line between its
    neighbours' stroke points."""
    total = polyline_length(stroke)
    out = s.copy()
    for k in corners:
        chord = 0.5 * min(out[k] - out[k - 1], out[k + 1] - out[k])
        lo, hi = max(out[k - 1], out[k] - chord), min(out[k + 1], out[k] + chord)
        if hi <= lo:
            continue
        grid = np.linspace(lo, hi, max(int(hi - lo) + 1, 3))
        pts = sample_at(stroke, grid / total)
        meet = _meet(stroke, total, out, k)
        if meet is not None:
            out[k] = grid[int(np.argmin(np.linalg.norm(pts - meet, axis=1)))]
            continue
        a, b = sample_at(stroke, np.array([out[k - 1], out[k + 1]]) / total)
        ab = b - a
        t = np.clip((pts - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        out[k] = grid[int(np.argmax(np.linalg.norm(pts - (a + t[:, None] * ab), axis=1)))]
    return out


def _to_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest of the segments a[i]-b[i]."""
    ab = b - a
    t = np.einsum("pij,ij->pi", points[:, None, :] - a[None], ab) / np.maximum(
        np.einsum("ij,ij->i", ab, ab), 1e-12)
    near = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - near, axis=2).min(axis=1)


def _corner_goal(stroke: np.ndarray, total: float, s: np.ndarray, points: np.ndarray,
                 k: int) -> np.ndarray:
    """Joint k's goal at a corner: of the points from its stroke point (the tip) to where the
    stroke's sides meet (_meet), the one whose two straight stretches to its neighbours'
    goals lie nearest the stroke between them (the least Hausdorff distance both ways, the
    figure a line is gated on)."""
    tip = points[k]
    meet = _meet(stroke, total, s, k)
    if meet is None:
        return tip
    part = sample_at(stroke, np.linspace(s[k - 1], s[k + 1],
                                         max(int(s[k + 1] - s[k - 1]) + 1, 3)) / total)
    fits = []
    for w in np.linspace(0.0, 1.0, TIP_STEPS + 1):
        corner = tip + w * (meet - tip)
        sides = np.array([points[k - 1], corner, points[k + 1]])
        dense = sample_at(sides, np.linspace(0.0, 1.0, len(part)))
        fits.append((max(_to_segments(part, sides[:-1], sides[1:]).max(),
                         _to_segments(dense, part[:-1], part[1:]).max()), corner))
    least = min(d for d, _ in fits)
    # The nearest the tip of those within TIP_SLACK_PX of the best fit.
    return next(corner for d, corner in fits if d <= least + TIP_SLACK_PX)


class RelationalLine(TargetKind):
    name = "relational_line"
    selections = ("relational",)

    def offers(self, skeleton, selection):
        if selection.kind != "relational":
            return []
        return [TargetDefinition(self.name, tuple(selection_joints(skeleton, selection)))]

    def place(self, space, positions, rotations, joints, frames):
        return shown_at_tc(space, positions, rotations, joints)

    def cornered(self, joints):
        return len(joints) >= 3

    def stroke_goals(self, line_px, stroke, params, points):
        if len(line_px) < 3:
            return params, points
        return shape_goals(line_px, stroke)

    def vertex_targets(self, problem, t):
        """The stroke's (eased) screen offset at t_c, carried over the range."""
        k = t - problem.first
        goals = problem.goals
        ease = ease_in_out(np.array([t]), problem.first, problem.last,
                           longest=EASE_MAX_S * problem.motion.fps)[0]
        shift = ease * (goals.px - problem.plan.target.px)
        px = np.array([problem.original_px[j][k] for j in problem.vertex_joints]) + shift
        depth = np.array([problem.original_depth[j][k] for j in problem.vertex_joints])
        return np.zeros((len(problem.vertex_joints), 3)), px, depth
