"""Body line (paper Sec. 4.1): the chain between two selected joints, as posed at t_c.

Its bones keep their lengths, so a stroke a little longer or shorter than the line (a hand
overshoots or stops short) cannot be met point for point at the paper's arc-length fractions.
`fit_own_length` reads such a stroke as a shape: each joint goes to the stroke point at its
own distance along the line from the top joint (which keeps its world position), and the
line's free ends go onto the stroke's ends as far as the line can look longer or shorter on
screen with its joints' depths held (bone_reach); what a stroke is longer or shorter than
that, up to LENGTH_SLACK of the line, is the hand's: the stroke's free ends are read
trimmed or continued along their end tangents to it (LengthFit.ends)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sketch.matching import arc_parameters, polyline_length, sample_at, turn_deg
from ..sketch.selection import chain_between, selection_joints
from .base import TargetDefinition, TargetKind, shown_at_tc

LENGTH_SLACK = 0.10
"""Of the line's length: a stroke up to this much longer or shorter than the line can look
on screen (bone_reach; over both its free ends) is fitted with the line's own length, its
free ends read trimmed or continued to what the line can show; past it the stroke asks for
another length (fitted at arc-length fractions, as the paper does, and the residual shows
the miss)."""
DEPTH_HOLD = 0.01
"""Of the skeleton's height: how far each joint of a line may leave its depth at t_c for its
bones to look longer or shorter on screen, as far as the free ends' reach goes (bone_reach;
issue 10's depth hold: the line's depth changes at most 1% of the height on average)."""
CORNER_DEG = 30.0
"""A stroke turning this sharply near a joint puts that joint on the turn (_onto_corners)."""
CORNER_TOLERANCE_PX = 2.0
"""A corner is taken where the bones reach it within this much (jitter, smoothing), or,
for one bone between two corners, within CORNER_DRIFT of its length where that is more."""
DEPTH_FREEDOM = 0.02
"""Of the skeleton's height: how far out of its place in depth a bone may turn to look
shorter on screen when a corner asks for it (bone_screen_range)."""
CORNER_DRIFT = 0.05
"""Of a joint's distance along the line from the nearest placed joint: how far its corner
may lie from its own-length place (a hand-drawn stroke's length over a run differs from the
line's by a few percent: jitter left after smoothing, a corner drawn round)."""
BONE_FIT_PX = 12.0
"""A bone at least this long on screen fits a straight line to its stretch of the stroke
(straight_goals); shorter ones see too little of the stroke to say where it runs."""
BONE_TRIM = 0.15
"""Of a bone's stretch: left out at each end of the fit (where the corners lie)."""
STRAIGHTEN_PX = 2.0
"""At most this far (a hand's jitter) does a joint's stroke point move onto its bones' lines."""
ANCHOR_WINDOW = 0.15
"""Of the stroke's length: where the top joint is looked for on the stroke, about its
arc-length fraction along the line."""


@dataclass(frozen=True)
class LengthFit:
    """A stroke matched by the line's own length: the stroke in the line's direction with
    straight continuations of its end tangents (`points`), each vertex's arc-length
    parameter on it, which vertices lie on the drawn stroke, and the two lengths (px).
    `ends`: pixels the stroke's start and end (in the line's direction) are read continued
    (> 0) or trimmed (< 0) to what the line can show (0 where it can show the stroke, and
    at a free end without `reach`); `drawn` the parameters on `points` of the stroke so
    read (the drawn ends moved by `ends`)."""

    points: np.ndarray
    params: np.ndarray
    covered: np.ndarray
    stroke_px: float
    line_px: float
    ends: tuple[float, float] = (0.0, 0.0)
    drawn: tuple[float, float] = (0.0, 1.0)

    def read_stroke(self) -> np.ndarray:
        """The stroke as the fit reads it (line direction): the drawn one with its ends
        trimmed or continued by `ends`."""
        return _between(self.points, *self.drawn)



def _between(points: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The part of a polyline between arc-length parameters lo and hi."""
    u = arc_parameters(points)
    inner = points[(u > lo + 1e-12) & (u < hi - 1e-12)]
    ends = sample_at(points, np.array([lo, hi]))
    return np.vstack([ends[:1], inner, ends[1:]])


def _extended(stroke: np.ndarray, reach: float) -> np.ndarray:
    """The stroke with `reach` px of straight line before its start and after its end,
    along its tangents over its first and last 3%."""
    tangent_in = sample_at(stroke, np.array([0.03]))[0] - stroke[0]
    tangent_out = stroke[-1] - sample_at(stroke, np.array([0.97]))[0]
    tangent_in /= max(np.linalg.norm(tangent_in), 1e-12)
    tangent_out /= max(np.linalg.norm(tangent_out), 1e-12)
    return np.vstack([stroke[0] - reach * tangent_in, stroke, stroke[-1] + reach * tangent_out])


def _nearest_arc(polyline: np.ndarray, point: np.ndarray, lo: float, hi: float) -> float:
    """The arc length (within [lo, hi]) of the polyline's point nearest `point`."""
    a, b = polyline[:-1], polyline[1:]
    seg = b - a
    lengths = np.linalg.norm(seg, axis=1)
    starts = np.concatenate([[0.0], np.cumsum(lengths)])[:-1]
    t = np.einsum("ij,ij->i", point - a, seg) / np.maximum(lengths ** 2, 1e-24)
    s = np.clip(starts + np.clip(t, 0.0, 1.0) * lengths, lo, hi)
    s = np.clip(s, starts, starts + lengths)   # each candidate on its own segment
    keep = (starts + lengths >= lo) & (starts <= hi)
    pts = a + ((s - starts) / np.maximum(lengths, 1e-12))[:, None] * seg
    dist = np.where(keep, np.linalg.norm(pts - point, axis=1), np.inf)
    return float(s[int(np.argmin(dist))])


def bone_screen_range(points: np.ndarray, depths: np.ndarray, camera, height: float
                      ) -> np.ndarray:
    """Per bone of a line (n-1 x 2), the shortest and longest it can look on screen (px):
    longest turned into the view plane, shortest with its far end DEPTH_FREEDOM of the
    height further out of it than at t_c."""
    v = np.diff(np.asarray(points, dtype=float), axis=0)
    length = np.linalg.norm(v, axis=1)
    dz = np.abs(np.diff(np.asarray(depths, dtype=float)))
    ppu = np.array([camera.pixels_per_unit(0.5 * (a + b)) for a, b in zip(depths[:-1],
                                                                          depths[1:])])
    shortest = np.sqrt(np.maximum(length ** 2 - (dz + DEPTH_FREEDOM * height) ** 2, 0.0))
    return np.column_stack([shortest * ppu, length * ppu])


def bone_reach(points: np.ndarray, depths: np.ndarray, camera, height: float
               ) -> np.ndarray:
    """Per bone of a line (n-1 x 2), the shortest and longest it can look on screen (px)
    with its far end at most DEPTH_HOLD of the height nearer or further than at t_c, its
    near end held: tilted out of (into) the view plane by that much and seen from that much
    further (nearer). What the line's free ends can reach (fit_own_length); a bone already
    turned out of the plane (a clavicle seen end-on) looks much longer for a small turn, an
    in-plane one hardly shorter."""
    p = np.asarray(points, dtype=float)
    z = np.asarray(depths, dtype=float)
    length = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dz = np.abs(np.diff(z))
    hold = DEPTH_HOLD * height
    mid = 0.5 * (z[:-1] + z[1:])
    far = np.array([camera.pixels_per_unit(m + hold) for m in mid])
    near = np.array([camera.pixels_per_unit(max(m - hold, 1e-9)) for m in mid])
    shortest = np.sqrt(np.maximum(length ** 2 - (dz + hold) ** 2, 0.0))
    longest = np.sqrt(np.maximum(length ** 2 - np.maximum(dz - hold, 0.0) ** 2, 0.0))
    return np.column_stack([shortest * far, longest * near])


def held_bones(range_px: np.ndarray, line_px: np.ndarray, skeleton, joints, rotating,
               alone: bool = False) -> np.ndarray:
    """A per-bone screen-length range (bone_screen_range, bone_reach) with the bones no
    turned joint moves kept at their length on screen: those whose joint nearer the root
    has no turned joint at or above it (the hip bone under the hips of a head-to-foot
    line: the top joint keeps its world pose). With `alone`, also those only a joint
    carrying parts outside the line turns (a spine joint the head or an arm hangs from;
    the line's end joints' own children are the line's): what a free end reaches by
    turning bones in depth moves nothing outside the selection."""
    out = np.array(range_px, dtype=float)
    length = np.linalg.norm(np.diff(np.asarray(line_px, dtype=float), axis=0), axis=1)
    inside = set(joints)
    ends = (joints[0], joints[-1])

    def carries_nothing_else(m: int) -> bool:
        return all(j in inside or any(skeleton.descends(j, e) for e in ends)
                   for j in range(len(skeleton.parents)) if skeleton.descends(j, m))

    turners = [m for m in rotating if not alone or carries_nothing_else(m)]
    for k, (a, b) in enumerate(zip(joints[:-1], joints[1:])):
        upper = a if skeleton.parents[b] == a else b
        if not any(skeleton.descends(upper, m) for m in turners):
            out[k] = length[k]
    return out


def fit_own_length(line_px: np.ndarray, stroke: np.ndarray, anchor: int,
                   held: tuple[int, ...] = (), slack: float = LENGTH_SLACK,
                   bone_range: np.ndarray | None = None, reach: np.ndarray | None = None,
                   reconcile: bool = True) -> LengthFit | None:
    """Match a stroke (already in the line's direction) to a body line by the line's own
    length about its top joint, vertex `anchor`: the top joint sits at the point of the
    stroke (continued along its end tangents) nearest it, within ANCHOR_WINDOW of its
    arc-length fraction, and every other joint at its own projected distance along the line
    from there: on the stroke, or past its end on the continuation (those vertices are not
    `covered`). Joints that keep their place too (`held`: pinned where they are) sit at
    their nearest stroke points like the top joint, and joints near a corner of the stroke
    on it (_onto_corners), where the bones between can look that long (`bone_range`, px per
    bone: bone_screen_range). None when the stroke's length differs from the line's by more
    than `slack` of the line's.

    With `reach` (px per bone: bone_reach), the line's free ends go onto the stroke's ends,
    each as far as the bones between it and the nearest placed joint can look that long:
    what the stroke runs on past that or stops short of it (and, where the top joint is an
    end of the line, past or short of the top joint) is read trimmed or continued along its
    end tangent (`ends`), up to `slack` of the line's length over both ends (None past it);
    `reconcile=False` leaves the stroke as drawn (the free ends still go as far as the
    bones reach towards its ends, and a gate on the whole stroke shows the rest)."""
    line = np.asarray(line_px, dtype=float)
    stroke = np.asarray(stroke, dtype=float)
    line_len, stroke_len = polyline_length(line), polyline_length(stroke)
    if len(line) < 2 or len(stroke) < 2 or line_len <= 0 or stroke_len <= 0:
        return None
    if reach is None and abs(stroke_len - line_len) > slack * line_len:
        return None
    along = arc_parameters(line) * line_len
    extra = 2 * slack * line_len
    points = _extended(stroke, extra)
    total = stroke_len + 2 * extra
    placed = {}
    for k in dict.fromkeys((anchor,) + tuple(held)):
        expected = extra + along[k] / line_len * stroke_len
        placed[k] = _nearest_arc(points, line[k], expected - ANCHOR_WINDOW * stroke_len,
                                 expected + ANCHOR_WINDOW * stroke_len)
    drawn = (extra, extra + stroke_len)
    read = {"drawn": drawn, "ends": (0.0, 0.0)}

    def free_ends(placed: dict[int, float]) -> dict[int, float]:
        at, ends = _free_ends(placed, np.asarray(reach, dtype=float), drawn, len(line))
        read.update(drawn=at, ends=ends)
        return {k: x for k, x in ((0, at[0]), (len(line) - 1, at[1])) if k not in placed}

    s = placed[anchor] + (along - along[anchor])
    s = _onto_corners(points, s, along, placed, drawn, bone_range, reach,
                      free_ends if reach is not None else None)
    ends = read["ends"]
    if abs(ends[0]) + abs(ends[1]) > slack * line_len + 1e-9:
        return None
    if reconcile:
        drawn = read["drawn"]
    else:
        ends = (0.0, 0.0)
    covered = (s >= drawn[0] - 1e-9) & (s <= drawn[1] + 1e-9)
    return LengthFit(points, np.clip(s / total, 0.0, 1.0), covered, stroke_len, line_len,
                     ends, (drawn[0] / total, drawn[1] / total))


def _free_ends(placed: dict[int, float], reach: np.ndarray, drawn: tuple[float, float],
               count: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """Where a line's first and last joints go on the (extended) stroke, as arc lengths,
    and how far each lies past (> 0) or short of (< 0) the drawn end: the drawn end where
    the bones from the nearest placed joint (the top joint, a pinned one, a corner) can
    look as long as the stroke between, else the nearest length they can look (a placed
    end joint stays where it is placed)."""
    first, last = min(placed), max(placed)
    lo, hi = reach[:first].sum(axis=0) if first > 0 else (0.0, 0.0)
    start = placed[first] - float(np.clip(placed[first] - drawn[0], lo, hi))
    lo, hi = reach[last:count - 1].sum(axis=0) if last < count - 1 else (0.0, 0.0)
    end = placed[last] + float(np.clip(drawn[1] - placed[last], lo, hi))
    return (start, end), (drawn[0] - start, end - drawn[1])


def straight_goals(points: np.ndarray, params: np.ndarray, covered: np.ndarray,
                   rough: np.ndarray | None = None) -> np.ndarray:
    """The joints' stroke points (on `points` at `params`) moved onto the straight lines
    their bones draw: a hand draws a bone as a line with jitter, and a joint's own stroke
    point carries the jitter there, where the line fitted to the bone's whole stretch of
    the stroke does not. Each covered `rough` joint (all by default; the planner's: where
    conditioning kept a small scale to keep the joint's corner, so its stroke point still
    carries the jitter) goes to the mean of its projections onto the lines (total least
    squares, the stretch's ends trimmed by BONE_TRIM) of its covered bones at least
    BONE_FIT_PX long, by at most STRAIGHTEN_PX."""
    goals = sample_at(points, params)
    total = polyline_length(points)
    lines = []
    for k in range(len(params) - 1):
        lo, hi = float(params[k]), float(params[k + 1])
        if not (covered[k] and covered[k + 1]) or (hi - lo) * total < BONE_FIT_PX:
            lines.append(None)
            continue
        trim = BONE_TRIM * (hi - lo)
        stretch = sample_at(points, np.linspace(lo + trim, hi - trim,
                                                max(int((hi - lo) * total), 8)))
        centre = stretch.mean(axis=0)
        direction = np.linalg.svd(stretch - centre, full_matrices=False)[2][0]
        lines.append((centre, direction))
    out = goals.copy()
    for k in range(len(goals)):
        near = [ln for ln in (lines[k - 1] if k > 0 else None,
                              lines[k] if k < len(lines) else None) if ln is not None]
        if not near or not covered[k] or (rough is not None and not rough[k]):
            continue
        onto = np.mean([c + np.dot(goals[k] - c, d) * d for c, d in near], axis=0)
        step = onto - goals[k]
        size = float(np.linalg.norm(step))
        out[k] = goals[k] + step * min(1.0, STRAIGHTEN_PX / max(size, 1e-12))
    return out


def _spans(placed: dict[int, float], k: int, at: float, bone_range: np.ndarray | None
           ) -> bool:
    """Whether the bones between joint k (at arc length `at`) and the placed joints next to
    it on either side can look as long on screen as the stroke between them."""
    if bone_range is None:
        return True
    for j in (max((j for j in placed if j < k), default=None),
              min((j for j in placed if j > k), default=None)):
        if j is None:
            continue
        lo, hi = sorted((j, k))
        span = abs(at - placed[j])
        shortest, longest = bone_range[lo:hi].sum(axis=0)
        # One bone between two corners: the hand's sparse points cut both its corners.
        slack = max(CORNER_TOLERANCE_PX, CORNER_DRIFT * longest if hi - lo == 1 else 0.0)
        if not shortest - slack <= span <= longest + slack:
            return False
    return True



def _onto_corners(points: np.ndarray, s: np.ndarray, along: np.ndarray,
                  placed: dict[int, float], drawn: tuple[float, float],
                  bone_range: np.ndarray | None = None, depth_held: np.ndarray | None = None,
                  then=None) -> np.ndarray:
    """Own-length arc positions `s` with the `placed` joints (the top joint, pinned joints:
    their arc positions) where they are placed, and each joint near a corner of the drawn
    stroke moved onto it: a stroke drawn over a body turns sharply where a joint bends (an
    elbow swung out of the view plane shows its bones shorter or longer on screen, and its
    corner still marks the elbow). A corner is a turn over CORNER_DEG between chords half
    the shorter bone next to the joint long, within that bone of the joint's own-length
    place, on the drawn part; the sharpest corners are placed first, each joint once, the
    joints kept in order, and only where the bones between it and the placed joints next to
    it can span the stroke between them (`bone_range`, within CORNER_TOLERANCE_PX): an
    in-plane thigh cannot look shorter, so a knee drawn short of its own length is not
    asked for. The joints between two placed ones keep their bones' own lengths, and what
    the stretch is longer or shorter goes to the bones that can look so (_shared: first
    those `depth_held` gives room); those past the last placed one keep their own lengths
    from it. `then`, given the placed joints (corners included), returns more to place
    (fit_own_length: the free ends)."""
    total = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    bones = np.diff(along)
    placed = dict(placed)
    found = []
    for k in range(1, len(s) - 1):
        if k in placed:
            continue
        near = min(bones[k - 1], bones[k])
        chord = 0.5 * near
        reach = max(near, CORNER_DRIFT * min(abs(along[k] - along[j]) for j in placed))
        lo, hi = max(s[k] - reach, drawn[0] + chord), min(s[k] + reach, drawn[1] - chord)
        if chord <= 0 or hi <= lo:
            continue
        grid = np.linspace(lo, hi, max(int(hi - lo) + 1, 3))
        turn = turn_deg(points, total, grid, chord)
        best = int(np.argmax(turn))
        if turn[best] > CORNER_DEG:
            found.append((float(turn[best]), k, float(grid[best]), chord))
    # The sharpest corners first; each joint and each corner once, in the line's order.
    for _, k, at, chord in sorted(found, reverse=True):
        if all(abs(at - placed[j]) > chord and (j < k) == (placed[j] < at) for j in placed) \
                and _spans(placed, k, at, bone_range):
            placed[k] = at
    if then is not None:
        placed.update(then(placed))
    keys = sorted(placed)
    out = s.copy()
    for k in range(len(s)):
        if k in placed:
            out[k] = placed[k]
        elif k < keys[0]:
            out[k] = placed[keys[0]] - (along[keys[0]] - along[k])
        elif k > keys[-1]:
            out[k] = placed[keys[-1]] + (along[k] - along[keys[-1]])
    for i, m in zip(keys[:-1], keys[1:]):
        out[i:m + 1] = _shared(placed[i], placed[m], bones[i:m],
                               None if bone_range is None else bone_range[i:m],
                               None if depth_held is None else depth_held[i:m])
    return np.maximum.accumulate(out)


def _shared(start: float, end: float, bones: np.ndarray, bone_range: np.ndarray | None,
            reach: np.ndarray | None = None) -> np.ndarray:
    """Arc positions of the joints from one placed joint (at `start`) to the next (at
    `end`): the bones keep their own screen lengths, and what the stroke between them is
    longer or shorter goes to the bones that can look longer or shorter on screen, as far as
    each can (`bone_range`: a clavicle seen end-on, not an in-plane spine bone); first to
    those that can with the line's depth held and nothing outside it moved (`reach`:
    bone_reach, held_bones), then to the rest of `bone_range`'s room; by their own lengths
    where they cannot (or without `bone_range`)."""
    need = (end - start) - float(bones.sum())
    lengths = bones.astype(float).copy()
    for limits in (reach, bone_range):
        if limits is None or abs(need) <= 1e-12:
            continue
        room = np.maximum(limits[:, 1] - lengths if need > 0 else lengths - limits[:, 0],
                          0.0)
        taken = min(abs(need), float(room.sum()))
        if taken > 0:
            lengths += np.sign(need) * taken * room / room.sum()
        need -= np.sign(need) * taken
    if abs(need) > 1e-12 and lengths.sum() > 0:
        lengths *= 1.0 + need / lengths.sum()
    return start + np.concatenate([[0.0], np.cumsum(lengths)])


class BodyLine(TargetKind):
    name = "body_line"
    static = True
    rigid = True
    selections = ("chain",)

    def offers(self, skeleton, selection):
        if selection.kind != "chain":
            return []
        a, b = selection_joints(skeleton, selection)
        return [TargetDefinition(self.name, tuple(chain_between(skeleton, a, b)))]

    def place(self, space, positions, rotations, joints, frames):
        return shown_at_tc(space, positions, rotations, joints)

    def vertex_targets(self, problem, t):
        goals = problem.goals
        return np.zeros((len(problem.vertex_joints), 3)), goals.px, goals.depth
