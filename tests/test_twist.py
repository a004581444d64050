"""Twist edits (issue 15): a joint turned about its bone axis by a given angle or by the angle a
short arc across the limb sweeps, measured from the written BVH's rotations; the bone keeps its
direction, the rest of the body stays, limits hold, frames outside the range are untouched."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.errors import SpecError
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.solve.twist import measured_twist_deg
from sketchimo_cli.spec.schema import check_spec_against_motion, parse_spec

from .conftest import ROOT, SAMPLES, shared_clip
from .synthetic import framing_camera, twist_arc


def twist_doc(motion, joint: str, frame: int, degrees: float | None, arc: float | None = None,
              jitter: float = 0.0) -> dict:
    cam = framing_camera(motion, frame, "front", distance=2.2)
    edit = {"camera": "front", "frame": frame, "range": [frame - 20, frame + 20],
            "twist": {"joint": joint}}
    if degrees is not None:
        edit["twist"]["degrees"] = degrees
    if arc is not None:
        stroke = twist_arc(motion, cam, frame, joint, arc)
        rng = np.random.default_rng(15)
        edit["stroke"] = (stroke + rng.normal(0.0, jitter, stroke.shape)).round(1).tolist()
    return {"sketchimo": 1, "cameras": {"front": cam}, "edits": [edit]}


def check_twist(clip, doc, tmp_path, expected: float, tol: float = 1.0):
    spec = tmp_path / "twist.yaml"
    spec.write_text(yaml.safe_dump(doc))
    out = api.edit_clip(clip, spec)
    before = read_bvh(clip)
    after = parse_bvh(out.bvh_text.encode("utf-8", "surrogateescape"), "edited")
    edit = doc["edits"][0]
    sk = before.skeleton
    joint = sk.index[edit["twist"]["joint"]]
    frame = edit["frame"]
    measured = measured_twist_deg(before, after, joint, frame)
    assert measured == pytest.approx(expected, abs=tol)
    first, last = edit["range"]
    span = slice(first, last + 1)
    pos0, rot0 = forward_kinematics(sk, before.values[span])
    pos1, rot1 = forward_kinematics(sk, after.values[span])
    child = sk.children[joint][0]
    d0 = pos0[:, child] - pos0[:, joint]
    d1 = pos1[:, child] - pos1[:, joint]
    cos = np.einsum("fi,fi->f", d0, d1) / np.linalg.norm(d0, axis=1) / np.linalg.norm(d1, axis=1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 0.05  # bone direction kept
    subtree = {j for j in range(len(sk)) if joint in sk.ancestors(j)}
    rest = [j for j in range(len(sk)) if j not in subtree or j == child]
    moved = np.linalg.norm(pos1[:, rest] - pos0[:, rest], axis=2).max()
    assert moved <= 1e-3 * sk.height()   # the rest of the body stays (output rounding)
    lines_in = _motion_lines(clip.read_text())
    lines_out = _motion_lines(out.bvh_text)
    assert lines_in[:first] == lines_out[:first] and lines_in[last + 1:] == lines_out[last + 1:]
    rep = out.report["edits"][0]
    assert rep["status"] == "ok"
    assert rep["twist"]["measured_deg"] == pytest.approx(measured, abs=0.05)
    assert rep["limit_violations"]["count"] == 0
    return rep


def _motion_lines(text: str) -> list[str]:
    body = text.replace("\r\n", "\n").split("MOTION", 1)[1]
    return [line for line in body.split("\n") if line.strip()][2:]


def test_explicit_twist_example(tmp_path):
    doc = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "wave_forearm_twist.yaml")
                         .read_text())
    check_twist(SAMPLES / "wave.bvh", doc, tmp_path, 30.0)


def test_twist_stroke_example(tmp_path):
    doc = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "wave_forearm_twist_stroke.yaml")
                         .read_text())
    rep = check_twist(SAMPLES / "wave.bvh", doc, tmp_path, -40.0, tol=2.0)
    assert rep["twist"]["from_stroke"]


@pytest.mark.parametrize("sweep", [30.0, -30.0])
def test_jittered_twist_stroke_reads_its_angle(tmp_path, sweep):
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = twist_doc(motion, "RightForeArm", 120, None, arc=sweep, jitter=0.2)
    check_twist(SAMPLES / "wave.bvh", doc, tmp_path, sweep, tol=3.0)


@pytest.mark.parametrize("name,joint,frame", [("cmu_01_01.bvh", "RightForeArm", 600),
                                              ("lafan1_push1_subject2.bvh", "LeftForeArm", 300)])
def test_thirty_degree_twist_on_real_clips(tmp_path, name, joint, frame):
    clip = shared_clip(name)
    motion = read_bvh(clip)
    check_twist(clip, twist_doc(motion, joint, frame, 30.0), tmp_path, 30.0)
    check_twist(clip, twist_doc(motion, joint, frame, None, arc=30.0), tmp_path, 30.0,
                tol=1.5)


def test_twist_is_cut_back_at_the_joint_limits():
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = twist_doc(motion, "RightShoulder", 120, 80.0)   # limits: x (its bone) +-25 degrees
    figures = run_spec(motion, parse_spec(yaml.safe_dump(doc))).figures[0]
    assert figures.twist.limited_frames > 0
    assert abs(figures.twist.measured_deg) < 80.0
    assert figures.limit_violations.count == 0


def test_twist_joint_is_checked(tmp_path):
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = twist_doc(motion, "RightForeArm", 120, 30.0)
    doc["edits"][0]["twist"]["joint"] = "Hips"   # 3 rotations, fine; unknown names are not
    check_spec_against_motion(parse_spec(yaml.safe_dump(doc)), motion.skeleton,
                              motion.num_frames)
    doc["edits"][0]["twist"]["joint"] = "RightForArm"
    with pytest.raises(SpecError, match=r"edits\[0\]\.twist\.joint: no joint 'RightForArm'"):
        check_spec_against_motion(parse_spec(yaml.safe_dump(doc)), motion.skeleton,
                                  motion.num_frames)
    del doc["edits"][0]["twist"]["degrees"]
    with pytest.raises(SpecError, match="missing required key 'stroke'"):
        parse_spec(yaml.safe_dump(doc))
    doc["edits"][0]["twist"] = {"joint": "RightForeArm", "degrees": 200}
    with pytest.raises(SpecError, match="out of range"):
        parse_spec(yaml.safe_dump(doc))


@pytest.mark.parametrize("brush", ["retime", "linearize", "smooth", "exaggerate"])
def test_twist_takes_only_the_line_brush(brush):
    """A twist eases by the line brush's level; a path brush on it is one clear line, not a
    report the schema rejects."""
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = twist_doc(motion, "RightForeArm", 120, 30.0)
    doc["edits"][0]["brush"] = brush if brush == "linearize" else {brush: {"weight": 1.5}}
    with pytest.raises(SpecError, match=rf"edits\[0\]\.brush: a twist edit takes no '{brush}'"):
        parse_spec(yaml.safe_dump(doc))
    doc["edits"][0]["brush"] = {"line": {"level": 4}}
    parse_spec(yaml.safe_dump(doc))


def test_twist_stroke_off_the_limb_warns():
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = twist_doc(motion, "RightForeArm", 120, None, arc=30.0)
    doc["edits"][0]["stroke"] = [[x + 400.0, y] for x, y in doc["edits"][0]["stroke"]]
    run = run_spec(motion, parse_spec(yaml.safe_dump(doc)))
    assert any("of the twist stroke lies on RightForeArm's limb" in w for w in run.warnings)
    doc = twist_doc(motion, "RightForeArm", 120, None, arc=30.0)
    assert not run_spec(motion, parse_spec(yaml.safe_dump(doc))).warnings


def test_hooked_twist_stroke_reads_near_its_angle():
    """A hook where the pen lands and where it lifts (two points each, off the arc) moves the
    reading by under a quarter of the sweep."""
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = twist_doc(motion, "RightForeArm", 120, None, arc=30.0, jitter=0.3)
    st = np.array(doc["edits"][0]["stroke"])
    d = st[1] - st[0]
    across = np.array([d[1], -d[0]])
    head = [st[0] + 1.5 * d + 2.0 * across, st[0] + 0.7 * d + 1.2 * across]
    e = st[-1] - st[-2]
    tail = [st[-1] + 0.5 * e + [1.5, 2.0], st[-1] + 0.8 * e + [3.0, 3.5]]
    doc["edits"][0]["stroke"] = np.round(np.vstack([head, st, tail]), 1).tolist()
    twist = run_spec(motion, parse_spec(yaml.safe_dump(doc))).figures[0].twist
    assert twist.requested_deg == pytest.approx(30.0, rel=0.25)
