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


def test_quantiles_are_numpys_bit_for_bit():
    from sketchimo_cli.quantiles import median, percentile

    rng = np.random.default_rng(11)
    for _ in range(400):
        shape = tuple(int(x) for x in rng.integers(1, 8, size=int(rng.integers(1, 4))))
        a = rng.normal(size=shape) * 10 ** rng.uniform(-3, 3)
        if rng.random() < 0.3:
            a = np.round(a, 1)   # ties
        if rng.random() < 0.05:
            a.flat[int(rng.integers(0, a.size))] = np.nan
        axis = None if rng.random() < 0.3 else int(rng.integers(0, a.ndim))
        q = float(rng.choice([0.0, 2.0, 5.0, 50.0, 97.3, 100.0, rng.uniform(0, 100)]))
        for want, got in ((np.percentile(a, q, axis=axis), percentile(a, q, axis)),
                          (np.median(a, axis=axis), median(a, axis))):
            assert type(got) is type(want) and np.shape(got) == np.shape(want)
            assert np.array_equal(np.asarray(got), np.asarray(want), equal_nan=True)


UNLOADED = ("numpy.ma", "subprocess", "hashlib", "difflib", "importlib.resources", "zipfile")


@pytest.mark.parametrize("spec", ["wave_hand_path", "walk_arm_swing", "jump_body_line",
                                  "wave_pinned_hand"])
def test_an_edit_loads_no_numpy_ma_subprocess_nor_openssl(spec):
    """What an edit (the editor's import, one job and its golden check) does without: numpy
    2.x's median, percentile, unique and union1d load numpy.ma (10-30 ms a process); the
    kernel cache imports subprocess only to compile (3-5 ms); hashlib loads OpenSSL (3-8 ms)
    where inputs are small; difflib only suggests names in errors; importlib.resources and
    its zipfile reader only read files beside the modules (issue 16). A planted path's
    spread along its stroke too."""
    import json
    import os
    import subprocess
    import sys

    from .conftest import ROOT

    clip = {"wave": "wave.bvh", "walk": "walk.bvh", "jump": "jump.bvh"}[spec.split("_")[0]]
    clip = str(ROOT / "sample_motions" / clip)
    code = ("import sys, json; import numpy as np; from sketchimo_cli.api import edit_clip; "
            "from sketchimo_cli.job import check_against_golden; "
            "from sketchimo_cli.sketch.matching import spread_still; "
            f"out = edit_clip({clip!r}, "
            f"{str(ROOT / 'stroke_specs' / 'examples' / (spec + '.yaml'))!r}); "
            f"assert check_against_golden(out.bvh_text, {clip!r}, 1e-9)['max'] > 0; "
            "assert spread_still(np.array([[0, 0], [0.2, 0.1], [0.3, 0], [1.5, 0.1]]), "
            "np.array([[0.0, 0.0], [42.0, 0.0], [0.0, 3.0]])) is not None; "
            f"print(json.dumps([m for m in {UNLOADED!r} if m in sys.modules]))")
    # interpreted kernels: no C compile (which needs subprocess) on a fresh cache
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={**os.environ, "SKETCHIMO_JIT": "0"}).stdout
    assert json.loads(out.splitlines()[-1]) == []


def test_world_transforms_of_some_joints_are_the_whole_skeletons():
    from sketchimo_cli.motion.bvh import read_bvh
    from sketchimo_cli.motion.kinematics import (
        local_rotations,
        local_translations,
        world_transforms,
    )

    from .conftest import ROOT

    motion = read_bvh(ROOT / "sample_motions" / "walk.bvh")
    sk, values = motion.skeleton, motion.values[10:40]
    pos, rot = world_transforms(sk, local_rotations(sk, values), local_translations(sk, values))
    hand = sk.index[[n for n in sk.names if "Hand" in n][0]]
    joints = sorted([hand, *sk.ancestors(hand)])
    lrot = np.full((len(values), len(sk), 3, 3), np.nan)
    lrot[:, joints] = local_rotations(sk, values, joints)
    p, r = world_transforms(sk, lrot, local_translations(sk, values), joints=joints)
    assert np.array_equal(p[:, joints], pos[:, joints])
    assert np.array_equal(r[:, joints], rot[:, joints])


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="glibc mallopt")
def test_clip_sized_arrays_reuse_heap_pages():
    """After sketchimo_cli.motion is imported, a freed 4 MB array's pages are reused by the
    next one (glibc would map and trim them afresh: page faults every time); with
    SKETCHIMO_MALLOC=0 they are not (the check itself is sound)."""
    import os
    import subprocess
    import sys

    code = ("import resource, numpy as np, sketchimo_cli.motion\n"
            "a = np.ones(1 << 19); del a\n"
            "before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
            "for _ in range(5):\n"
            "    a = np.ones(1 << 19); del a\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)\n")

    def faults(**env) -> int:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, env={**os.environ, **env}).stdout
        return int(out.split()[-1])

    if "MALLOC_MMAP_THRESHOLD_" in os.environ or "MALLOC_TRIM_THRESHOLD_" in os.environ:
        pytest.skip("the environment sets glibc's malloc thresholds itself")
    assert faults() < 100      # 0 here
    assert faults(SKETCHIMO_MALLOC="0") > 300   # 500 here (glibc trims the freed top)


def test_stroke_places_do_not_depend_on_the_chunk():
    """The timing figure's chunking is for the cache (1 << 14 point-stretch pairs a pass,
    3x faster than 1 << 18 at 600 frames): the places are the same at any chunk."""
    import sketchimo_cli.sketch.matching as matching

    rng = np.random.default_rng(4)
    s = np.linspace(0.0, 1.0, 1201)
    stroke = np.c_[1100 * s, 80 * np.sin(9 * s)] + rng.normal(size=(1201, 2)) * 0.3
    points = stroke[::2][:600] + rng.normal(size=(600, 2))
    expected = np.linspace(0.0, 1.0, 600)
    got = matching.stroke_places(stroke, points, expected)
    saved = matching.PLACE_CHUNK
    try:
        for chunk in (1, 1 << 10, 1 << 18, 1 << 22):
            matching.PLACE_CHUNK = chunk
            assert np.array_equal(matching.stroke_places(stroke, points, expected), got)
    finally:
        matching.PLACE_CHUNK = saved


def test_edit_runs_without_the_cyclic_collector_and_restores_it(tmp_path, monkeypatch):
    """`sketchimo edit` is one short job: the cyclic collector is off while it runs (it
    traversed the editor's objects for 50-80 ms of a 600-frame edit) and back after, not
    frozen, in a process that goes on (here: the test's)."""
    import gc

    from click.testing import CliRunner

    import sketchimo_cli.api as api
    from sketchimo_cli.cli import main

    from .conftest import ROOT

    seen = []
    run_job = api.run_job

    def spy(*args, **kwargs):
        seen.append(gc.isenabled())
        return run_job(*args, **kwargs)

    monkeypatch.setattr(api, "run_job", spy)
    frozen = gc.get_freeze_count()
    assert gc.isenabled()
    result = CliRunner().invoke(main, [
        "edit", str(ROOT / "sample_motions" / "wave.bvh"),
        str(ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"),
        "-o", str(tmp_path / "out.bvh"), "-q"])
    assert result.exit_code == 0, result.output
    assert seen == [False]
    assert gc.isenabled() and gc.get_freeze_count() == frozen


def _viterbi_reference(self, chosen, raw, current, proper, frames, cols):
    """Motion._without_new_steps as it was (numpy per step), the reference."""
    from sketchimo_cli.motion.motion import _wrapped_near

    before = self.values[frames[0] - 1, cols] if frames[0] > 0 else None
    after = self.values[frames[-1] + 1, cols] if frames[-1] + 1 < self.num_frames else None
    ref = np.vstack([r for r in (before, current, after) if r is not None])
    out = np.vstack([r for r in (before, chosen, after) if r is not None])
    had = np.abs(np.diff(ref, axis=0)) > 180.0
    if not np.any((np.abs(np.diff(out, axis=0)) > 180.0) & ~had):
        return chosen
    second = np.stack([raw[:, 0] + 180.0, (-raw[:, 1] if proper else 180.0 - raw[:, 1]),
                       raw[:, 2] + 180.0], axis=1)
    options = np.stack([_wrapped_near(raw, current), _wrapped_near(second, current)], axis=1)
    if before is not None:
        options = np.concatenate([np.repeat(before[None, None], 2, axis=1), options])
    if after is not None:
        options = np.concatenate([options, np.repeat(after[None, None], 2, axis=1)])
    unary = np.sum((options - ref[:, None, :]) ** 2, axis=2)
    if before is not None:
        unary[0, 1] = np.inf
    if after is not None:
        unary[-1, 1] = np.inf
    cost, back = unary[0].copy(), []
    for k in range(1, len(options)):
        steps = np.abs(options[k][None, :, :] - options[k - 1][:, None, :]) > 180.0
        bad = np.any(steps & ~had[k - 1][None, None, :], axis=2)
        total = cost[:, None] + np.where(bad, 1e12, 0.0)
        back.append(np.argmin(total, axis=0))
        cost = total[back[-1], [0, 1]] + unary[k]
    pick = [int(np.argmin(cost))]
    for b in reversed(back):
        pick.append(int(b[pick[-1]]))
    pick = pick[::-1]
    path = options[np.arange(len(options)), pick]
    lo = 1 if before is not None else 0
    return path[lo:lo + len(chosen)]


def test_euler_branch_choice_is_the_per_step_recursions(monkeypatch):
    """Near gimbal lock set_rotations picks each frame's Euler branch by a two-state
    recursion (now in plain floats after one numpy pass): the same values as the numpy
    recursion per step, bit for bit, on seeded frames that need it."""
    from sketchimo_cli.motion import motion as module
    from sketchimo_cli.motion.bvh import read_bvh
    from sketchimo_cli.motion.rotations import euler_matrices

    from .conftest import ROOT

    clip = read_bvh(ROOT / "sample_motions" / "walk.bvh")
    sk = clip.skeleton
    joints = [j for j in range(len(sk)) if len(sk.joints[j].rotation_order) == 3]
    rng = np.random.default_rng(8)
    runs = 0
    for _ in range(300):
        n = int(rng.integers(2, 60))
        first = int(rng.integers(1, clip.num_frames - n - 1))
        frames = np.arange(first, first + n)
        j = joints[int(rng.integers(0, len(joints)))]
        cols = sk.rotation_columns(j)
        angles = np.stack([np.cumsum(rng.normal(scale=40, size=n)),
                           90 + rng.normal(scale=float(rng.choice([0.01, 1.0, 5.0])), size=n),
                           np.zeros(n)], axis=1)
        angles[:, 2] = -angles[:, 0] + rng.normal(scale=3, size=n)
        noise = rng.normal(scale=float(rng.choice([2.0, 20.0, 60.0])), size=angles.shape)
        mats = euler_matrices(sk.joints[j].rotation_order,
                              np.radians(angles + noise * (rng.random(angles.shape) < 0.3)).T)
        got, want = (module.Motion(sk, clip.values.copy(), clip.frame_time) for _ in range(2))
        got.values[np.ix_(frames, cols)] = want.values[np.ix_(frames, cols)] = angles
        got.set_rotations(j, frames, mats)
        with monkeypatch.context() as patch:
            patch.setattr(module.Motion, "_without_new_steps", _viterbi_reference)
            calls = []
            patch.setattr(module, "_wrapped_near",
                          lambda *a, calls=calls, wrapped=module._wrapped_near:
                          calls.append(1) or wrapped(*a))
            want.set_rotations(j, frames, mats)
        runs += bool(calls)
        assert np.array_equal(got.values, want.values)
    assert runs >= 20   # the recursion ran on that many of them


def test_a_dask_worker_that_loaded_numpy_first_gets_single_threaded_blas():
    """`dask worker` imports numpy before its preload: the preload tells the loaded
    OpenBLAS itself to run one thread (the environment variable is read only at load)."""
    import json
    import os
    import subprocess
    import sys

    code = ("import ctypes, json, numpy\n"
            "from sketchimo_cli.blas import loaded_openblas\n"
            "libs = [ctypes.CDLL(p) for p in loaded_openblas()]\n"
            "get = [getattr(l, n) for l in libs for n in ('scipy_openblas_get_num_threads64_',"
            " 'openblas_get_num_threads64_', 'openblas_get_num_threads') if hasattr(l, n)]\n"
            "before = get[0]() if get else None\n"
            "from sketchimo_cli.dask_worker import dask_setup\n"
            "dask_setup(None)\n"
            "print(json.dumps([before, get[0]() if get else None]))\n")
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                        "SKETCHIMO_BLAS_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env).stdout
    before, after = json.loads(out.splitlines()[-1])
    if before is None:
        pytest.skip("numpy's BLAS here is not an OpenBLAS found among the mapped libraries")
    if before <= 1:
        pytest.skip("one CPU: OpenBLAS runs one thread anyway")
    assert after == 1
