"""Issue 16's single-edit speed work gives what the slower code gave: the banded displacement
fit against the dense normal equations, the farthest-distance refinement against every
query measured, the batched Newton's kernel maps no wider than the frames. (Timings are
measured by `make bench`, never asserted here.)"""

from __future__ import annotations

import numpy as np
import pytest

from sketchimo_cli.solve import displacement as disp


def _dense_fit(frames, values, first, last, intervals, fps, smooth, damping, weights):
    """The normal equations built and solved densely (the fit before issue 16's banding)."""
    basis = disp.basis_matrix(frames, first, last, intervals)
    dense = disp.basis_matrix(np.arange(first, last + 1), first, last, intervals)
    curvature = np.diff(dense, 2, axis=0)
    if damping is not None:
        curvature = curvature * np.sqrt(np.asarray(damping, dtype=float)[1:-1])[:, None]
    short = (last - first) < disp.SHORT_RANGE_S * fps
    penalty = disp.CURVATURE_PENALTY_60FPS * (fps / 60.0) ** 4 if smooth and not short else 0.0
    weighted = basis if weights is None else basis * np.asarray(weights, dtype=float)[:, None]
    lhs = weighted.T @ basis + penalty * curvature.T @ curvature \
        + disp.RIDGE * np.eye(basis.shape[1])
    return np.linalg.solve(lhs, weighted.T @ values)


@pytest.mark.parametrize("seed", range(3))
def test_banded_fit_is_the_dense_fit(seed):
    rng = np.random.default_rng(seed)
    for _ in range(8):
        first = int(rng.integers(0, 40))
        last = first + int(rng.integers(110, 700))
        fps = float(rng.choice([24.0, 30.0, 60.0, 120.0]))
        intervals = disp.level_intervals(int(rng.integers(2, 7)), first, last, fps)
        frames = np.arange(first + 1, last)
        values = rng.normal(size=(len(frames), int(rng.integers(1, 10))))
        smooth = bool(rng.random() < 0.8)
        damping = rng.random(last - first + 1) if rng.random() < 0.4 else None
        weights = rng.random(len(frames)) ** 4 if rng.random() < 0.5 else None
        args = (frames, values, first, last, intervals, fps, smooth, damping, weights)
        want = _dense_fit(*args)
        got = disp.fit_displacement(*args)
        assert got.shape == want.shape
        at = np.arange(first - 3, last + 4)
        ref = disp.basis_matrix(at, first, last, intervals) @ want
        out = disp.evaluate_displacement(got, at, first, last, intervals)
        assert np.abs(out - ref).max() <= 1e-9 * np.abs(ref).max()
        assert not out[at <= first].any() and not out[at >= last].any()


def test_banded_cholesky_solves_a_banded_system():
    rng = np.random.default_rng(7)
    for n, u in ((1, 0), (5, 2), (31, 5), (32, 5), (33, 5), (250, 6), (600, 3)):
        a = np.zeros((n, n))
        for d in range(u + 1):
            band = rng.normal(size=n - d)
            a[np.arange(d, n), np.arange(n - d)] = band
        a = a @ a.T   # SPD with half-bandwidth 2u
        a += 1e-3 * np.eye(n)
        lower = np.zeros((2 * u + 1, n))
        for d in range(2 * u + 1):
            lower[d, :n - d] = np.diag(a, -d)
        rhs = rng.normal(size=(n, 3))
        x = disp.solve_banded_spd_lower(lower, rhs)
        assert np.allclose(a @ x, rhs, rtol=1e-8, atol=1e-8 * np.abs(rhs).max())


def test_small_fits_keep_the_dense_solve_exactly():
    """At most DENSE_MAX basis functions (short ranges, coarse levels) the fit is the dense
    one, bit for bit."""
    rng = np.random.default_rng(2)
    first, last = 10, 70
    frames = np.arange(first + 1, last)
    values = rng.normal(size=(len(frames), 6))
    for level in (1, 2, 3):
        intervals = disp.level_intervals(level, first, last, 30.0)
        assert intervals - 3 <= disp.DENSE_MAX
        args = (frames, values, first, last, intervals, 30.0, True, None, None)
        assert np.array_equal(disp.fit_displacement(*args), _dense_fit(*args))


def test_farthest_distance_refines_to_the_exact_figure():
    """Dense near curves (every query within a pixel, the stride's neighbours 4 px apart):
    the refinement rounds give the largest nearest distance exactly."""
    from sketchimo_cli.sketch.curves import farthest_distance, nearest_distances
    from sketchimo_cli.sketch.matching import densify

    rng = np.random.default_rng(5)
    s = np.linspace(0.0, 9.0, 700)
    a = densify(np.c_[500 * s, 160 * np.sin(1.3 * s)])
    for noise in (0.05, 0.4, 1.5):
        b = densify(np.c_[500 * s + rng.normal(size=700) * noise,
                          160 * np.sin(1.3 * s) + rng.normal(size=700) * noise])
        for queries, sets in ((a, [b]), (b, [a]), (b, [a, a[::-1] + 0.3])):
            want = np.min([nearest_distances(queries, p, cell=2.0) for p in sets], axis=0).max()
            assert farthest_distance(queries, sets) == want


def test_newton_maps_no_wider_than_the_frames():
    """A subset of the frames runs through a map of at most the frames (a power of two
    above them was built and evaluated for nothing)."""
    import casadi as ca

    from sketchimo_cli.solve.newton import BatchKernel

    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 1)
    kernel = BatchKernel(ca.Function("k", [z, p], [ca.vertcat(z[0] * p, z[1] ** 2)]), 600)
    kernel.set_params(np.arange(600.0)[:, None])
    rows = np.arange(3, 600)
    out = kernel(np.ones((len(rows), 2)), rows)[0]
    assert max(kernel._maps) <= 600
    assert np.array_equal(out[:, 0, 0], rows.astype(float))
