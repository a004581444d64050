"""Exaggeration brush (issue 15): w = 2 doubles the brushed frames' deviation from their
low-passed version (within 10%, four times its energy), w = 1 changes nothing, w = 0 smooths;
anticipation and follow-through where a motion starts and stops; on a sample motion and on two
real clips; contacts hold and there is no seam (tests/test_edit.py runs the example too)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.brushes.exaggerate import exaggerate_path, low_pass
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import sample_at
from sketchimo_cli.sketch.plan import place_candidate
from sketchimo_cli.spec.schema import parse_spec

from .conftest import ROOT, SAMPLES, shared_clip
from .synthetic import framing_camera


def exaggerate_doc(motion, chain: list[str], frame: int, rng: tuple[int, int],
                   weight: float, part=(0.35, 0.65)) -> dict:
    """A brush stroke over the middle of a joint's path in a dynamic space."""
    cam = framing_camera(motion, frame, "front", distance=2.2)
    edit = {"camera": "front", "frame": frame, "select": chain, "space": {"dynamic": 1.5},
            "target": {"joint_path": chain[-1]}, "range": list(rng),
            "stroke": [[0.0, 0.0], [1.0, 1.0]]}
    doc = {"sketchimo": 1, "cameras": {"front": cam}, "edits": [edit]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(doc)), solve=False).plans[0]
    edit["stroke"] = np.round(sample_at(plan.target.px, np.linspace(*part, 40)), 1).tolist()
    edit["brush"] = {"exaggerate": {"weight": weight, "radius_px": 8}}
    return doc


def edited(clip, doc, tmp_path):
    spec = tmp_path / "exaggerate.yaml"
    spec.write_text(yaml.safe_dump(doc))
    return api.edit_clip(clip, spec)


def check_doubles(clip, doc, tmp_path):
    out = edited(clip, doc, tmp_path)
    (edit,) = out.report["edits"]
    assert edit["status"] == "ok"
    figures = edit["brush"]["exaggeration"]
    assert figures["ratio"] == pytest.approx(2.0, rel=0.1)
    assert edit["contact_drift"]["of_height"] <= 0.005
    assert edit["limit_violations"]["count"] == 0
    # the same figure measured here from the written clip's path
    plan = out.run.plans[0]
    written = read_bvh(clip)
    after = parse_bvh(out.bvh_text.encode("utf-8", "surrogateescape"), "edited")
    frames = np.arange(plan.frame_range[0], plan.frame_range[1] + 1)
    pos, rot = forward_kinematics(after.skeleton, after.values)
    path = place_candidate("joint_path", plan.target.joints, plan.space, pos, rot, frames).points
    sigma = plan.edit.brush.sigma_s * written.fps
    mask = plan.brushed
    warp = plan.space.warp[frames]           # the dynamic space's spreading, not motion
    low = low_pass(plan.target.points - warp, sigma)
    dev0 = plan.target.points - warp - low
    dev1 = path - warp - low
    energy = np.sum(dev1[mask] ** 2) / np.sum(dev0[mask] ** 2)
    assert energy == pytest.approx(4.0, rel=0.2)   # amplitude x2 within 10%
    return out


def check_identity(clip, doc, tmp_path):
    doc["edits"][0]["brush"]["exaggerate"]["weight"] = 1.0
    out = edited(clip, doc, tmp_path)
    assert out.bvh_text.encode("utf-8", "surrogateescape") == clip.read_bytes()


def test_exaggerate_example_doubles_and_identity(tmp_path):
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_exaggerate.yaml"
    doc = yaml.safe_load(spec.read_text())
    check_doubles(SAMPLES / "wave.bvh", doc, tmp_path)
    check_identity(SAMPLES / "wave.bvh", doc, tmp_path)


def test_weight_zero_smooths(tmp_path):
    doc = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "wave_hand_exaggerate.yaml")
                         .read_text())
    doc["edits"][0]["brush"]["exaggerate"]["weight"] = 0.0
    figures = edited(SAMPLES / "wave.bvh", doc, tmp_path).report["edits"][0]["brush"][
        "exaggeration"]
    assert figures["ratio"] < 0.1


@pytest.mark.parametrize("name,chain,frame", [
    ("cmu_01_01.bvh", ["RightShoulder", "RightHand"], 1000),
    ("mocapbank_test_mocapbank.bvh", ["RightShoulder", "RightWrist"], 200)])
def test_exaggerate_on_real_clips(tmp_path, name, chain, frame):
    clip = shared_clip(name)
    motion = read_bvh(clip)
    half = int(round(1.0 * motion.fps))   # a 2 s range
    doc = exaggerate_doc(motion, chain, frame, (frame - half, frame + half), 2.0)
    check_doubles(clip, doc, tmp_path)
    check_identity(clip, doc, tmp_path)


def test_anticipation_and_follow_through():
    """A joint that moves from rest to rest: exaggerated, it first moves back (anticipation)
    and overshoots where it stops (follow-through); the rest of the path stays."""
    t = np.arange(120.0)
    ramp = np.clip((t - 50) / 20, 0, 1)
    x = 3 * ramp ** 2 - 2 * ramp ** 3           # smooth move from 0 to 1 over frames 50..70
    path = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    brushed = (t >= 30) & (t <= 90)
    out = exaggerate_path(path, brushed, 2.0, 6.0)
    assert out[:50, 0].min() < -0.02             # moves back before the move
    assert out[70:, 0].max() > 1.02              # overshoots after it
    assert np.array_equal(out[[0, -1]], path[[0, -1]])
    assert np.allclose(exaggerate_path(path, brushed, 1.0, 6.0), path)
    with pytest.raises(ValueError):
        exaggerate_path(path, brushed, -1.0, 6.0)
