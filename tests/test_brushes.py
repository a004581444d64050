"""Re-timing, linearize and smoothing brushes end to end (paper Sec. 7.2-7.3)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from sketchimo_cli import api
from sketchimo_cli.brushes.base import _distance_to_polyline
from sketchimo_cli.brushes.retime import ACCEL_PROMISE
from sketchimo_cli.brushes.smooth import second_difference_energy
from sketchimo_cli.cli import main
from sketchimo_cli.motion.bvh import format_bvh
from sketchimo_cli.motion.frames import true_runs
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import sample_at
from sketchimo_cli.spec.schema import parse_spec

from .conftest import SAMPLES, shared_clip
from .synthetic import framing_camera

CASES = {
    # name: (clip, chain, drawn joint, t_c, range, brushed share of the path)
    "sample_walk": (SAMPLES / "walk.bvh", ["LeftShoulder", "LeftHand"], "LeftHand", 150,
                    [120, 180], (0.35, 0.65)),
    "cmu": ("cmu_01_01.bvh", ["LeftShoulder", "LeftHand"], "LeftHand", 600, [560, 640],
            (0.35, 0.65)),
    "lafan1": ("lafan1_push1_subject2.bvh", ["RightShoulder", "RightHand"], "RightHand", 1500,
               [1470, 1530], (0.35, 0.65)),
}


def clip_path(name):
    clip = CASES[name][0]
    return clip if hasattr(clip, "is_file") else shared_clip(clip)


def brush_spec(motion, chain, joint, t_c, frame_range, part, brush) -> str:
    """A spec whose stroke runs over the joint's projected path from frame share part[0] to
    part[1] of the range (shares of the frame count)."""
    camera = framing_camera(motion, t_c, "side", distance=2.5)
    edit = {"camera": "side", "frame": t_c, "select": chain,
            "target": {"joint_path": joint}, "range": frame_range,
            "stroke": [[0.0, 0.0], [1.0, 1.0]]}
    draft = {"sketchimo": 1, "cameras": {"side": camera}, "edits": [edit]}
    path_px = run_spec(motion, parse_spec(yaml.safe_dump(draft)), solve=False).plans[0].target.px
    n = len(path_px)
    piece = path_px[int(round(part[0] * (n - 1))):int(round(part[1] * (n - 1))) + 1]
    edit["stroke"] = np.round(sample_at(piece, np.linspace(0, 1, 4 * len(piece))), 1).tolist()
    edit["brush"] = brush
    return yaml.safe_dump(draft)


def run_brush(motion, spec_text):
    spec = parse_spec(spec_text)
    return run_spec(motion, spec)


def world_path(motion, joint, first, last):
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    return pos[first:last + 1, motion.skeleton.index[joint]]


def arc_position(points, polyline):
    """Each point's arc-length position (file units) along a polyline, via its nearest
    segment: how far along the path the joint is on each frame."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(ab, axis=1))])
    t = np.clip(np.einsum("pij,ij->pi", points[:, None] - a[None], ab)
                / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    dist = np.linalg.norm(points[:, None] - (a[None] + t[..., None] * ab[None]), axis=2)
    seg = dist.argmin(axis=1)
    return cum[seg] + t[np.arange(len(points)), seg] * np.linalg.norm(ab[seg], axis=1)


def peak_acceleration(before, after, first, last) -> float:
    """Peak acceleration (second difference of world positions) over the joints the edit moved
    and the range's frames (its end frames against the untouched neighbours), relative to the
    input's peak over the same joints and frames."""
    sk = before.skeleton
    p0 = forward_kinematics(sk, before.values)[0]
    p1 = forward_kinematics(sk, after.values)[0]
    frames = slice(max(first - 1, 0), min(last + 2, before.num_frames))
    moving = np.abs(p1[frames] - p0[frames]).max(axis=(0, 2)) > 1e-6 * sk.height()
    acc = lambda p: np.linalg.norm(np.diff(p[frames][:, moving], 2, axis=0), axis=2)  # noqa: E731
    return float(acc(p1).max() / acc(p0).max())


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("weight", [2.0, 0.5])
def test_retime_changes_speed_and_keeps_the_path(name, weight):
    clip = clip_path(name)
    motion = api.load_motion(clip)
    _, chain, joint, t_c, frame_range, part = CASES[name]
    radius = 6.0
    text = brush_spec(motion, chain, joint, t_c, frame_range, part,
                      {"retime": {"weight": weight, "radius_px": radius}})
    run = run_brush(motion, text)
    plan = run.plans[0]
    first, last = plan.frame_range
    mask = plan.brushed
    before = world_path(motion, joint, first, last)
    after = world_path(run.motion, joint, first, last)
    # How long the joint takes over the brushed part of its path, measured on the output:
    # where its along-path position crosses the part's ends.
    along = np.maximum.accumulate(arc_position(after, before))
    idx = np.flatnonzero(mask)
    ends = arc_position(before[idx[[0, -1]]], before)
    took = np.diff(np.interp(ends, along, np.arange(len(along), dtype=float)))[0]
    ratio = (idx[-1] - idx[0]) / took
    report = run.figures[0].brush
    assert ratio == pytest.approx(report.speed_ratio, rel=0.1), (ratio, report.speed_ratio)
    # Faster or slower as asked, as far as the acceleration bound lets it (measured figures:
    # walk 1.07 / 0.94, CMU 1.60 / 0.69, LaFAN1 1.66 / 0.75 for w = 2 / 0.5).
    if weight > 1:
        assert ratio >= 1.05, ratio
    else:
        assert ratio <= 0.95, ratio
    assert peak_acceleration(motion, run.motion, first, last) <= ACCEL_PROMISE
    off_path = _distance_to_polyline(after, before).max()
    assert off_path <= 0.01 * motion.skeleton.height(), off_path
    assert len(report.speed_before) == len(report.speed_after) == last - first + 1
    # Frames outside the range are byte-identical in the output.
    text_in = clip.read_text() if hasattr(clip, "read_text") else ""
    out_lines = format_bvh(run.motion).split("MOTION")[1].splitlines()[3:]
    in_lines = [ln for ln in text_in.split("MOTION")[1].splitlines()[3:] if ln.strip()]
    for f in list(range(0, first + 1)) + list(range(last, len(in_lines))):
        assert out_lines[f] == in_lines[f].rstrip("\r")


@pytest.mark.parametrize("name", sorted(CASES))
def test_linearize_evens_out_the_steps(name):
    motion = api.load_motion(clip_path(name))
    _, chain, joint, t_c, frame_range, _ = CASES[name]
    text = brush_spec(motion, chain, joint, t_c, frame_range, (0.3, 0.7),
                      {"linearize": {"radius_px": 6}})
    run = run_brush(motion, text)
    plan = run.plans[0]
    after = world_path(run.motion, joint, *plan.frame_range)
    assert true_runs(plan.brushed) and not plan.brushed[[0, -1]].any()
    before = world_path(motion, joint, *plan.frame_range)
    along = arc_position(after, before)
    original = arc_position(before, before)
    for lo, hi in true_runs(plan.brushed):
        steps = np.diff(along[lo:hi + 1])
        assert steps.max() <= 1.1 * steps.min(), steps
        steps0 = np.diff(original[lo:hi + 1])
        assert steps0.max() > 1.2 * steps0.min()  # the original was uneven there


def test_smoothing_removes_noise_and_leaves_the_rest():
    motion = api.load_motion(SAMPLES / "walk.bvh")
    sk = motion.skeleton
    rng = np.random.default_rng(7)
    noisy = motion.copy()
    frames = np.arange(140, 161)
    for name in ("LeftArm", "LeftForeArm"):
        j = sk.index[name]
        rots = Rotation.from_matrix(local_rotations(sk, motion.values[frames])[:, j])
        jitter = Rotation.from_rotvec(rng.normal(0, np.radians(1.5), (len(frames), 3)))
        noisy.set_rotations(j, frames, rots * jitter)
    text = brush_spec(noisy, ["LeftShoulder", "LeftHand"], "LeftHand", 150, [120, 180],
                      (0.3, 0.7), {"smooth": {"weight": 3.0, "radius_px": 8}})
    run = run_brush(noisy, text)
    plan = run.plans[0]
    first, last = plan.frame_range
    mask = plan.brushed
    before = world_path(noisy, "LeftHand", first, last)
    after = world_path(run.motion, "LeftHand", first, last)
    noised = (np.arange(first, last + 1) >= 141) & (np.arange(first, last + 1) <= 159)
    assert mask[noised].all()
    e0 = second_difference_energy(before, mask)
    e1 = second_difference_energy(after, mask)
    assert e0 >= 4 * e1, (e0, e1)
    outside = np.linalg.norm(after - before, axis=1)[~mask]
    assert outside.max() <= 0.01 * sk.height(), outside.max()
    energy = run.figures[0].brush.energy
    assert energy.brushed_after < energy.brushed_before


@pytest.mark.parametrize("name", sorted(CASES))
def test_smoothing_leaves_the_roughness_outside_the_brush(name):
    """Roughness (second-difference energy) of the frames clear of the brush changes by at
    most 10% (measured: 0.0% on walk, CMU and LaFAN1; Eq. 25's soft hold gave +15.4%, -3.0%,
    +1.5%), and the brushed part gets smoother (energy x0.67, x0.11, x0.22)."""
    motion = api.load_motion(clip_path(name))
    _, chain, joint, t_c, frame_range, _ = CASES[name]
    text = brush_spec(motion, chain, joint, t_c, frame_range, (0.3, 0.7),
                      {"smooth": {"weight": 3.0, "radius_px": 8}})
    run = run_brush(motion, text)
    energy = run.figures[0].brush.energy
    assert abs(energy.outside_after / energy.outside_before - 1) <= 0.10, energy
    assert energy.brushed_after <= 0.8 * energy.brushed_before, energy
    # The stretch joins the held frames without a kink (velocity seam).
    assert peak_acceleration(motion, run.motion, *run.plans[0].frame_range) <= 1.5
    # The same on the output motion's world path, independent of the report.
    plan = run.plans[0]
    first, last = plan.frame_range
    mask = plan.brushed
    near = mask | np.roll(mask, 1) | np.roll(mask, -1)
    before = world_path(motion, joint, first, last)
    after = world_path(run.motion, joint, first, last)
    e0, e1 = (second_difference_energy(p, ~near) for p in (before, after))
    assert abs(e1 / e0 - 1) <= 0.10, (e0, e1)


def test_speed_based_range_for_retiming():
    motion = api.load_motion(SAMPLES / "walk.bvh")
    text = brush_spec(motion, ["LeftShoulder", "LeftHand"], "LeftHand", 150, [120, 180],
                      (0.4, 0.6), {"retime": {"weight": 2.0, "radius_px": 6}})
    doc = yaml.safe_load(text)
    del doc["edits"][0]["range"]
    doc["settings"] = {"range": {"speed_threshold": 0.3}}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(doc)), solve=False).plans[0]
    first, last = plan.frame_range
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    hand = pos[:, motion.skeleton.index["LeftHand"]]
    speed = np.linalg.norm(np.diff(hand, axis=0), axis=1) / motion.frame_time
    speed = np.concatenate([[speed[0]], speed]) / motion.skeleton.height()
    assert speed[first] < 0.3 and speed[last] < 0.3
    assert np.all(speed[first + 1:last] >= 0.3)


@pytest.mark.parametrize("brush,expected", [
    ({"retime": {"weight": 0}}, "weight"),
    ({"retime": {"weight": 2, "radius_px": 0}}, "radius_px"),
    ({"smooth": {"weight": -1}}, "weight"),
])
def test_bad_brush_values_are_one_line_exit_2(tmp_path, brush, expected):
    motion = api.load_motion(SAMPLES / "walk.bvh")
    text = brush_spec(motion, ["LeftShoulder", "LeftHand"], "LeftHand", 150, [120, 180],
                      (0.4, 0.6), {"retime": {"weight": 2.0}})
    doc = yaml.safe_load(text)
    doc["edits"][0]["brush"] = brush
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(doc))
    result = CliRunner().invoke(main, ["edit", str(SAMPLES / "walk.bvh"), str(spec), "-o",
                                       str(tmp_path / "o.bvh"), "-q"])
    assert result.exit_code == 2, result.output
    assert expected in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "o.bvh").exists()


def test_retime_on_a_body_line_or_off_the_path_is_rejected(tmp_path):
    motion = api.load_motion(SAMPLES / "walk.bvh")
    text = brush_spec(motion, ["LeftShoulder", "LeftHand"], "LeftHand", 150, [120, 180],
                      (0.4, 0.6), {"retime": {"weight": 2.0}})
    for change, expected in ((lambda e: e.update(target="body_line"), "body"),
                             (lambda e: e.update(stroke=[[5, 5], [9, 9]]), "touches no part")):
        doc = yaml.safe_load(text)
        change(doc["edits"][0])
        spec = tmp_path / "spec.yaml"
        spec.write_text(yaml.safe_dump(doc))
        result = CliRunner().invoke(main, ["edit", str(SAMPLES / "walk.bvh"), str(spec), "-o",
                                           str(tmp_path / "o.bvh"), "-q"])
        assert result.exit_code == 2, result.output
        assert expected in result.output, result.output
        assert len(result.output.strip().splitlines()) == 1
        assert not (tmp_path / "o.bvh").exists()

