"""Pins (issue 15): a pinned joint stays within 0.1% of the skeleton height while a body-line
stroke bends the arm, on a sample motion and on two real clips; rotation and point pins; a
missed pin is reported; pins are checked against the clip."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.errors import SpecError
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.report.report import edit_status
from sketchimo_cli.spec.schema import check_spec_against_motion, parse_spec

from .conftest import ROOT, SAMPLES, shared_clip
from .synthetic import framing_camera, synthetic_stroke

PIN_TOL = 1e-3


def swivel_spec(motion, frame: int, rng: tuple[int, int], degrees: float, pins: list,
                depth: float = 0.01) -> dict:
    """A body-line stroke over RightShoulder..RightHand that swings the elbow out about the
    shoulder-hand axis (the hand could stay where it is), with the given pins. The swing
    moves the elbow in depth, so the spec frees depth (`weights.depth`, as the example
    wave_pinned_hand does)."""
    sk = motion.skeleton
    cam = framing_camera(motion, frame, "side", distance=2.2)
    edit = {"camera": "side", "frame": frame, "select": ["RightShoulder", "RightHand"],
            "target": "body_line", "range": list(rng)}
    doc = {"sketchimo": 1, "cameras": {"side": cam},
           "edits": [dict(edit, stroke=[[0.0, 0.0], [1.0, 1.0]])]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(doc)), solve=False).plans[0]
    pos, rot = forward_kinematics(sk, motion.values[frame:frame + 1])
    arm, hand = sk.index["RightArm"], sk.index["RightHand"]
    axis = rot[0, arm].T @ (pos[0, hand] - pos[0, arm])
    stroke = synthetic_stroke(motion, plan, [("RightArm", tuple(axis), degrees)])
    doc["edits"][0].update(stroke=stroke.tolist(), pins=pins)
    doc["settings"] = {"weights": {"depth": depth}}
    return doc


def solved(motion, doc: dict):
    return run_spec(motion, parse_spec(yaml.safe_dump(doc), "pins.yaml"))


def check_pinned_hand(motion, doc):
    sk = motion.skeleton
    run = solved(motion, doc)
    before = forward_kinematics(sk, motion.values)[0]
    after = forward_kinematics(sk, run.motion.values)[0]
    first, last = doc["edits"][0]["range"]
    span = slice(first, last + 1)
    height = sk.height()
    hand, elbow = sk.index["RightHand"], sk.index["RightForeArm"]
    slip = np.linalg.norm(after[span, hand] - before[span, hand], axis=1).max() / height
    bent = np.linalg.norm(after[span, elbow] - before[span, elbow], axis=1).max() / height
    report = run.figures[0]
    assert slip <= PIN_TOL, f"pinned hand slipped {100 * slip:.4f}% of height"
    assert bent > 0.01, "the stroke should bend the arm (move the elbow)"
    (pin,) = report.pins
    assert pin.met and pin.error.of_height == pytest.approx(slip, abs=1e-9)
    assert report.solver.success
    # frames outside the range are untouched
    assert np.array_equal(run.motion.values[:first], motion.values[:first])
    assert np.array_equal(run.motion.values[last + 1:], motion.values[last + 1:])
    return run, slip


def test_pinned_hand_example_on_sample_motion():
    spec = ROOT / "stroke_specs" / "examples" / "wave_pinned_hand.yaml"
    out = api.edit_clip(SAMPLES / "wave.bvh", spec)
    (edit,) = out.report["edits"]
    assert edit["status"] == "ok"
    assert edit["pins"][0]["error"]["of_height"] <= PIN_TOL
    motion = read_bvh(SAMPLES / "wave.bvh")
    check_pinned_hand(motion, yaml.safe_load(spec.read_text()))


def test_without_the_pin_the_same_stroke_moves_the_hand():
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = swivel_spec(motion, 120, (100, 140), 30.0, [])
    # Depth freed: without the pin the stroke is met by moving the hand (in depth too).
    doc["settings"] = {**doc.get("settings", {}), "weights": {"depth": 1e-4}}
    run = solved(motion, doc)
    sk = motion.skeleton
    hand = sk.index["RightHand"]
    moved = np.linalg.norm(forward_kinematics(sk, run.motion.values)[0][100:141, hand]
                           - forward_kinematics(sk, motion.values)[0][100:141, hand], axis=1)
    # The stroke keeps the hand's screen position (the swing is about the shoulder-hand
    # axis): unpinned, it moves in depth, 0.8% of the height; pinned, under 0.1%.
    assert moved.max() / sk.height() > 5 * PIN_TOL
    assert run.figures[0].pins is None


@pytest.mark.parametrize("name,frame", [("cmu_01_01.bvh", 600),
                                        ("lafan1_push1_subject2.bvh", 300)])
def test_pinned_hand_on_real_clips(name, frame):
    motion = read_bvh(shared_clip(name))
    doc = swivel_spec(motion, frame, (frame - 20, frame + 20), 30.0, [{"joint": "RightHand"}])
    check_pinned_hand(motion, doc)


def test_rotation_pin_and_point_pin():
    motion = read_bvh(SAMPLES / "wave.bvh")
    sk = motion.skeleton
    hand = sk.index["RightHand"]
    pos, rot = forward_kinematics(sk, motion.values)
    point = (pos[120, hand] + [2.0, 1.0, 0.0]).round(3).tolist()
    doc = swivel_spec(motion, 120, (100, 140), 30.0,
                      [{"joint": "RightHand", "orientation": True, "frames": [100, 114]},
                       {"joint": "RightHand", "at": point, "frames": [118, 124]}])
    run = solved(motion, doc)
    after_pos, after_rot = forward_kinematics(sk, run.motion.values)
    rotation_pin, point_pin = run.figures[0].pins
    assert rotation_pin.met and point_pin.met, run.figures[0].pins
    turn = np.einsum("fij,fik->fjk", rot[100:115, hand], after_rot[100:115, hand])
    angle = np.degrees(np.arccos(np.clip((np.trace(turn, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    assert angle.max() <= 0.5
    gap = np.linalg.norm(after_pos[118:125, hand] - point, axis=1).max() / sk.height()
    assert gap <= PIN_TOL
    assert gap == pytest.approx(point_pin.error.of_height, abs=1e-9)


def test_unreachable_pin_is_reported_as_missed():
    motion = read_bvh(SAMPLES / "wave.bvh")
    sk = motion.skeleton
    far = (forward_kinematics(sk, motion.values)[0][120, sk.index["RightHand"]]
           + [0.0, 3 * sk.height(), 0.0]).tolist()
    doc = swivel_spec(motion, 120, (100, 140), 30.0,
                      [{"joint": "RightHand", "at": far, "frames": [118, 122]}])
    report = solved(motion, doc).figures[0]
    (pin,) = report.pins
    assert not pin.met and pin.error.of_height > 1.0
    assert edit_status(report, 1e9) == "pin_missed"


def test_pin_joint_and_frames_are_checked_against_the_clip():
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = swivel_spec(motion, 120, (100, 140), 30.0, [{"joint": "RightHnd"}])
    text = yaml.safe_dump(doc, sort_keys=False)
    spec = parse_spec(text, "p.yaml")
    with pytest.raises(SpecError, match=r"edits\[0\]\.pins\[0\]\.joint: no joint 'RightHnd'"):
        check_spec_against_motion(spec, motion.skeleton, motion.num_frames)
    doc["edits"][0]["pins"] = []
    doc["pins"] = [{"joint": "RightHand", "frames": [0, motion.num_frames]}]
    spec = parse_spec(yaml.safe_dump(doc), "p.yaml")
    with pytest.raises(SpecError, match=r"pins\[0\]\.frames: .* outside the clip"):
        check_spec_against_motion(spec, motion.skeleton, motion.num_frames)
    doc["pins"] = [{"joint": "RightHand", "wieght": 2}]
    with pytest.raises(SpecError, match="unknown key 'wieght'"):
        parse_spec(yaml.safe_dump(doc), "p.yaml")


def test_spec_wide_pins_hold_in_every_edit():
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = swivel_spec(motion, 120, (100, 140), 30.0, [])
    doc["pins"] = [{"joint": "RightHand", "frames": [90, 150]}]
    run = solved(motion, doc)
    (pin,) = run.figures[0].pins
    assert pin.frames == [90, 150] and pin.met
    check_pinned_hand(motion, doc)


def test_a_weak_pin_yields_to_the_stroke():
    """Conflicts are settled by the weights: a pin 3% of the height above where the stroke
    wants the hand wins at the default weight, and yields to the stroke at weight 1e-4 (the
    report says by how much the pin was missed)."""
    motion = read_bvh(SAMPLES / "wave.bvh")
    sk = motion.skeleton
    hand = forward_kinematics(sk, motion.values)[0][120, sk.index["RightHand"]]
    above = (hand + [0.0, 0.03 * sk.height(), 0.0]).tolist()

    def report(weight):
        pin = {"joint": "RightHand", "at": above, "frames": [119, 121], "weight": weight}
        return solved(motion, swivel_spec(motion, 120, (100, 140), 30.0, [pin])).figures[0]

    strong, weak = report(10.0), report(1e-4)
    assert strong.pins[0].met
    assert weak.pins[0].error.of_height > 0.01
    assert edit_status(weak, 3.0) == "pin_missed"
    assert weak.residual_px.after.max < strong.residual_px.after.max


def test_pictures_mark_pins_and_twists():
    from sketchimo_cli.report.job_pictures import edit_svgs

    pinned = api.edit_clip(SAMPLES / "wave.bvh",
                           ROOT / "stroke_specs" / "examples" / "wave_pinned_hand.yaml")
    (svg,) = edit_svgs(pinned)
    assert 'class="pin" data-joint="RightHand"' in svg and "% of height" in svg
    twisted = api.edit_clip(SAMPLES / "wave.bvh",
                            ROOT / "stroke_specs" / "examples" / "wave_forearm_twist.yaml")
    (svg,) = edit_svgs(twisted)
    assert 'class="twist" data-joint="RightForeArm"' in svg and "30.0°" in svg
    stretched = api.edit_clip(SAMPLES / "walk.bvh",
                              ROOT / "stroke_specs" / "examples" / "walk_time_stretch.yaml")
    (svg,) = edit_svgs(stretched)
    assert "stretched" in svg


def test_pinned_feet_hold_where_no_contact_is_detected():
    """Sec. 9's case: a foot that must stay planted where the contact detector does not see
    it (contacts off here); the hips are lowered by a root-path stroke, the feet pinned."""
    motion = read_bvh(SAMPLES / "walk.bvh")
    doc = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "walk_hips_path.yaml")
                         .read_text())
    doc["settings"] = {"contact_joints": []}
    doc["edits"][0]["pins"] = [{"joint": "LeftFoot", "frames": [145, 165]},
                               {"joint": "RightToeBase"}]
    report = solved(motion, doc).figures[0]
    assert all(p.met for p in report.pins), report.pins
    assert report.residual_px.after.max < 1.0
    assert edit_status(report, 3.0) == "ok"
