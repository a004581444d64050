"""The solved edit (issue: sketched edit with casadi/IPOPT): strokes are met, everything else
is left exactly alone, no seams, contacts hold, limits hold, results are deterministic."""

from __future__ import annotations

import json
import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from sketchimo_cli import api
from sketchimo_cli.cli import main
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations
from sketchimo_cli.motion.profiles import limit_violation_deg

from .conftest import ROOT, SHARED_MOCAP

EXAMPLES = sorted((ROOT / "stroke_specs" / "examples").glob("*.yaml"))
REGRESSION = sorted((ROOT / "tests" / "specs").glob("*.yaml"))
_BREAK = re.compile(r"\r\n|\r|\n")


def clip_of(spec: Path) -> Path:
    """The clip a spec names in its header comment (sample_motions/... or shared/mocap/...)."""
    text = spec.read_text()
    found = re.search(r"sample_motions/[\w.-]+\.bvh", text)
    if found:
        return ROOT / found.group(0)
    found = re.search(r"shared/mocap/([\w.-]+\.bvh)", text)
    return SHARED_MOCAP / found.group(1)


def spec_params():
    out = [pytest.param(p, id=p.stem) for p in EXAMPLES]
    for p in REGRESSION:
        marks = [] if clip_of(p).is_file() else [pytest.mark.skip(
            reason=f"real clip not available: {clip_of(p)} is absent")]
        out.append(pytest.param(p, id=p.stem, marks=marks))
    return out


@lru_cache(maxsize=64)
def outcome(spec: Path):
    """Run each spec once per test session."""
    return api.edit_clip(clip_of(spec), spec)


def stretches(edit: dict) -> bool:
    """A time stretch changes the clip's length: tests/test_stretch.py checks it."""
    return edit["brush"].get("keep_length") is False


def motion_lines(text: str) -> list[str]:
    body = text.split("MOTION", 1)[1]
    return [line for line in _BREAK.split(body) if line.strip()][2:]


@pytest.mark.parametrize("spec", spec_params())
def test_reachable_stroke_is_met(spec):
    out = outcome(spec)
    for edit in out.report["edits"]:
        assert edit["solver"]["success"], edit["solver"]
        if "twist" in edit or stretches(edit):  # no stroke to meet: test_twist/test_stretch
            continue
        after = edit["residual_px"]["after"]
        assert edit["residual_px"]["before"]["max"] > 3 * edit["gate"]["value"]
        if edit["gate"]["figure"] == "shape_px.hausdorff":  # a path's shape vs the stroke
            shape = edit["shape_px"]
            assert shape["hausdorff"] <= 3.0 and shape["mean"] <= 1.0, shape
        else:
            assert after["mean"] <= 1.0 and after["max"] <= 3.0, after
    assert out.status == "ok"


@pytest.mark.parametrize("spec", spec_params())
def test_everything_outside_the_edit_is_byte_identical(spec):
    out = outcome(spec)
    clip = clip_of(spec)
    original = read_bvh(clip)
    before = motion_lines(clip.read_bytes().decode("utf-8", "surrogateescape"))
    after = motion_lines(out.bvh_text)
    if any(stretches(e) for e in out.report["edits"]):
        pytest.skip("a time stretch shifts the frames after it: tests/test_stretch.py")
    assert len(before) == len(after)
    sk = original.skeleton
    for edit in out.report["edits"]:
        first, last = edit["range"]
        for f in list(range(0, first + 1)) + list(range(last, len(before))):
            assert after[f] == before[f], f"frame {f} outside the edit's inner range changed"
        moving = {sk.index[n] for n in edit["moving_joints"]}
        if edit["translated_joint"]:
            moving.add(sk.index[edit["translated_joint"]])  # root path: its translation
        still = [c for j in range(len(sk)) if j not in moving for c in sk.channel_columns(j)]
        for f in range(first, last + 1):
            b, a = before[f].split(), after[f].split()
            assert [a[c] for c in still] == [b[c] for c in still], f"frame {f}"


@pytest.mark.parametrize("spec", spec_params())
def test_no_seam_contacts_hold_limits_hold(spec):
    out = outcome(spec)
    if any(stretches(e) for e in out.report["edits"]):
        pytest.skip("a time stretch shifts the frames after it: tests/test_stretch.py")
    clip = clip_of(spec)
    original = read_bvh(clip)
    edited = parse_bvh(out.bvh_text.encode("utf-8", "surrogateescape"))
    sk = original.skeleton
    height = sk.height()
    pos0, _ = forward_kinematics(sk, original.values)
    pos1, _ = forward_kinematics(sk, edited.values)
    for edit in out.report["edits"]:
        first, last = edit["range"]
        for lo, hi in ((first, min(first + 5, last)), (max(last - 5, first), last)):
            span = slice(max(lo - 1, 0), min(hi + 2, len(pos0)))
            acc0 = np.linalg.norm(np.diff(pos0[span], 2, axis=0), axis=2).max()
            acc1 = np.linalg.norm(np.diff(pos1[span], 2, axis=0), axis=2).max()
            assert acc1 <= 1.5 * acc0 + 1e-9 * height, (lo, hi, acc0, acc1)
        held = [c["drift_of_height"] for c in edit.get("contacts", []) if c["held"]]
        assert max(held, default=0.0) <= 0.005, edit.get("contacts")
        assert edit["limit_violations"]["count"] == 0
    rot0 = local_rotations(sk, original.values)
    rot1 = local_rotations(sk, edited.values)
    profile = out.run.profile
    grew = limit_violation_deg(profile, sk, rot1) - limit_violation_deg(profile, sk, rot0)
    assert grew.max(initial=0.0) <= 1e-3


@pytest.mark.parametrize("spec", [p for p in spec_params() if "body_line" in p.id])
def test_body_line_top_joint_keeps_its_position(spec):
    out = outcome(spec)
    original = read_bvh(clip_of(spec))
    edited = parse_bvh(out.bvh_text.encode("utf-8", "surrogateescape"))
    sk = original.skeleton
    for plan in out.run.plans:
        top = plan.top_joint
        pos0, _ = forward_kinematics(sk, original.values)
        pos1, _ = forward_kinematics(sk, edited.values)
        assert np.max(np.abs(pos1[:, top] - pos0[:, top])) <= 1e-6 * sk.height()


def test_empty_edit_list_reproduces_motion_tokens(tmp_path):
    spec = tmp_path / "empty.yaml"
    spec.write_text("sketchimo: 1\ncameras: {}\nedits: []\n")
    clip = ROOT / "sample_motions" / "walk.bvh"
    out = tmp_path / "out.bvh"
    result = CliRunner().invoke(main, ["edit", str(clip), str(spec), "-o", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert motion_lines(out.read_text()) == motion_lines(clip.read_text())


def test_two_runs_give_byte_identical_bvh_and_report(tmp_path):
    spec = ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml"
    clip = clip_of(spec)
    texts = []
    for k in range(2):
        out, rep = tmp_path / f"o{k}.bvh", tmp_path / f"r{k}.json"
        result = CliRunner().invoke(main, ["edit", str(clip), str(spec), "-o", str(out),
                                           "--report", str(rep), "-q"])
        assert result.exit_code == 0, result.output
        report = json.loads(rep.read_text())
        report.pop("timings")
        report.pop("output")
        texts.append((out.read_bytes(), json.dumps(report, sort_keys=True)))
    assert texts[0] == texts[1]
