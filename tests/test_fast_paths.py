"""The fast paths of issue 16 give what the slow ones gave: numpy rotations against scipy's,
the numpy B-spline basis against scipy's, numpy's number parser against float(), the numpy
curve numerics (spline, banded solve, nearest distances) against scipy's, and the light
start-up (no solver stack for --help, info, validate; no scipy for a path edit)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.interpolate import BSpline
from scipy.spatial.transform import Rotation

from sketchimo_cli.errors import BVHError
from sketchimo_cli.motion import rotations as rot
from sketchimo_cli.motion.bvh import parse_bvh
from sketchimo_cli.motion.kinematics import local_rotations
from sketchimo_cli.solve.displacement import basis_matrix

ORDERS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]


def test_rotation_helpers_match_scipy():
    r = Rotation.random(500, random_state=3)
    m = r.as_matrix()
    assert np.allclose(rot.rotvec_from_matrix(m), r.as_rotvec(), atol=1e-12)
    v = np.random.default_rng(0).normal(size=(500, 3)) * np.repeat([1e-6, 1e-2, 1, 3], 125)[:, None]
    assert np.allclose(rot.matrix_from_rotvec(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-14)
    p, q = Rotation.random(50, random_state=4), Rotation.random(50, random_state=5)
    prod = rot.matrix_from_quat(rot.quat_multiply(p.as_quat(), q.as_quat()))
    assert np.allclose(prod, (p * q).as_matrix(), atol=1e-14)


def test_slerp_composition_and_angle_match_scipy():
    """The quaternion helpers a time stretch, a twist and a pin use, against scipy's Slerp,
    Rotation products and magnitude()."""
    from scipy.spatial.transform import Slerp

    keys = Rotation.random(60, random_state=11)
    keys = Rotation.concatenate([keys, keys[-1] * Rotation.from_rotvec([[1e-5, 0, 0]]),
                                 Rotation.from_rotvec([[0, 3.1, 0]])])  # tiny, near-pi turns
    times = np.arange(len(keys), dtype=float)
    at = np.sort(np.random.default_rng(2).uniform(0, len(keys) - 1, 700))
    at[:3] = [0.0, 5.0, len(keys) - 1.0]
    key = np.searchsorted(times, at) - 1
    key[at == 0.0] = 0
    q = keys.as_quat()
    mine = rot.matrix_from_quat(rot.quat_slerp(q[key], q[key + 1], at - times[key]))
    assert np.allclose(mine, Slerp(times, keys)(at).as_matrix(), rtol=0, atol=1e-12)
    p, r = Rotation.random(80, random_state=4), Rotation.random(80, random_state=5)
    both = rot.quat_compose(rot.quat_conjugate(p.as_quat()), r.as_quat())
    assert np.allclose(rot.matrix_from_quat(both), (p.inv() * r).as_matrix(), atol=1e-14)
    assert np.allclose(np.linalg.norm(both, axis=1), 1.0, atol=1e-15)
    assert np.allclose(rot.rotation_angle(both), (p.inv() * r).magnitude(), atol=1e-12)


@pytest.mark.parametrize("n", [4, 5, 9, 61])
def test_spline_at_matches_scipy_cubic_spline_anywhere(n):
    from scipy.interpolate import CubicSpline

    from sketchimo_cli.sketch.curves import spline_at

    y = np.cumsum(np.random.default_rng(n).normal(size=(n, 3)) * 20, axis=0)
    t = np.r_[0.0, np.sort(np.random.default_rng(n + 1).uniform(0, n - 1, 300)), n - 1.0]
    want = CubicSpline(np.arange(n, dtype=float), y, axis=0)(t)
    assert np.allclose(spline_at(y, t), want, rtol=0, atol=1e-10)


def test_resample_range_matches_scipy_slerp_and_spline():
    """A time stretch's resampling (numpy) gives what scipy's Slerp and CubicSpline gave."""
    from pathlib import Path

    from scipy.interpolate import CubicSpline
    from scipy.spatial.transform import Slerp

    from sketchimo_cli.motion.bvh import read_bvh
    from sketchimo_cli.motion.resample import resample_range

    motion = read_bvh(Path(__file__).resolve().parents[1] / "sample_motions" / "walk.bvh")
    sk = motion.skeleton
    first, last = 20, 60
    times = np.linspace(first, last, 97)
    out = resample_range(motion, first, last, times)
    old = motion.values[first:last + 1]
    frames = np.arange(first, last + 1, dtype=float)
    before, after = local_rotations(sk, old), local_rotations(sk, out.values[first:first + 97])
    for j, joint in enumerate(sk.joints):
        if len(joint.rotation_order) == 3:
            want = Slerp(frames, Rotation.from_matrix(before[:, j]))(times).as_matrix()
            assert np.allclose(after[:, j], want, rtol=0, atol=1e-9), joint.name
        cols = sk.position_columns(j)
        if cols:
            idx = [cols[a] for a in sorted(cols)]
            want = CubicSpline(frames, old[:, idx], axis=0)(times)
            assert np.allclose(out.values[first:first + 97, idx], want, rtol=0, atol=1e-9)


def test_gaussian_filter_matches_scipy_ndimage():
    from scipy.ndimage import gaussian_filter1d

    from sketchimo_cli.brushes.exaggerate import gaussian_filter_nearest

    rng = np.random.default_rng(8)
    for n in (2, 3, 17, 400):
        for sigma in (0.3, 1.0, 2.5, 7.3, 30.0):  # radius beyond the path too
            x = np.cumsum(rng.normal(size=(n, 3)), axis=0) * 10
            want = gaussian_filter1d(x, sigma, axis=0, mode="nearest", truncate=4.0)
            assert np.allclose(gaussian_filter_nearest(x, sigma), want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_euler_round_trip_every_order(order):
    r = Rotation.random(300, random_state=7)
    angles = rot.euler_from_matrix(r.as_matrix(), order)
    assert np.allclose(angles, r.as_euler(order), atol=1e-12)
    assert np.allclose(rot.euler_matrices(order, angles.T), r.as_matrix(), atol=1e-14)
    # gimbal lock: the middle angle at its singular value still gives the same rotation
    middle = 0.0 if order[0] == order[2] else np.pi / 2
    locked = Rotation.from_euler(order, [[0.4, middle, -0.3], [0.1, -middle, 0.7]])
    back = rot.euler_matrices(order, rot.euler_from_matrix(locked.as_matrix(), order).T)
    assert np.allclose(back, locked.as_matrix(), atol=1e-12)


def test_local_rotations_match_scipy_euler():
    text = ("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
            "Zrotation Xrotation Yrotation\n JOINT b\n {\n  OFFSET 0 1 0\n  CHANNELS 2 "
            "Yrotation Xrotation\n  End Site\n  {\n   OFFSET 0 1 0\n  }\n }\n}\nMOTION\n"
            "Frames: 2\nFrame Time: 0.1\n0 0 0 10 20 30 40 50\n1 2 3 -170 89.9 5 -5 180\n")
    motion = parse_bvh(text)
    mats = local_rotations(motion.skeleton, motion.values)
    for f, row in enumerate(motion.values):
        assert np.allclose(mats[f, 0], Rotation.from_euler("ZXY", row[3:6], degrees=True)
                           .as_matrix(), atol=1e-14)
        assert np.allclose(mats[f, 1], Rotation.from_euler("YX", row[6:8], degrees=True)
                           .as_matrix(), atol=1e-14)


def test_basis_matrix_matches_scipy_design_matrix():
    for first, last, intervals in [(0, 59, 8), (1000, 1599, 150), (3, 10, 4), (5, 17, 12)]:
        t = np.concatenate([np.arange(first - 2, last + 3), np.linspace(first, last, 97)])
        step = (last - first) / intervals
        knots = first + step * np.arange(-3, intervals + 4)
        inside = (t > first) & (t < last)
        ref = np.zeros((len(t), intervals - 3))
        ref[inside] = BSpline.design_matrix(t[inside], knots, 3).toarray()[:, 3:-3]
        assert np.allclose(basis_matrix(t, first, last, intervals), ref, atol=1e-12)


HEADER = ("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
          " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n")


def test_numbers_parse_as_float_does():
    tokens = ["0.1", "-0", "1e-5", "+3.25", "123456789.123456789", "5E+2"]
    motion = parse_bvh(HEADER + " ".join(tokens[:3]) + "\n" + "\t".join(tokens[3:]) + "\n")
    assert motion.values.ravel().tolist() == [float(t) for t in tokens]


@pytest.mark.parametrize("row, message, line", [
    ("1 2\n4 5 6\n", "data line has 2 values, expected 3", 14),
    ("1 2 3\n4 x 6\n", "motion value: 'x' is not a number", 15),
    ("1 nan 3\n4 5 6\n", "motion value: 'nan' is not a finite number", 14),
    ("1 2 3\n4 5 # 6\n", "data line has 4 values, expected 3", 15),
])
def test_bad_numbers_name_their_line(row, message, line):
    with pytest.raises(BVHError) as err:
        parse_bvh(HEADER + row, "clip.bvh")
    assert message in str(err.value) and err.value.line == line


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\nprint(' '.join("
                          "sys.modules))"], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


def test_cli_start_up_loads_no_solver_stack():
    loaded = _modules_after("import sys; sys.argv = ['sketchimo', '--help']\n"
                            "from sketchimo_cli.cli import main\n"
                            "try:\n    main()\nexcept SystemExit:\n    pass")
    assert not {"casadi", "numpy", "scipy", "jsonschema"} & loaded


@pytest.mark.parametrize("command", ["info sample_motions/wave.bvh",
                                     "validate stroke_specs/examples/wave_hand_path.yaml"])
def test_info_and_validate_load_no_solver_stack(command):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    args = [str(root / a) if "/" in a else a for a in command.split()]
    loaded = _modules_after(f"import sys; sys.argv = ['sketchimo'] + {args!r}\n"
                            "from sketchimo_cli.cli import main\n"
                            "try:\n    main()\nexcept SystemExit:\n    pass")
    assert "casadi" not in loaded and not any(m.startswith("scipy") for m in loaded)


def test_edit_path_loads_no_scipy():
    loaded = _modules_after("import sketchimo_cli.api, sketchimo_cli.pipeline, "
                            "sketchimo_cli.batch")
    assert not any(m == "scipy" or m.startswith("scipy.") for m in loaded)
    assert "casadi" in loaded


def test_a_path_edit_runs_without_scipy_or_the_pictures(tmp_path):
    """A whole `sketchimo edit` of a joint path with its report (shape residuals, stroke
    correspondence) loads neither scipy nor the picture modules (none was asked for)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    args = ["edit", str(root / "sample_motions/wave.bvh"),
            str(root / "stroke_specs/examples/wave_hand_path.yaml"), "-o",
            str(tmp_path / "out.bvh"), "--report", str(tmp_path / "out.json"), "-q"]
    loaded = _modules_after(f"import sys; sys.argv = ['sketchimo'] + {args!r}\n"
                            "from sketchimo_cli.cli import main\n"
                            "try:\n    main()\nexcept SystemExit:\n    pass")
    assert (tmp_path / "out.json").exists()
    assert not any(m == "scipy" or m.startswith("scipy.") for m in loaded)
    assert "sketchimo_cli.report.job_pictures" not in loaded
    assert "sketchimo_cli.solve.ik" in loaded


@pytest.mark.parametrize("spec", ["walk_time_stretch", "wave_forearm_twist",
                                  "wave_pinned_hand", "wave_hand_exaggerate", "wave_hand_smooth"])
def test_stretch_twist_pin_exaggerate_and_smooth_edits_load_no_scipy(spec):
    """The edits whose rotations (slerp, turns about a bone, pins), low-pass and sparse solve
    scipy once did load none of it: 0.15-0.45 s of start-up each in a fresh process or batch
    worker."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    clip = root / "sample_motions" / f"{spec.split('_')[0]}.bvh"
    loaded = _modules_after("from sketchimo_cli.job import edit_clip\n"
                            f"edit_clip({str(clip)!r}, "
                            f"{str(root / 'stroke_specs/examples' / (spec + '.yaml'))!r})")
    assert not any(m == "scipy" or m.startswith("scipy.") for m in loaded)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 9, 61, 600])
def test_spline_through_matches_scipy_cubic_spline(n):
    from scipy.interpolate import CubicSpline

    from sketchimo_cli.sketch.curves import spline_through

    px = np.cumsum(np.random.default_rng(n).normal(size=(n, 2)) * 20, axis=0)
    t = np.arange(n, dtype=float)
    want = CubicSpline(t, px, axis=0)(np.linspace(0.0, t[-1], 8 * (n - 1) + 1))
    assert np.allclose(spline_through(px, 8), want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("n", [3, 4, 5, 40, 300])
def test_whittaker_matches_scipy_banded_solve(n):
    from scipy.linalg import solveh_banded

    from sketchimo_cli.sketch import curves

    rng = np.random.default_rng(n)
    lam = 40.0
    ab = np.zeros((3, n))
    ab[2] = 1.0 + lam * rng.uniform(4, 6, n)
    ab[1, 1:] = -lam * rng.uniform(1, 2, n - 1)
    ab[0, 2:] = lam * rng.uniform(0, 1, n - 2)
    b = rng.normal(size=n)
    want = solveh_banded(ab, b)
    assert np.allclose(curves.solve_banded_spd(ab, b), want, rtol=1e-12, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        curves.solve_banded_spd(-ab, b)


def test_nearest_distances_match_a_kd_tree():
    from scipy.spatial import cKDTree

    from sketchimo_cli.sketch.curves import nearest_distances
    from sketchimo_cli.sketch.matching import densify

    rng = np.random.default_rng(1)
    s = np.linspace(0.0, 12.0, 400)
    curve = densify(np.c_[300 * np.cos(s), 200 * np.sin(2 * s)])  # crosses itself
    for spread in (0.0, 0.3, 4.0, 60.0, 2000.0, 1e9):  # far ones go to the k-d tree
        queries = curve[rng.integers(0, len(curve), 700)] + rng.normal(size=(700, 2)) * spread
        want = cKDTree(curve).query(queries)[0]
        assert np.allclose(nearest_distances(queries, curve), want, rtol=1e-14, atol=1e-12)
    assert nearest_distances(np.zeros((3, 2)), np.ones((1, 2))).tolist() == [2 ** 0.5] * 3


def test_farthest_distance_is_the_largest_nearest_distance():
    from sketchimo_cli.sketch.curves import farthest_distance, nearest_distances
    from sketchimo_cli.sketch.matching import densify

    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 6.0, 300)
    a = densify(np.c_[200 * np.cos(s), 90 * np.sin(3 * s)])
    for bump in (0.0, 0.7, 25.0):   # a bulge of the other curve away from this one
        b = densify(np.c_[200 * np.cos(s) + rng.normal(size=300) * 0.3,
                          90 * np.sin(3 * s) + bump * np.exp(-((s - 2.0) / 0.1) ** 2)])
        for queries, sets in ((a, [b]), (b, [a]), (b, [a, a[::-1] + 0.5])):
            want = np.min([nearest_distances(queries, p) for p in sets], axis=0).max()
            assert farthest_distance(queries, sets) == want


def test_densify_keeps_the_points_it_gave():
    from sketchimo_cli.sketch.matching import densify

    pts = np.cumsum(np.random.default_rng(2).normal(size=(50, 2)) * 3, axis=0)
    pts[10] = pts[9]  # a zero-length segment
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    step = max(0.25, seg.sum() / 20000)
    want = [pts[:1]]
    for a, b, length in zip(pts[:-1], pts[1:], seg):
        k = max(1, int(np.ceil(length / step)))
        want.append(a + np.arange(1, k + 1)[:, None] / k * (b - a))
    assert np.array_equal(densify(pts), np.vstack(want))


@pytest.mark.parametrize("args, code", [(["info", "--json"], 0), (["info", "--bad"], 2)])
def test_console_script_ends_without_teardown_keeping_output_and_exit_handlers(
        tmp_path, args, code):
    """A finished run leaves through entry._finish (no module teardown): stdout is complete,
    the exit code kept and atexit handlers (e.g. temporary folders' clean-up) still run."""
    from pathlib import Path

    clip = str(Path(__file__).resolve().parents[1] / "sample_motions/wave.bvh")
    marker, torn = tmp_path / "atexit-ran", tmp_path / "torn-down"
    code_text = (f"import atexit, os, sys\natexit.register(lambda: open({str(marker)!r}, "
                 f"'w').write('yes'))\nclass Kept:\n    def __del__(self, o=os.open, "
                 f"c=os.close, flags=os.O_CREAT | os.O_WRONLY):\n        "
                 f"c(o({str(torn)!r}, flags))\nkept = Kept()\n"
                 f"sys.argv = ['sketchimo', {args[0]!r}, {clip!r}, {args[1]!r}]\n"
                 "from sketchimo_cli.entry import run\nrun()")
    out = subprocess.run([sys.executable, "-c", code_text], capture_output=True, text=True)
    assert out.returncode == code, out.stderr
    assert marker.read_text() == "yes"
    assert not torn.exists()   # the interpreter's teardown (clearing modules) was skipped
    if code == 0:
        assert json.loads(out.stdout)["frames"] == 240
    else:
        assert out.stderr.startswith("sketchimo: error:")


def test_blas_is_single_threaded_in_the_editor():
    out = subprocess.run([sys.executable, "-c", "import os, sketchimo_cli; print(os.environ["
                          "'OPENBLAS_NUM_THREADS'], os.environ['OMP_NUM_THREADS'])"],
                         capture_output=True, text=True, check=True,
                         env={k: v for k, v in __import__("os").environ.items()
                              if not k.endswith("_NUM_THREADS")})
    assert out.stdout.split() == ["1", "1"]


def test_libyaml_reader_gives_the_same_data_lines_and_errors():
    from pathlib import Path

    from sketchimo_cli.errors import SpecError
    from sketchimo_cli.spec import yaml_lines

    if yaml_lines._FastLoader is None:
        pytest.skip("PyYAML is built without libyaml here")
    root = Path(__file__).resolve().parents[1]
    texts = [p.read_text() for p in sorted((root / "stroke_specs").rglob("*.yaml"))]
    texts += ["a: &x [1, 2.5, -3e2]\nb: *x\nc: |\n  two\n  lines\nd: {e: null, f: 2020-01-02}\n"]
    for text in texts:
        assert yaml_lines._read_yaml(text, "s", yaml_lines._FastLoader) == \
            yaml_lines._read_yaml(text, "s", yaml_lines._Loader)
    for bad in ("a: [1, 2\nb: 3\n", "a: 1\na: 2\n", "a:\n\t- 1\n", "a: 2020-13-45\n"):
        with pytest.raises(SpecError) as fast:
            yaml_lines.read_yaml(bad, "s.yaml")
        with pytest.raises(SpecError) as slow:
            yaml_lines._read_yaml(bad, "s.yaml", yaml_lines._Loader)
        assert str(fast.value) == str(slow.value)


@pytest.mark.parametrize("bad, where", [
    ("[[1, 2], [3, 4], [5, 'x'], [7, 8]]", "edits[0].stroke[2][1]"),
    ("[[1, 2], [3, 4], [5], [7, 8]]", "edits[0].stroke[2]"),
    ("[[1, 2], [3, 4], [5, 6, 7]]", "edits[0].stroke[2]"),
    ("[[1, 2], [3, 4], true]", "edits[0].stroke[2]"),
])
def test_stroke_checked_without_the_schema_reports_as_the_schema_did(bad, where):
    """Well-formed strokes skip jsonschema's point-by-point walk; a bad point is still the
    schema's one line, with its path and line."""
    from pathlib import Path

    import yaml

    from sketchimo_cli.errors import SpecError
    from sketchimo_cli.spec import schema

    root = Path(__file__).resolve().parents[1]
    text = (root / "stroke_specs" / "examples" / "wave_hand_path.yaml").read_text()
    good = schema.parse_spec(text, "s.yaml")
    assert len(good.edits[0].stroke) > 2   # the whole stroke is kept in the model
    doc = yaml.safe_load(text)
    doc["edits"][0]["stroke"] = yaml.safe_load(bad)
    bad_text = yaml.safe_dump(doc, sort_keys=False)
    with pytest.raises(SpecError) as fast:
        schema.parse_spec(bad_text, "s.yaml")
    original = schema.strokes_checked
    schema.strokes_checked = lambda data: data
    try:
        with pytest.raises(SpecError) as slow:
            schema.parse_spec(bad_text, "s.yaml")
    finally:
        schema.strokes_checked = original
    assert str(fast.value) == str(slow.value) and "edits[0].stroke" in str(fast.value)
