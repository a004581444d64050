"""Time stretch (issue 15): a re-timing brush with keep_length: false resamples the range to a
new length (slerp rotations, spline positions); 40 frames at speed 0.5 become 80; frames before
the range are byte-identical, those after it identical in value (and text), shifted; Frame Time
is kept; the report gives the new frame count and the frame map."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation, Slerp

from sketchimo_cli import api
from sketchimo_cli.brushes.retime import stretch_times
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations
from sketchimo_cli.motion.resample import resample_range
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.spec.schema import parse_spec

from .conftest import ROOT, SAMPLES, shared_clip
from .synthetic import framing_camera

_BREAK = re.compile(r"\r\n|\r|\n")


def data_lines(text: str) -> list[str]:
    body = text.split("MOTION", 1)[1]
    return [line for line in _BREAK.split(body) if line.strip()][2:]


def header_value(text: str, label: str) -> str:
    return re.search(rf"{label}:[ \t]*(\S+)", text).group(1)


def stretch_doc(motion, joint_chain: list[str], frame: int, rng: tuple[int, int],
                weight: float, space: dict | None = None) -> dict:
    """A retime stroke along the whole of a joint's projected path over the range."""
    cam = framing_camera(motion, frame, "side", distance=2.2)
    edit = {"camera": "side", "frame": frame, "select": joint_chain,
            "target": {"joint_path": joint_chain[-1]}, "range": list(rng),
            "brush": {"retime": {"weight": weight, "radius_px": 6, "keep_length": False}}}
    if space:
        edit["space"] = space
    doc = {"sketchimo": 1, "cameras": {"side": cam},
           "edits": [dict(edit, stroke=[[0.0, 0.0], [1.0, 1.0]])]}
    draft = yaml.safe_load(yaml.safe_dump(doc))
    del draft["edits"][0]["brush"]
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft)), solve=False).plans[0]
    doc["edits"][0]["stroke"] = np.round(plan.target.px, 1).tolist()
    return doc


def check_stretch(clip, doc, tmp_path, expected_frames: int):
    spec = tmp_path / "stretch.yaml"
    spec.write_text(yaml.safe_dump(doc))
    out = api.edit_clip(clip, spec)
    text_in = clip.read_bytes().decode("utf-8", "surrogateescape")
    before, after = data_lines(text_in), data_lines(out.bvh_text)
    first, last = doc["edits"][0]["range"]
    n = last - first + 1
    new_n = len(after) - len(before) + n
    assert new_n == expected_frames
    assert header_value(out.bvh_text, "Frames") == str(len(after))
    assert header_value(out.bvh_text, "Frame Time") == header_value(text_in, "Frame Time")
    assert after[:first] == before[:first]                      # byte-identical before
    assert after[first + new_n:] == before[last + 1:]           # same text (so value) after
    source = read_bvh(clip)
    edited = parse_bvh(out.bvh_text.encode("utf-8", "surrogateescape"), "edited")
    assert np.array_equal(edited.values[first + new_n:], source.values[last + 1:])
    assert np.array_equal(edited.values[first], source.values[first])   # ends kept
    assert np.array_equal(edited.values[first + new_n - 1], source.values[last])
    # no Euler step over 180 degrees inside the stretched range that the input did not have
    rot_cols = [c for j in range(len(source.skeleton))
                for c in source.skeleton.rotation_columns(j)]
    steps = np.abs(np.diff(edited.values[first - 1:first + new_n + 1, rot_cols], axis=0))
    had = np.abs(np.diff(source.values[first - 1:last + 2, rot_cols], axis=0)).max(axis=0)
    assert np.all((steps.max(axis=0) < 180.0) | (had > 180.0))
    # no seam where the stretched range meets the untouched frames, contacts still planted
    sk = source.skeleton
    pos0 = forward_kinematics(sk, source.values)[0]
    pos1 = forward_kinematics(sk, edited.values)[0]
    for old_end, new_end in ((first, first), (last, first + new_n - 1)):
        acc0 = np.linalg.norm(np.diff(pos0[old_end - 3:old_end + 4], 2, axis=0), axis=2).max()
        acc1 = np.linalg.norm(np.diff(pos1[new_end - 3:new_end + 4], 2, axis=0), axis=2).max()
        assert acc1 <= 1.5 * acc0 + 1e-9 * sk.height()
    (edit,) = out.report["edits"]
    mapping = np.asarray(edit["brush"]["stretch"]["old_to_new"])
    for c in out.report["contacts"]:
        lo, hi = max(c["first"], first), min(c["last"], last)
        if hi - lo < 2:
            continue
        j = sk.index[c["joint"]]
        slide0 = np.ptp(pos0[lo:hi + 1, j], axis=0).max()
        a, b = int(np.ceil(mapping[lo - first])), int(np.floor(mapping[hi - first]))
        slide1 = np.ptp(pos1[a:b + 1, j], axis=0).max()
        assert slide1 <= slide0 + 1e-3 * sk.height()
    stretch = edit["brush"]["stretch"]
    assert stretch["frames_before"] == len(before) and stretch["frames_after"] == len(after)
    assert stretch["range_after"] == [first, first + new_n - 1]
    assert stretch["shift"] == new_n - n
    assert stretch["old_to_new"][0] == first and stretch["old_to_new"][-1] == first + new_n - 1
    assert np.all(np.diff(stretch["old_to_new"]) > 0)
    assert out.report["inputs"]["clip_frames"] == len(before)
    assert edit["status"] == "ok"
    return out, edit


def test_stretch_example_gives_80_frames(tmp_path):
    spec = ROOT / "stroke_specs" / "examples" / "walk_time_stretch.yaml"
    out, edit = check_stretch(SAMPLES / "walk.bvh", yaml.safe_load(spec.read_text()),
                              tmp_path, 80)
    brush = edit["brush"]
    ratio = brush["mean_brushed_step_after"] / brush["mean_brushed_step_before"]
    assert ratio == pytest.approx(0.5, abs=0.05)


def test_speed_up_shrinks_the_range(tmp_path):
    motion = read_bvh(SAMPLES / "walk.bvh")
    doc = stretch_doc(motion, ["LeftShoulder", "LeftHand"], 140, (120, 159), 2.0)
    check_stretch(SAMPLES / "walk.bvh", doc, tmp_path, 20)


@pytest.mark.parametrize("name,frame", [("cmu_01_01.bvh", 600),
                                        ("lafan1_push1_subject2.bvh", 300)])
def test_stretch_on_real_clips(tmp_path, name, frame):
    clip = shared_clip(name)
    motion = read_bvh(clip)
    doc = stretch_doc(motion, ["RightShoulder", "RightHand"], frame, (frame - 20, frame + 19),
                      0.5)
    check_stretch(clip, doc, tmp_path, 80)


@pytest.mark.parametrize("rng", [(80, 119), (200, 239)])
def test_stretch_in_a_dynamic_space(tmp_path, rng):
    """A dynamic space spreads the frames by their index, so each stretched frame is shown
    where the old frame it plays is: the stretched path lies on the input's as shown
    (before: a new frame's own index shifted it, 1.5 units per frame of the change, the edit
    exited 3 at 208 px, mean 77; a range ending at the clip's last frame indexed the warp
    past the clip: internal error)."""
    motion = read_bvh(SAMPLES / "wave.bvh")
    doc = stretch_doc(motion, ["RightShoulder", "RightHand"], rng[0] + 20, rng, 0.5,
                      space={"dynamic": 1.5})
    out, edit = check_stretch(SAMPLES / "wave.bvh", doc, tmp_path, 80)
    assert edit["residual_px"]["after"]["max"] < 0.5, edit["residual_px"]["after"]


def test_stretch_times():
    mask = np.ones(40, dtype=bool)
    times = stretch_times(mask, 0.5)
    assert len(times) == 80 and times[0] == 0 and times[-1] == 39
    assert np.all(np.diff(times) > 0)
    middle = np.diff(times)[30:50].mean()
    assert middle < 0.5  # slower than half speed in the middle, easing in at the ends
    assert np.diff(times)[0] > np.diff(times)[40]
    assert np.array_equal(stretch_times(mask, 1.0), np.arange(40.0))
    part = np.zeros(40, dtype=bool)
    part[10:20] = True
    assert len(stretch_times(part, 0.5)) == 50


def test_resample_slerps_rotations_and_keeps_whole_frames():
    motion = read_bvh(SAMPLES / "wave.bvh")
    sk = motion.skeleton
    first, last = 50, 59
    times = np.linspace(first, last, 19)            # every half frame
    out = resample_range(motion, first, last, times)
    assert out.num_frames == motion.num_frames + 9
    assert np.array_equal(out.values[first:first + 19:2], motion.values[first:last + 1])
    j = sk.index["RightForeArm"]
    rots = Rotation.from_matrix(local_rotations(sk, motion.values[first:last + 1])[:, j])
    want = Slerp(np.arange(first, last + 1), rots)(times[1::2])
    got = Rotation.from_matrix(local_rotations(sk, out.values[first + 1:first + 19:2])[:, j])
    assert np.degrees((want.inv() * got).magnitude()).max() < 1e-6
    identity = resample_range(motion, first, last, np.arange(first, last + 1.0))
    assert np.array_equal(identity.values, motion.values)
    with pytest.raises(ValueError):
        resample_range(motion, first, last, np.array([first, last + 1.0]))


def test_absurd_stretch_is_one_clear_error(tmp_path):
    from click.testing import CliRunner

    from sketchimo_cli.cli import main

    doc = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "walk_time_stretch.yaml")
                         .read_text())
    doc["edits"][0]["brush"]["retime"]["weight"] = 1e-6
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump(doc))
    result = CliRunner().invoke(main, ["edit", str(SAMPLES / "walk.bvh"), str(spec), "-o",
                                       str(tmp_path / "o.bvh")])
    assert result.exit_code == 2
    assert "edits[0].brush.retime.weight: a time stretch" in result.output
    assert not (tmp_path / "o.bvh").exists()


def test_a_later_edit_works_on_the_stretched_clip():
    motion = read_bvh(SAMPLES / "walk.bvh")
    doc = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "walk_time_stretch.yaml")
                         .read_text())
    hips = yaml.safe_load((ROOT / "stroke_specs" / "examples" / "walk_hips_path.yaml")
                          .read_text())["edits"][0]
    hips = dict(hips, camera="side", frame=hips["frame"] + 60,
                range=[hips["range"][0] + 60, hips["range"][1] + 60])
    doc["edits"].append(hips)
    run = run_spec(motion, parse_spec(yaml.safe_dump(doc)))
    assert run.motion.num_frames == motion.num_frames + 40
    held = run.figures[1].held_contacts
    shifted = {(c.joint, c.first + 40, c.last + 40) for c in run.contacts if c.first > 159}
    assert held and all((motion.skeleton.index[h.joint], h.first, h.last) in shifted
                        for h in held if h.first > 200)
    assert run.figures[1].solver.success
