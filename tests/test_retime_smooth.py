"""Re-timing (Sec. 7.2, Eq. 23) and smoothing (Sec. 7.3, Eq. 25) brush math on polylines."""

from __future__ import annotations

import numpy as np
import pytest

from sketchimo_cli.brushes.linearize import linearize_parameters
from sketchimo_cli.brushes.mask import brushed_mask
from sketchimo_cli.brushes.retime import (
    ACCEL_PROMISE,
    brushed_duration,
    brushed_segments,
    peak_acceleration_ratio,
    retime_parameters,
    retime_warp,
    speed_ratio,
)
from sketchimo_cli.brushes.smooth import (
    DEFAULT_SMOOTH_WEIGHT,
    second_difference_energy,
    smooth_path,
)
from sketchimo_cli.motion.frames import true_runs
from sketchimo_cli.motion.speed import joint_speed as path_speed
from sketchimo_cli.sketch.matching import arc_parameters, sample_at


def line(xs) -> np.ndarray:
    """A straight path along x through the given abscissae."""
    xs = np.asarray(xs, dtype=float)
    return np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])


def distance_to_polyline(q: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each point of q to the polyline poly (independent of the module's helper)."""
    out = np.full(len(q), np.inf)
    for a, b in zip(poly[:-1], poly[1:]):
        ab = b - a
        len2 = ab @ ab
        t = np.zeros(len(q)) if len2 == 0 else np.clip((q - a) @ ab / len2, 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(q - (a + t[:, None] * ab), axis=1))
    return out


def mask_of(n: int, first: int, last: int) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[first:last + 1] = True
    return m


# --------------------------------------------------------------------------- brushing


def test_brushed_mask_uses_stroke_segments_not_just_vertices():
    path = np.array([[0, 0], [10, 0], [20, 0], [30, 0], [40, 0]], dtype=float)
    # A two-point stroke from (5, 3) to (25, 3): its vertices are >= 5 px from every path
    # vertex, but the segment passes 3 px above (10, 0) and (20, 0).
    stroke = np.array([[5, 3], [25, 3]], dtype=float)
    assert brushed_mask(path, stroke, 4.0).tolist() == [False, True, True, False, False]
    # (0, 0) is 5.83 px from the stroke's end (5, 3), (30, 0) 5.83 px from (25, 3).
    assert brushed_mask(path, stroke, 5.8).tolist() == [False, True, True, False, False]
    assert brushed_mask(path, stroke, 5.9).tolist() == [True, True, True, True, False]
    # The radius is inclusive: (10, 0) is exactly 3 px away.
    assert brushed_mask(path, stroke, 3.0).tolist() == [False, True, True, False, False]
    assert not brushed_mask(path, stroke, 2.999).any()


def test_brushed_mask_dab_and_two_stretches():
    path = np.column_stack([np.arange(10.0) * 10, np.zeros(10)])
    dab = np.array([[41.0, 1.0]])
    assert np.flatnonzero(brushed_mask(path, dab, 5.0)).tolist() == [4]
    # A stroke that dips to the path twice (at x = 20 and x = 70) brushes two separate runs.
    stroke = np.array([[15, 1], [25, 1], [30, 50], [60, 50], [65, 1], [75, 1]], dtype=float)
    mask = brushed_mask(path, stroke, 2.0)
    assert true_runs(mask) == [(2, 2), (7, 7)]
    # At 6 px the neighbours, 5.1 px from the dips' ends, join: (10, 0) from (15, 1) etc.
    assert true_runs(brushed_mask(path, stroke, 6.0)) == [(1, 3), (6, 8)]


def test_brushed_runs():
    m = np.array([0, 1, 1, 0, 1, 0, 1, 1], dtype=bool)
    assert true_runs(m) == [(1, 2), (4, 4), (6, 7)]
    assert true_runs(np.zeros(4, bool)) == []
    assert true_runs(np.ones(3, bool)) == [(0, 2)]
    assert true_runs(np.zeros(0, bool)) == []


def test_brushed_segments_need_both_vertices():
    m = np.array([0, 1, 1, 1, 0, 1, 0], dtype=bool)
    assert brushed_segments(m).tolist() == [False, True, True, False, False, False]


# --------------------------------------------------------------------------- linearize


def test_linearize_uneven_straight_line_by_hand():
    pts = line([0, 1, 3, 6, 10])
    np.testing.assert_allclose(arc_parameters(pts), [0, 0.1, 0.3, 0.6, 1.0])
    every = linearize_parameters(pts, np.ones(5, bool))
    np.testing.assert_allclose(every, [0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(sample_at(pts, every)[:, 0], [0, 2.5, 5, 7.5, 10])
    # A run over vertices 1..3: its ends (0.1, 0.6) stay, vertex 2 goes half way between.
    middle = linearize_parameters(pts, mask_of(5, 1, 3))
    np.testing.assert_allclose(middle, [0, 0.1, 0.35, 0.6, 1.0])
    # Nothing brushed, or a run too short to have an interior vertex: unchanged.
    np.testing.assert_allclose(linearize_parameters(pts, np.zeros(5, bool)), [0, .1, .3, .6, 1])
    np.testing.assert_allclose(linearize_parameters(pts, mask_of(5, 2, 3)), [0, .1, .3, .6, 1])


# --------------------------------------------------------------------------- retime


def swing(n: int = 121, period: float = 60.0, amp: float = 30.0) -> np.ndarray:
    """A hand swinging back and forth: the path turns back on itself every half period."""
    t = np.arange(n, dtype=float)
    return np.column_stack([amp * np.sin(2 * np.pi * t / period), 0.1 * t, np.zeros(n)])


def flat_middle(n: int = 241) -> np.ndarray:
    """A path at steady pace, nearly straight in the middle, curving towards its ends."""
    t = np.arange(n, dtype=float)
    return np.column_stack([t, 30 * ((t - n // 2) / (n // 2)) ** 4, np.zeros(n)])


@pytest.mark.parametrize("w", [2.0, 0.5])
def test_retime_plays_the_brushed_part_faster_or_slower(w):
    pts = flat_middle()
    brushed = mask_of(241, 100, 140)
    times, _ = retime_warp(pts, brushed, w)
    ratio = speed_ratio(brushed, times)
    before, after = brushed_duration(brushed, times)
    assert before == 40.0 and ratio == pytest.approx(before / after)
    assert (ratio >= 1.25) if w > 1 else (ratio <= 1 / 1.25), ratio
    # The rest absorbs it: the range keeps its ends and its length, time runs forward.
    assert times[0] == 0.0 and times[-1] == 240.0 and len(times) == 241
    assert np.all(np.diff(times) > 0)
    new = sample_at(pts, retime_parameters(pts, brushed, w))
    assert distance_to_polyline(new, pts).max() <= 1e-9
    assert peak_acceleration_ratio(pts, new) <= ACCEL_PROMISE


def test_retime_keeps_turns_smooth():
    """A brushed stretch over a swing's turn: Eq. 23's in-place step scaling reverses the hand
    within one frame there (11x the input's acceleration on the walk example); the warp keeps
    the turn as smooth as it was, within the promised bound."""
    pts = swing()
    brushed = mask_of(121, 35, 55)                  # the turn at t = 45 inside
    for w in (2.0, 3.0, 0.5):
        times, applied = retime_warp(pts, brushed, w)
        assert peak_acceleration_ratio(pts, _at(pts, times)) <= ACCEL_PROMISE, w
        assert np.all(np.diff(times) > 0)
        ratio = speed_ratio(brushed, times)
        assert (1.0 < ratio <= w) if w > 1 else (w <= ratio < 1.0), (w, ratio)
    # What in-place step scaling (Eq. 23) does to the same turn, for comparison.
    sigma = np.diff(arc_parameters(pts))
    steps = sigma * np.where(brushed_segments(brushed), 2.0, 1.0)
    inplace = sample_at(pts, np.concatenate(([0.0], np.cumsum(steps))) / steps.sum())
    assert peak_acceleration_ratio(pts, inplace) > 3 * ACCEL_PROMISE


def test_retime_weight_is_limited_on_a_short_range():
    """A short range leaves no room to reach 3x and come back: the weight is reduced until
    the acceleration bound holds (the brush warns with the applied weight)."""
    pts = flat_middle(61)
    brushed = mask_of(61, 22, 38)
    times, applied = retime_warp(pts, brushed, 3.0)
    assert 1.0 < applied < 3.0
    assert peak_acceleration_ratio(pts, _at(pts, times)) <= ACCEL_PROMISE
    assert np.all(np.diff(times) > 0)


def test_retime_keeps_held_frames_held():
    """Zero-length segments (a planted foot) near the range's ends stay zero length."""
    pts = line([0, 0, 0, 1, 2, 3, 4, 5, 6, 6, 6])
    params = retime_parameters(pts, mask_of(11, 3, 7), 2.5)
    d = np.diff(params)
    assert d[0] == 0.0 and d[1] == 0.0 and d[-1] == 0.0 and d[-2] == 0.0
    assert np.all(d >= 0)


def test_retime_trivial_cases():
    pts = line(np.arange(6.0))
    base = arc_parameters(pts)
    np.testing.assert_allclose(retime_parameters(pts, np.zeros(6, bool), 2.0), base)
    np.testing.assert_allclose(retime_parameters(pts, np.ones(6, bool), 2.0), base)
    np.testing.assert_allclose(retime_parameters(pts, mask_of(6, 2, 2), 2.0), base)  # 1 vertex
    np.testing.assert_allclose(retime_parameters(pts, mask_of(6, 1, 4), 1.0), base)
    still = np.zeros((4, 3))
    np.testing.assert_allclose(retime_parameters(still, np.ones(4, bool), 2.0),
                               np.linspace(0, 1, 4))
    np.testing.assert_allclose(sample_at(still, [0, 0.5, 1]), np.zeros((3, 3)))


def _at(pts: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The path at fractional frames, linear between frames (independent of the module)."""
    idx = np.arange(len(pts), dtype=float)
    return np.column_stack([np.interp(times, idx, pts[:, d]) for d in range(3)])


# --------------------------------------------------------------------------- speed


def test_path_speed_by_hand():
    pts = line([0, 1, 3, 6, 10])
    # ends one-sided: 1/dt and 4/dt; inside central: (3-0)/2, (6-1)/2, (10-3)/2 per dt.
    np.testing.assert_allclose(path_speed(pts, 0.5), [2.0, 3.0, 5.0, 7.0, 8.0])
    assert path_speed(pts[:1], 0.5).tolist() == [0.0]


# --------------------------------------------------------------------------- smoothing


def noisy_sine(seed: int = 11):
    n = 120
    t = np.arange(n, dtype=float)
    clean = np.column_stack([2.0 * t, 50 * np.sin(2 * np.pi * t / 120),
                             10 * np.cos(2 * np.pi * t / 60)])
    brushed = mask_of(n, 40, 79)                   # a 40-point stretch
    noisy = clean.copy()
    noisy[brushed] += np.random.default_rng(seed).normal(0.0, 1.5, (40, 3))
    return clean, noisy, brushed


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_smooth_removes_noise_and_leaves_the_rest(seed):
    clean, noisy, brushed = noisy_sine(seed)
    out = smooth_path(noisy, brushed, DEFAULT_SMOOTH_WEIGHT)
    ratio = second_difference_energy(noisy, brushed) / second_difference_energy(out, brushed)
    assert ratio >= 4.0
    extent = np.ptp(noisy, axis=0).max()
    moved = np.linalg.norm(out - noisy, axis=1)[~brushed].max()
    assert moved <= 0.01 * extent
    np.testing.assert_array_equal(out[[0, -1]], noisy[[0, -1]])


def test_smooth_weight_controls_power():
    _, noisy, brushed = noisy_sine()
    energies = [second_difference_energy(smooth_path(noisy, brushed, w), brushed)
                for w in (0.5, 1.0, 2.0, 3.0, 6.0)]
    assert all(a > b for a, b in zip(energies, energies[1:]))


def test_smooth_ends_fixed_when_brushed_and_trivial_cases():
    _, noisy, _ = noisy_sine()
    everything = np.ones(len(noisy), bool)
    out = smooth_path(noisy, everything, 3.0)
    np.testing.assert_array_equal(out[[0, -1]], noisy[[0, -1]])
    assert second_difference_energy(out, everything) < second_difference_energy(noisy, everything)
    np.testing.assert_array_equal(smooth_path(noisy, np.zeros(len(noisy), bool), 3.0), noisy)
    short = noisy[:2]
    np.testing.assert_array_equal(smooth_path(short, np.ones(2, bool), 3.0), short)


def _smooth_by_sparse_lu(points, mask, w):
    """Eq. 25's normal equations assembled and solved with scipy.sparse (the reference)."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = len(points)
    rows = np.repeat(np.arange(n - 2), 3)
    cols = (np.arange(n - 2)[:, None] + np.arange(3)[None, :]).ravel()
    lap = sp.csr_matrix((np.tile([-0.5, 1.0, -0.5], n - 2), (rows, cols)), shape=(n - 2, n))
    inner = mask[1:-1]
    w2 = np.where(inner, 1.0 + w * w, 1.0)
    target = (lap @ points) / w2[:, None]
    w2 = np.where(~inner & (mask[:-2] | mask[2:]), 1.0 + w * w, w2)
    free = np.flatnonzero(mask & (np.arange(n) > 0) & (np.arange(n) < n - 1))
    fixed = np.setdiff1d(np.arange(n), free)
    lf, lx = lap[:, free], lap[:, fixed]
    normal = (lf.T @ sp.diags(w2) @ lf).tocsc()
    rhs = lf.T @ (w2[:, None] * (target - lx @ points[fixed]))
    out = points.copy()
    out[free] = splu(normal).solve(np.asarray(rhs))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_smooth_banded_solve_equals_a_sparse_lu(seed):
    """The banded Cholesky over the brushed vertices (gaps in the mask included: its free
    vertices are then 2 or more apart) gives the sparse LU's solution."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 400))
    pts = np.cumsum(rng.normal(size=(n, 3)), axis=0) * 10.0
    mask = rng.random(n) < rng.uniform(0.2, 0.95)
    if not mask[1:-1].any():
        mask[n // 2] = True
    w = float(rng.uniform(0.3, 6.0))
    np.testing.assert_allclose(smooth_path(pts, mask, w), _smooth_by_sparse_lu(pts, mask, w),
                               rtol=1e-10, atol=1e-9)


def test_smooth_leaves_a_straight_evenly_sampled_line():
    pts = line(np.arange(12.0) * 2)
    np.testing.assert_allclose(smooth_path(pts, mask_of(12, 3, 8), 5.0), pts, atol=1e-9)


def test_second_difference_energy_by_hand():
    pts = line([0, 1, 3, 6, 10])                   # second differences at 1, 2, 3: 1, 1, 1
    assert second_difference_energy(pts, np.ones(5, bool)) == pytest.approx(3.0)
    assert second_difference_energy(pts, mask_of(5, 0, 1)) == pytest.approx(1.0)
    assert second_difference_energy(pts, mask_of(5, 4, 4)) == 0.0


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_non_positive_parameters_raise(bad):
    pts = line(np.arange(5.0))
    m = np.ones(5, bool)
    with pytest.raises(ValueError, match="weight must be a finite number > 0"):
        retime_parameters(pts, m, bad)
    with pytest.raises(ValueError, match="weight must be a finite number > 0"):
        smooth_path(pts, m, bad)
    with pytest.raises(ValueError, match="radius_px must be a finite number > 0"):
        brushed_mask(pts[:, :2], pts[:2, :2], bad)
    with pytest.raises(ValueError, match="frame_time must be a finite number > 0"):
        path_speed(pts, bad)


def test_shape_errors():
    pts = line(np.arange(5.0))
    with pytest.raises(ValueError, match="brushed must be a boolean array of length 5"):
        retime_parameters(pts, np.ones(4, bool), 2.0)
    with pytest.raises(ValueError, match=r"points must be an \(n x 3\) array"):
        smooth_path(pts[:, :2], np.ones(5, bool), 2.0)
    with pytest.raises(ValueError, match="stroke_px must have at least one point"):
        brushed_mask(pts[:, :2], np.zeros((0, 2)), 1.0)
