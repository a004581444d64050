"""Relational line (paper Sec. 4.4): a joint set at t_c, its change carried over the range.

A line of three or more joints is a polyline whose inner joints are its corners, and the
lengths between joints are free (they are not bones): a stroke drawn over it is read by its
shape, each inner joint on the stroke's corner near it (body_line._onto_corners, the reading
body lines get), not at its arc-length fraction, which slides a joint that did not move
(the head between two hands that turned) along the stroke. Two-joint lines keep the paper's
arc-length ends."""

from __future__ import annotations

import numpy as np

from ..sketch.matching import arc_parameters, sample_at
from ..sketch.selection import selection_joints
from ..solve.displacement import EASE_MAX_S, ease_in_out
from .base import TargetDefinition, TargetKind, shown_at_tc
from .body_line import CORNER_DEG, _length, _onto_corners, _turn_deg


def shape_parameters(line_px: np.ndarray, stroke: np.ndarray) -> np.ndarray:
    """Each joint's parameter along a stroke (in the line's direction): the ends at the
    stroke's ends, each inner joint on a corner of the stroke near its arc-length place
    (_onto_corners, without bone lengths to respect) at the corner's tip (_tips), the others
    between by the line's own proportions."""
    stroke = np.asarray(stroke, dtype=float)
    length = _length(stroke)
    along = arc_parameters(line_px) * length
    if len(along) < 3 or length <= 0:
        return arc_parameters(line_px)
    placed = {0: 0.0, len(along) - 1: length}
    s = _onto_corners(stroke, along.copy(), along, placed, (0.0, length))
    return np.clip(_tips(stroke, s, np.diff(along)) / length, 0.0, 1.0)


TIP_FIT_TRIM = 0.25
"""Of each stretch of the stroke between two joints: left out at both ends of the straight
line fitted to it to find a corner's tip (where a hand and the smoothing round it off)."""
TIP_FIT_MIN_PX = 8.0
"""A stretch shorter than this (pixels) is too short to say which way it runs."""
TIP_PARALLEL_DEG = 20.0
"""Stretches whose lines are within this of parallel (a turn back) meet at no usable point."""


def _stretch_line(stroke: np.ndarray, total: float, lo: float, hi: float):
    """A point on and the direction of the straight line fitted (total least squares) to the
    stroke between arc lengths lo and hi, TIP_FIT_TRIM left out at each end."""
    trim = TIP_FIT_TRIM * (hi - lo)
    pts = sample_at(stroke, np.linspace(lo + trim, hi - trim, max(int(hi - lo), 8)) / total)
    centre = pts.mean(axis=0)
    return centre, np.linalg.svd(pts - centre, full_matrices=False)[2][0]


def _tips(stroke: np.ndarray, s: np.ndarray, bones: np.ndarray) -> np.ndarray:
    """Arc positions `s` with each inner joint on a corner (a turn over CORNER_DEG between
    chords half its shorter stretch long, as _onto_corners reads it) moved to the corner's
    tip, within that chord of it and between its neighbours: the stroke point nearest where
    the lines fitted to the stretches on either side meet (a rounded corner's tip), or, for
    a turn back (the lines near parallel), the stroke point farthest from the line between
    its neighbours' stroke points. Chords that long see a sharp turn (a hand up to the head
    and down to the foot turns 180 degrees) all along its sides, so the sharpest turn they
    read can lie anywhere there (40 px down the arm on the walk)."""
    total = _length(stroke)
    out = s.copy()
    for k in range(1, len(s) - 1):
        chord = 0.5 * min(bones[k - 1], bones[k])
        if chord <= 0 or _turn_deg(stroke, total, out[k:k + 1], chord)[0] <= CORNER_DEG:
            continue
        lo, hi = max(out[k - 1], out[k] - chord), min(out[k + 1], out[k] + chord)
        grid = np.linspace(lo, hi, max(int(hi - lo) + 1, 3))
        pts = sample_at(stroke, grid / total)
        (c1, d1), (c2, d2) = (_stretch_line(stroke, total, out[k - 1], out[k]),
                              _stretch_line(stroke, total, out[k], out[k + 1]))
        cross = d1[0] * d2[1] - d1[1] * d2[0]
        fitted = min(out[k] - out[k - 1], out[k + 1] - out[k]) >= TIP_FIT_MIN_PX
        if fitted and abs(cross) > np.sin(np.radians(TIP_PARALLEL_DEG)):
            gap = c2 - c1
            meet = c1 + (gap[0] * d2[1] - gap[1] * d2[0]) / cross * d1
            out[k] = grid[int(np.argmin(np.linalg.norm(pts - meet, axis=1)))]
            continue
        a, b = sample_at(stroke, np.array([out[k - 1], out[k + 1]]) / total)
        ab = b - a
        t = np.clip((pts - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        out[k] = grid[int(np.argmax(np.linalg.norm(pts - (a + t[:, None] * ab), axis=1)))]
    return out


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
        params = shape_parameters(line_px, stroke)
        return params, sample_at(stroke, params)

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
