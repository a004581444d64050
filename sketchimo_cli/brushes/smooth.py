"""Smoothing brush math on joint paths (paper Sec. 7.3, Eq. 25).

The brushed stretch of a joint path (n x 3 per-frame positions) is smoothed by a Laplacian
least squares in 3D: the detail (Laplacian coordinates) of the brushed points is damped by the
brush weight while the unbrushed points are held to their original positions, and the range's
two end frames are fixed exactly. The smoothed positions become soft constraints for the IK
optimisation (the solver does that; this module is pure numpy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sketch.curves import solve_banded_spd
from .base import PathBrush, PathFigures, path_figures
from .mask import check_mask, check_points, check_positive

DEFAULT_SMOOTH_WEIGHT = 3.0
"""Recommended brush weight w for `smooth_path`. The brushed points' Laplacians aim at
sigma / (1 + w^2): w = 3 damps the detail 10x. On a 40-frame stretch of 1.5-unit noise on a
50-unit sine (tests/test_retime_smooth.py) the second-difference energy drops ~82x and points
outside the stretch do not move (they are held). w = 1 only halves the detail (energy
~4x: too weak to be a reliable "remove the noise"); w = 2 gives ~24x. Note Eq. 25 has no
position term inside the stretch, so a large w also flattens the stretch's own large-scale
bend towards the chord between its neighbours (~21 units off the clean sine at w = 3)."""

LAPLACIAN_ROW = (-0.5, 1.0, -0.5)
"""The uniform path Laplacian's row: L(s(t)) = s(t) - (s(t - 1) + s(t + 1)) / 2."""


def laplacian(points: np.ndarray) -> np.ndarray:
    """L(s(t)) of the interior vertices t = 1 .. n - 2 of an n x d path ((n - 2) x d)."""
    a, b, c = LAPLACIAN_ROW
    return a * points[:-2] + b * points[1:-1] + c * points[2:]


def laplacian_transpose(values: np.ndarray, n: int) -> np.ndarray:
    """L^T v (n x d) for (n - 2) x d values v on the interior vertices."""
    out = np.zeros((n, *values.shape[1:]))
    for offset, coef in enumerate(LAPLACIAN_ROW):
        out[offset:offset + n - 2] += coef * values
    return out


def normal_bands(row_weights: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The diagonal and the two upper off-diagonals of L^T diag(row_weights) L (n x n,
    pentadiagonal)."""
    c = LAPLACIAN_ROW
    diag, off1, off2 = np.zeros(n), np.zeros(n - 1), np.zeros(n - 2)
    for a in range(3):
        diag[a:a + n - 2] += row_weights * c[a] * c[a]
    for a in range(2):
        off1[a:a + n - 2] += row_weights * c[a] * c[a + 1]
    off2 += row_weights * c[0] * c[2]
    return diag, off1, off2


def smooth_path(points: np.ndarray, brushed: np.ndarray, weight: float) -> np.ndarray:
    """Smoothed positions (n x 3) of a path after a smoothing brush over the `brushed` vertices.

    Eq. 25, with S the range's points, S^S the brushed ones and S^R the rest (held exactly,
    see below):

        argmin_s  sum_{t interior} |sigma(t) - L(s(t))|^2          (keep the original detail)
                + sum_{t in S^S interior} |w L(s(t))|^2              (damp the brushed detail)
        s.t. s_r = s'_r for r in S^R and the range's two ends        (the rest held)

    with sigma(t) = L(s'(t)) the original Laplacian coordinates, s' the original points and
    L(s(t)) = s(t) - (s(t-1) + s(t+1)) / 2 (defined on interior vertices only, so an end
    vertex contributes no Laplacian term and is held exactly instead).

    The detail term runs over *all* interior points, brushed ones included, as in the paper's
    sum over S -- deliberately. At a brushed point the two Laplacian terms combine into
    (1 + w^2) |L(s) - sigma / (1 + w^2)|^2 + const: the brush scales the local detail by
    1 / (1 + w^2), which is what makes w the "smoothing power" (brush size) of Sec. 7.3. If
    the brushed points had only the |w L|^2 term, w would barely matter: with no competing
    term inside the stretch it would collapse to the same near-chord for every w.

    Beyond the paper: Eq. 25 holds the unbrushed points with a soft term of weight 1, so the
    flattened stretch drags its unbrushed neighbours along and roughens the frames around it
    (+15% second-difference energy outside the brush on a walk's hand swing). Here they are
    held exactly, as the brush promises (frames the stroke did not touch stay where they were),
    and the Laplacian rows of the held frames next to the stretch keep their detail with the
    brushed rows' weight 1 + w^2, so the stretch meets them along their tangent: no kink at the
    join (peak acceleration 2.8x -> 1.0x the input's on a Mixamo hand, 2.6x -> 1.0x on a walk's
    hips). The price: on a clean path the stretch's large-scale bend is flattened less.

    The normal equations over the brushed interior points (pentadiagonal) are solved by a
    banded Cholesky (curves.solve_banded_spd, no scipy.sparse to load) for each coordinate;
    they are positive definite (each unknown has its own Laplacian row). Paths of fewer than
    three points, and a mask without interior points, come back unchanged (copied).

    Recommended weight: DEFAULT_SMOOTH_WEIGHT (3). Raises ValueError for weight <= 0.
    """
    pts = check_points(points)
    w = check_positive(weight, "weight")
    n = len(pts)
    mask = check_mask(brushed, n)
    if n < 3 or not mask.any():
        return pts.copy()

    sigma = laplacian(pts)                          # original Laplacian coordinates
    inner_brushed = mask[1:-1]
    # Per interior row: weight^2 of the Laplacian term, and its target.
    #   unbrushed: |L - sigma|^2;  brushed: |L - sigma|^2 + w^2 |L|^2
    #            = (1 + w^2) |L - sigma / (1 + w^2)|^2 + const
    lap_w2 = np.where(inner_brushed, 1.0 + w * w, 1.0)
    lap_target = sigma / lap_w2[:, None]
    # The held frames next to the stretch keep their detail as firmly as the stretch is
    # damped: the stretch then meets them with their tangent (no kink at the join).
    edge = ~inner_brushed & (mask[:-2] | mask[2:])
    lap_w2 = np.where(edge, 1.0 + w * w, lap_w2)
    # The held points (unbrushed, and the range's ends) are known; the brushed interior points
    # are the unknowns. Normal equations over them, the held points on the right-hand side.
    free = np.flatnonzero(mask & (np.arange(n) > 0) & (np.arange(n) < n - 1))
    if not len(free):
        return pts.copy()
    held = pts.copy()
    held[free] = 0.0
    rhs = laplacian_transpose(lap_w2[:, None] * (lap_target - laplacian(held)), n)[free]
    # L^T W L couples vertices at most 2 apart, so over the free vertices (in order) it is
    # banded too: an entry is the full matrix's where the two free vertices are 1 or 2 apart.
    diag, off1, off2 = normal_bands(lap_w2, n)
    gap1, gap2 = np.diff(free), free[2:] - free[:-2]
    upper1 = np.where(gap1 == 1, off1[free[:-1]],
                      np.where(gap1 == 2, off2[free[:-1]], 0.0))
    upper2 = np.where(gap2 == 2, off2[free[:-2]], 0.0)
    bands = np.zeros((3, len(free)))       # upper form: bands[2 + i - j, j] = A[i, j]
    bands[2] = diag[free]
    bands[1, 1:] = upper1
    bands[0, 2:] = upper2
    solved = np.column_stack([solve_banded_spd(bands, rhs[:, k]) for k in range(rhs.shape[1])])

    out = pts.copy()
    out[free] = solved
    return out


def second_difference_energy(points: np.ndarray, mask: np.ndarray) -> float:
    """Sum of |s(t+1) - 2 s(t) + s(t-1)|^2 over the interior vertices t with mask[t] -- the
    roughness measure the smoothing brush should lower (end vertices have no second
    difference and never count)."""
    pts = check_points(points)
    m = check_mask(mask, len(pts), "mask")
    if len(pts) < 3:
        return 0.0
    d2 = pts[2:] - 2.0 * pts[1:-1] + pts[:-2]
    return float(np.sum(d2[m[1:-1]] ** 2))


@dataclass
class SmoothEnergy:
    """Second-difference energy before and after: brushed, outside and edge frames."""

    brushed_before: float
    brushed_after: float
    outside_before: float
    outside_after: float
    edge_before: float
    edge_after: float


@dataclass(kw_only=True)
class SmoothFigures(PathFigures):
    """A smooth brush's report block (`smooth_brush`): a path brush's and the energy."""

    weight: float
    energy: SmoothEnergy


class SmoothBrush(PathBrush):
    """`smooth`: the brushed stretch's detail damped by the weight (Eq. 25)."""

    name = "smooth"
    figures_type = SmoothFigures

    def moved_points(self, points, brushed, spec):
        return smooth_path(points, brushed, spec.weight)

    def figures(self, plan, goals, after_points, frame_time):
        before, mask = plan.target.points, plan.brushed
        # Outside: unbrushed frames whose second difference involves no brushed frame; edge:
        # the unbrushed frames next to a brushed one (where the smoothed stretch joins).
        near = mask.copy()
        near[1:] |= mask[:-1]
        near[:-1] |= mask[1:]
        edge = near & ~mask
        energy = SmoothEnergy(
            second_difference_energy(before, mask), second_difference_energy(after_points, mask),
            second_difference_energy(before, ~near), second_difference_energy(after_points, ~near),
            second_difference_energy(before, edge), second_difference_energy(after_points, edge))
        return path_figures(plan, after_points, frame_time, SmoothFigures, energy=energy)
