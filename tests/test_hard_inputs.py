"""A catalogue of hard and bad inputs for `sketchimo edit` (issue: hard inputs).

Every case runs the real command (click's CliRunner) on the sample clips and checks the three
promises of the CLI: no crash (no traceback, finite numbers in the BVH and in the report), a
clear report (residuals, warnings, one error line) and the right exit code (0 ok, 3 when IPOPT
failed or a residual stays over --max-residual-px, 2 on bad input with no output written).
Strokes are built programmatically: a framing camera, the target's projected path from a
planning-only run, then a stroke derived from it (shifted, pushed off-screen, or the
projection of a deformed motion from `tests/synthetic.py`).

The bugs this catalogue found first (no warning for an unreached stroke, limits exceeded, a
one- or two-frame joint path not edited, short ranges over-damped, casadi noise at depth 0,
a contradictory solver status, a directory as output, a NaN residual limit, a report over the
clip) are fixed; their tests stay as regressions.
"""

from __future__ import annotations

import json
import math
import re
import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from sketchimo_cli import api
from sketchimo_cli.cli import main
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.motion.profiles import detect_profile, limit_violation_deg
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import sample_at
from sketchimo_cli.spec.schema import parse_spec

from .conftest import SAMPLES
from .synthetic import framing_camera, synthetic_stroke

MAX_PX = 3.0          # the CLI's default --max-residual-px
ARM = ["LeftShoulder", "LeftHand"]
_BREAK = re.compile(r"\r\n|\r|\n")


# --------------------------------------------------------------------------- helpers


@lru_cache(maxsize=8)
def motion(name: str) -> Motion:
    """A sample clip, read once per session (tests never change it)."""
    return api.load_motion(SAMPLES / f"{name}.bvh")


def draft(clip: str, edit: dict, camera: dict | None = None, view: str = "side",
          distance: float = 3.0) -> dict:
    """A one-edit spec on `clip` with camera 'cam' (a framing camera on the edit's frame unless
    given) and a placeholder stroke; the edit's keys override the defaults."""
    cam = camera or framing_camera(motion(clip), edit["frame"], view, distance=distance)
    return {"sketchimo": 1, "cameras": {"cam": cam},
            "edits": [{"camera": "cam", "stroke": [[0.0, 0.0], [1.0, 1.0]], **edit}]}


def plan_of(clip: str | Motion, spec: dict, index: int = -1):
    """The sketch plan of an edit of `spec`, planned (not solved) on the clip."""
    m = motion(clip) if isinstance(clip, str) else clip
    return run_spec(m, parse_spec(yaml.safe_dump(spec)), solve=False).plans[index]


def with_stroke(spec: dict, stroke, index: int = -1) -> dict:
    spec["edits"][index]["stroke"] = np.round(np.asarray(stroke, dtype=float), 1).tolist()
    return spec


def look_at(position, target, up=None, resolution=(1920, 1080)) -> dict:
    """A look-at camera; `up` defaults to the world axis least aligned with the view."""
    position, target = np.asarray(position, float), np.asarray(target, float)
    if up is None:
        view = (target - position) / np.linalg.norm(target - position)
        up = np.eye(3)[int(np.argmin(np.abs(view)))]
    return {"position": [float(v) for v in position], "look_at": [float(v) for v in target],
            "up": [float(v) for v in up], "fov_y": 40.0, "resolution": list(resolution)}


def _reject_constant(name: str):
    raise ValueError(f"report JSON holds {name}: not valid JSON")


@dataclass
class Run:
    code: int
    stderr: str
    out: Path
    rep: Path
    exception: BaseException | None

    @property
    def report(self) -> dict:
        # Strict JSON: NaN / Infinity in a report are a bug, not a number.
        return json.loads(self.rep.read_text(), parse_constant=_reject_constant)

    @property
    def bvh(self) -> Motion:
        return read_bvh(self.out)

    @property
    def edits(self) -> list[dict]:
        return self.report["edits"]


def run_edit(tmp_path: Path, clip: str | Path, spec: dict | None, *extra: str,
             spec_path: Path | None = None, out: Path | None = None,
             rep: Path | None = None) -> Run:
    """`sketchimo edit CLIP SPEC -o OUT --report REP EXTRA...` in-process."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    clip_path = clip if isinstance(clip, Path) else SAMPLES / f"{clip}.bvh"
    if spec_path is None:
        spec_path = tmp_path / "spec.yaml"
        spec_path.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = out or tmp_path / "out.bvh"
    rep = rep or tmp_path / "report.json"
    args = ["edit", str(clip_path), str(spec_path), "-o", str(out), "--report", str(rep)]
    result = CliRunner().invoke(main, args + list(extra))
    exc = result.exception if not isinstance(result.exception, SystemExit) else None
    return Run(result.exit_code, result.stderr, out, rep, exc)


def assert_sound(run: Run, max_px: float = MAX_PX, bvh_expected: bool = True) -> None:
    """No crash; the exit code, each edit's status and the overall status agree with the
    solver and the residuals; every number in the report and the BVH is finite."""
    assert run.exception is None, f"crashed: {run.exception!r}\n{run.stderr}"
    assert "Traceback" not in run.stderr, run.stderr
    assert run.rep.is_file(), f"no report written\n{run.stderr}"
    report = run.report
    for e in report["edits"]:
        after = e["residual_px"]["after"]
        for value in (after["mean"], after["max"], *e["residual_px"]["per_vertex_after"],
                      e["residual_px"]["before"]["max"], e["max_joint_displacement"]["max"]):
            assert math.isfinite(value), e["residual_px"]
        # The gate reads the figure the report names (a path's Hausdorff distance, else the
        # per-vertex max), against the run's limit.
        gate = e.get("gate") or {"value": after["max"], "limit": max_px}
        wanted = ("solver_failed" if not e["solver"]["success"] else
                  "residual_over_limit" if gate["value"] > gate["limit"] else "ok")
        assert e["status"] == wanted, (e["status"], e["solver"], after, gate)
    statuses = [e["status"] for e in report["edits"]]
    overall = next((s for s in ("solver_failed", "residual_over_limit") if s in statuses), "ok")
    assert report["status"] == overall, (report["status"], statuses)
    failed = overall != "ok"
    assert run.code == (3 if failed else 0), (run.code, report["status"], run.stderr)
    if bvh_expected:
        assert run.out.is_file(), run.stderr
        edited = run.bvh
        assert np.isfinite(edited.values).all(), "NaN or inf in the written BVH"


def motion_lines(path: Path) -> list[str]:
    """The data lines of a BVH file, one per frame, as written."""
    body = path.read_bytes().decode("utf-8", "surrogateescape").split("MOTION", 1)[1]
    return [line for line in _BREAK.split(body) if line.strip()][2:]


def limit_growth_deg(clip: str, edited: Motion) -> np.ndarray:
    """F x J: how much further outside its limit box each joint is after the edit (degrees,
    via the profile helpers, independent of the report)."""
    sk = motion(clip).skeleton
    profile = detect_profile(sk)
    before = limit_violation_deg(profile, sk, local_rotations(sk, motion(clip).values))
    after = limit_violation_deg(profile, sk, local_rotations(sk, edited.values))
    return after - before


def screen_height_px(clip: str, plan) -> float:
    """The skeleton height in pixels at the target's mean depth."""
    depth = float(np.mean(np.abs(plan.target.depths)))
    return plan.camera.fx * motion(clip).skeleton.height() / depth


# --------------------------------------------------------------------------- 1 unreachable


def unreachable_spec() -> dict:
    """The walk's left-hand path redrawn 3 skeleton heights to the left, on screen (a far
    camera keeps the whole stroke inside the image)."""
    spec = draft("walk", {"frame": 150, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": [130, 170]}, distance=8.0)
    plan = plan_of("walk", spec)
    shift = np.array([-3.0 * screen_height_px("walk", plan), 0.0])
    stroke = sample_at(plan.target.px, np.linspace(0.0, 1.0, 41)) + shift
    assert stroke.min() > 0 and stroke[:, 0].max() < 1920, stroke  # on screen
    return with_stroke(spec, stroke)


def test_unreachable_stroke_is_best_effort_with_exit_3(tmp_path):
    """A stroke 3 skeleton heights away: the solve still succeeds and gets as close as it can
    (mean residual drops), the residual is reported over the limit, the BVH is written with
    finite values, and the exit code is 3."""
    run = run_edit(tmp_path, "walk", unreachable_spec())
    assert_sound(run)
    assert run.code == 3
    (e,) = run.edits
    assert e["solver"]["success"], e["solver"]
    after, before = e["residual_px"]["after"], e["residual_px"]["before"]
    assert after["max"] > 100.0 and run.report["status"] == "residual_over_limit"
    assert after["mean"] < before["mean"] - 10.0, (before, after)
    assert "residual over limit" in run.stderr


def test_unreachable_stroke_strict_writes_report_but_no_bvh(tmp_path):
    """With --strict an unreachable stroke writes no BVH, but the report is still written and
    says why; the exit code stays 3."""
    run = run_edit(tmp_path, "walk", unreachable_spec(), "--strict")
    assert_sound(run, bvh_expected=False)
    assert run.code == 3
    assert not run.out.exists()
    assert run.report["status"] == "residual_over_limit"
    assert "--strict" in run.stderr


def test_unreachable_stroke_warns(tmp_path):
    """An edit that cannot reach its stroke is named in a warning (stderr and report), so a
    pipeline log says which edit missed and by how much."""
    run = run_edit(tmp_path, "walk", unreachable_spec(), "-q")
    assert run.code == 3
    assert any(w.startswith("edits[0]") for w in run.report["warnings"]), run.report["warnings"]
    assert re.search(r"sketchimo: warning: edits\[0\].*px", run.stderr), run.stderr


def test_unreachable_stroke_keeps_joint_limits(tmp_path):
    """Best effort never means breaking a joint limit: the report counts no violation and the
    profile helpers find no joint further outside its limits than in the input."""
    run = run_edit(tmp_path, "walk", unreachable_spec())
    assert run.code == 3
    assert run.edits[0]["limit_violations"]["count"] == 0, run.edits[0]["limit_violations"]
    assert limit_growth_deg("walk", run.bvh).max() <= 1e-3


# --------------------------------------------------------------------------- 2 off-screen


def offscreen_spec() -> dict:
    spec = draft("walk", {"frame": 150, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": [130, 170]})
    stroke = sample_at(plan_of("walk", spec).target.px, np.linspace(0.0, 1.0, 41))
    stroke[:, 0] = -5000.0
    return with_stroke(spec, stroke)


@pytest.mark.parametrize("limit, code", [("3", 3), ("1e9", 0)])
def test_offscreen_stroke_warns_and_exit_follows_residual(tmp_path, limit, code):
    """A stroke entirely at x = -5000 px: a warning that it lies outside the image on stderr
    and in the report, no crash, and the exit code the residual dictates (3 at the default
    limit, 0 when the limit is huge)."""
    run = run_edit(tmp_path, "walk", offscreen_spec(), "--max-residual-px", limit)
    assert_sound(run, max_px=float(limit))
    assert run.code == code
    assert re.search(r"sketchimo: warning: edits\[0\]\.stroke: entirely outside the image of "
                     r"camera 'cam'", run.stderr), run.stderr
    assert any("entirely outside the image" in w for w in run.report["warnings"])


# --------------------------------------------------------------------------- 3 short ranges


def _changed_frames(clip: str, out: Path) -> list[int]:
    before, after = motion_lines(SAMPLES / f"{clip}.bvh"), motion_lines(out)
    assert len(before) == len(after)
    return [f for f, (b, a) in enumerate(zip(before, after)) if a != b]


def test_one_frame_range_body_line_is_edited_directly(tmp_path):
    """`range: [120, 120]` with a body line: a warning that the frame is edited directly, the
    stroke is met on that frame, and no other frame changes."""
    spec = draft("walk", {"frame": 120, "select": ARM, "target": "body_line",
                          "range": [120, 120]})
    plan = plan_of("walk", spec)
    with_stroke(spec, synthetic_stroke(motion("walk"), plan, [("LeftArm", (0, 1, 0), -20.0)]))
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 0
    assert run.edits[0]["residual_px"]["before"]["max"] > 20.0
    assert "edited directly" in run.stderr
    assert any("edited directly" in w for w in run.report["warnings"])
    assert _changed_frames("walk", run.out) == [120]


@pytest.mark.parametrize("frame_range", [[119, 120], [120, 121]])
def test_two_frame_range_body_line(tmp_path, frame_range):
    """A two-frame range with a body line: edited directly at t_c, stroke met, only t_c
    changes."""
    spec = draft("walk", {"frame": 120, "select": ARM, "target": "body_line",
                          "range": frame_range})
    plan = plan_of("walk", spec)
    with_stroke(spec, synthetic_stroke(motion("walk"), plan, [("LeftArm", (0, 1, 0), -20.0)]))
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 0
    assert _changed_frames("walk", run.out) == [120]


def one_frame_path_spec(frame_range) -> dict:
    """The left hand's path over a 1- or 2-frame range, redrawn 40 px higher."""
    spec = draft("walk", {"frame": 120, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": frame_range})
    px = plan_of("walk", spec).target.px
    stroke = px + [0.0, -40.0] if len(px) > 1 else np.array([px[0] + [0, -40], px[0] + [2, -80]])
    return with_stroke(spec, stroke)


@pytest.mark.parametrize("frame_range", [[120, 120], [120, 121]])
def test_one_or_two_frame_joint_path_does_not_crash(tmp_path, frame_range):
    """`range: [120, 120]` / `[120, 121]` for a joint path: no crash, the 'edited directly'
    warning, frames other than t_c untouched, exit code as the residual dictates."""
    run = run_edit(tmp_path, "walk", one_frame_path_spec(frame_range))
    assert_sound(run)
    assert any("edited directly" in w for w in run.report["warnings"])
    assert set(_changed_frames("walk", run.out)) <= {120}


@pytest.mark.parametrize("frame_range", [[120, 120], [120, 121]])
def test_one_or_two_frame_joint_path_meets_the_stroke_at_t_c(tmp_path, frame_range):
    """The directly edited frame t_c lands on the stroke (the hand moves ~40 px up)."""
    run = run_edit(tmp_path, "walk", one_frame_path_spec(frame_range))
    (e,) = run.edits
    assert e["residual_px"]["per_vertex_after"][0] <= MAX_PX, e["residual_px"]
    assert _changed_frames("walk", run.out) == [120]


def test_three_frame_range_meets_a_reachable_stroke(tmp_path):
    """The shortest range with a free frame, [t_c - 1, t_c + 1], reaches a stroke the
    skeleton can draw (the projection of a deformed copy of the motion)."""
    spec = draft("walk", {"frame": 120, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": [119, 121]})
    plan = plan_of("walk", spec)
    with_stroke(spec, synthetic_stroke(motion("walk"), plan, [("LeftArm", (0, 1, 0), -20.0)]))
    run = run_edit(tmp_path, "walk", spec)
    assert run.code == 0, run.edits[0]["residual_px"]


@pytest.mark.parametrize("frame, frame_range", [(20, [0, 40]), (0, [0, 40]),
                                                (279, [259, 299]), (299, [259, 299])],
                         ids=["start", "start-tc0", "end", "end-tcF-1"])
def test_range_touching_the_clip_ends(tmp_path, frame, frame_range):
    """Ranges [0, 40] and [F-41, F-1] (t_c inside or on the clip's end frame): a reachable
    stroke is met, frames outside the range's interior are byte-identical, no NaN."""
    assert motion("walk").num_frames == 300
    spec = draft("walk", {"frame": frame, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": frame_range})
    plan = plan_of("walk", spec)
    with_stroke(spec, synthetic_stroke(motion("walk"), plan, [("LeftArm", (0, 1, 0), -10.0)]))
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 0
    first, last = frame_range
    changed = _changed_frames("walk", run.out)
    assert changed and min(changed) > first and max(changed) < last


# --------------------------------------------------------------------------- 4 root selections


def test_root_path_moves_the_root_translation_and_holds_the_feet(tmp_path):
    """`select: [Hips]`: the root path edit moves the root's translation only (its rotation
    and every upper-body channel are untouched) and planted feet stay where they were."""
    spec = draft("walk", {"frame": 150, "select": ["Hips"], "range": [120, 180]})
    plan = plan_of("walk", spec)
    with_stroke(spec, synthetic_stroke(motion("walk"), plan, [], shift=(0.0, -6.0, 0.0)))
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 0
    (e,) = run.edits
    assert e["target"] == {"kind": "joint_path", "joints": ["Hips"]}
    sk = motion("walk").skeleton
    before, after = motion_lines(SAMPLES / "walk.bvh"), motion_lines(run.out)
    root_pos = list(sk.position_columns(sk.index["Hips"]).values())
    moving = {sk.index[n] for n in e["moving_joints"]}
    still = [c for j in range(len(sk)) if j not in moving for c in sk.channel_columns(j)
             if c not in root_pos]
    for f in range(len(before)):
        assert [after[f].split()[c] for c in still] == [before[f].split()[c] for c in still]
    pos0 = forward_kinematics(sk, motion("walk").values)[0]
    pos1 = forward_kinematics(sk, run.bvh.values)[0]
    assert np.linalg.norm(pos1[:, 0] - pos0[:, 0], axis=1).max() > 4.0  # the hips went down
    assert e["held_contacts"] and e["contact_drift"]["of_height"] <= 0.005
    for c in e["held_contacts"]:
        lo, hi = max(c["first"], 120), min(c["last"], 180)
        if lo <= hi:
            j = sk.index[c["joint"]]
            slip = np.linalg.norm(pos1[lo:hi + 1, j] - pos0[lo:hi + 1, j], axis=1).max()
            assert slip <= 0.005 * sk.height(), (c, slip)


def test_body_line_whose_top_joint_is_the_root(tmp_path):
    """`select: [Hips, Head]` as a body line: the stroke is met, the root (the top-most joint)
    keeps its world position on every frame, and contacts hold."""
    spec = draft("jump", {"frame": 100, "select": ["Hips", "Head"], "target": "body_line",
                          "range": [80, 120]})
    plan = plan_of("jump", spec)
    with_stroke(spec, synthetic_stroke(motion("jump"), plan, [("Spine1", (1, 0, 0), 12.0),
                                                              ("Spine2", (1, 0, 0), 12.0)]))
    run = run_edit(tmp_path, "jump", spec)
    assert_sound(run)
    assert run.code == 0
    (e,) = run.edits
    assert e["target"]["joints"][0] == "Hips" and e["residual_px"]["before"]["max"] > 20.0
    sk = motion("jump").skeleton
    pos0 = forward_kinematics(sk, motion("jump").values)[0]
    pos1 = forward_kinematics(sk, run.bvh.values)[0]
    assert np.abs(pos1[:, 0] - pos0[:, 0]).max() <= 1e-6 * sk.height()
    assert e["contact_drift"]["of_height"] <= 0.005


# --------------------------------------------------------------------------- 5-6 hinge


def hinge_spec(select: list[str], axis, degrees: float, view: str) -> dict:
    """A body-line stroke drawn from the walk's left arm with the elbow turned `degrees`
    about a forearm-local `axis` (the sample elbow is a hinge about -y, limits y [-150, 10]:
    +y turns it into hyper-extension, z bends it sideways out of its plane)."""
    spec = draft("walk", {"frame": 150, "select": select, "target": "body_line",
                          "range": [130, 170]}, view=view)
    plan = plan_of("walk", spec)
    return with_stroke(spec, synthetic_stroke(motion("walk"), plan,
                                              [("LeftForeArm", axis, degrees)]))


def test_hyperextension_stroke_with_a_free_shoulder_keeps_limits(tmp_path):
    """A body line [LeftArm, LeftHand] drawn with the elbow bent 80 deg backwards: the shoulder
    (a ball joint) turns so the elbow bends forwards instead; the stroke is met and no limit
    is exceeded (report and profile helpers agree)."""
    spec = hinge_spec(["LeftArm", "LeftHand"], (0, 1, 0), 80.0, "side")
    # Bending the elbow forwards instead moves it in depth: the spec frees depth for that.
    spec["settings"] = {"weights": {"depth": 1e-4}}
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 0
    assert run.edits[0]["limit_violations"]["count"] == 0
    assert limit_growth_deg("walk", run.bvh).max() <= 1e-3


def test_hyperextension_stroke_on_the_hinge_alone_is_reported(tmp_path):
    """A body line [LeftForeArm, LeftHand] (only the elbow hinge moves) drawn bent 80 deg past
    straight: no crash, finite output, the residual is reported and exit 3."""
    run = run_edit(tmp_path, "walk", hinge_spec(["LeftForeArm", "LeftHand"], (0, 1, 0), 80.0,
                                                "side"))
    assert_sound(run)
    assert run.code == 3
    (e,) = run.edits
    assert e["moving_joints"] == ["LeftForeArm"]
    assert e["residual_px"]["after"]["max"] > 20.0


def test_hyperextension_stroke_on_the_hinge_alone_keeps_limits(tmp_path):
    """Limits are never exceeded in the output: limit_violations.count == 0 in the report and
    no joint further out of its limit box (profile helpers)."""
    run = run_edit(tmp_path, "walk", hinge_spec(["LeftForeArm", "LeftHand"], (0, 1, 0), 80.0,
                                                "side"))
    assert run.edits[0]["limit_violations"]["count"] == 0, run.edits[0]["limit_violations"]
    assert limit_growth_deg("walk", run.bvh).max() <= 1e-3


def test_hinge_asked_to_bend_sideways(tmp_path):
    """[LeftForeArm, LeftHand] with a stroke bent 40 deg out of the elbow's plane (front view):
    only the forearm's hinge moves (every other channel is byte-identical and the forearm
    turns about its hinge axis alone), the residual is reported and the exit code is 3."""
    spec = hinge_spec(["LeftForeArm", "LeftHand"], (0, 0, 1), 40.0, "front")
    # A loose depth term: the hinge may then trade depth for the sideways stroke.
    spec["settings"] = {"weights": {"depth": 1e-4}}
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 3
    (e,) = run.edits
    assert e["moving_joints"] == ["LeftForeArm"]
    assert len(e["residual_px"]["per_vertex_after"]) == 2
    assert e["residual_px"]["after"]["max"] > MAX_PX
    sk = motion("walk").skeleton
    j = sk.index["LeftForeArm"]
    forearm = set(sk.channel_columns(j))
    before, after = motion_lines(SAMPLES / "walk.bvh"), motion_lines(run.out)
    for f in range(len(before)):
        b, a = before[f].split(), after[f].split()
        assert [x for c, x in enumerate(a) if c not in forearm] == \
               [x for c, x in enumerate(b) if c not in forearm], f
    r0 = Rotation.from_matrix(local_rotations(sk, motion("walk").values)[:, j])
    r1 = Rotation.from_matrix(local_rotations(sk, run.bvh.values)[:, j])
    turn = (r0.inv() * r1).as_rotvec()
    assert np.abs(turn[:, [0, 2]]).max() <= 1e-5  # the sample elbow's hinge axis is local y
    assert np.abs(turn[:, 1]).max() > np.radians(1.0)


# --------------------------------------------------------------------------- 7 edge-on views


def edge_on_spec(case: str) -> tuple[str, dict]:
    """Cameras that see the target edge-on, with a short stroke drawn beside it."""
    if case == "toe_point":  # a planted toe: its path projects to one pixel
        clip, edit = "wave", {"frame": 120, "select": ["LeftToeBase"], "range": [90, 150]}
        spec = draft(clip, edit, view="front")
    else:
        clip = "walk"
        sk = motion(clip).skeleton
        pos = forward_kinematics(sk, motion(clip).values)[0]
        hand, arm = sk.index["LeftHand"], sk.index["LeftArm"]
        height = sk.height()
        if case == "along_path":  # looking down the hand's path: a near-point
            edit = {"frame": 150, "select": ARM, "target": {"joint_path": "LeftHand"},
                    "range": [130, 170]}
            way = pos[170, hand] - pos[130, hand]
            way /= np.linalg.norm(way)
            camera = look_at(pos[130, hand] - 3 * height * way, pos[170, hand])
        else:  # "along_bone": looking down the arm at t_c: the body line is a near-point
            edit = {"frame": 150, "select": ["LeftArm", "LeftHand"], "target": "body_line",
                    "range": [130, 170]}
            bone = pos[150, hand] - pos[150, arm]
            bone /= np.linalg.norm(bone)
            camera = look_at(pos[150, hand] + 2 * height * bone, pos[150, arm])
        spec = draft(clip, edit, camera=camera)
    px = plan_of(clip, spec).target.px
    assert np.ptp(px, axis=0).max() < 25.0, np.ptp(px, axis=0)  # really seen edge-on
    centre = px.mean(axis=0)
    return clip, with_stroke(spec, [centre, centre + [60, -40], centre + [120, -60]])


@pytest.mark.parametrize("case", ["along_path", "along_bone", "toe_point"])
def test_target_seen_edge_on(tmp_path, case):
    """A path or body line that projects to a near-point (camera looking along the hand's
    swing, down the arm, or at a planted toe whose path is one pixel): no crash, no NaN in the
    BVH or report, exit code as the residuals dictate."""
    clip, spec = edge_on_spec(case)
    run = run_edit(tmp_path, clip, spec)
    assert_sound(run)


# --------------------------------------------------------------------------- 8 behind camera


def behind_spec(case: str) -> dict:
    sk = motion("walk").skeleton
    pos = forward_kinematics(sk, motion("walk").values)[0]
    side = np.array([1.0, 0.0, 0.0])
    hand = pos[150, sk.index["LeftHand"]]
    if case == "looking_away":  # the whole character behind the camera
        centre = pos[150].mean(axis=0)
        camera = look_at(centre + sk.height() * side, centre + 2 * sk.height() * side)
    elif case == "at_hand":  # the camera sits on the hand at t_c (depth 0), looking sideways
        camera = look_at(hand, hand + sk.height() * side)
    else:  # "straddle": just above the hand, looking along the walk: the path crosses depth 0
        ahead = np.array([0.0, 20.0, 0.3])
        camera = look_at(hand + ahead, hand + ahead + [0.0, 0.0, 50.0], up=(0, 1, 0))
    spec = draft("walk", {"frame": 150, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": [130, 170]}, camera=camera)
    return with_stroke(spec, [[900.0, 500.0], [960.0, 540.0], [1020.0, 560.0]])


@pytest.mark.parametrize("case", ["looking_away", "at_hand", "straddle"])
def test_target_behind_the_camera_warns(tmp_path, case):
    """A target behind the camera, on it (depth 0 at t_c) or crossing its plane: the 'behind
    camera' warning on stderr and in the report, no crash, a finite BVH is still written, exit 3
    (residual over the limit, or IPOPT failed on the singular projection)."""
    run = run_edit(tmp_path, "walk", behind_spec(case))
    assert_sound(run)
    assert run.code == 3
    assert re.search(r"sketchimo: warning: edits\[0\]: the chosen target lies behind camera "
                     r"'cam'", run.stderr), run.stderr
    assert any("behind camera" in w for w in run.report["warnings"])


def test_target_at_the_camera_gives_a_clean_stderr(tmp_path):
    """With -q every stderr line is sketchimo's own (warnings and the final status), even when
    the solver meets a singular projection."""
    run = run_edit(tmp_path, "walk", behind_spec("at_hand"), "-q")
    assert run.code == 3
    lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
    assert all(ln.startswith("sketchimo: ") for ln in lines), lines


def test_solver_status_agrees_with_success(tmp_path):
    """The report's solver status names the failure when the solver failed."""
    run = run_edit(tmp_path, "walk", behind_spec("straddle"))
    solver = run.edits[0]["solver"]
    assert solver["success"] == (solver["status"] in ("Solve_Succeeded",
                                                      "Solved_To_Acceptable_Level")), solver


# --------------------------------------------------------------------------- 9 sequences


def test_edits_in_sequence_each_see_the_previous_result(tmp_path):
    """Two edits where the second's frame (160) lies in the first's range [130, 170]: the
    second is planned on the first's result (its 'before' residual is the one measured on the
    once-edited motion, not on the input), both strokes are met, and frames the second edit
    does not reach keep the first edit's values."""
    base = draft("walk", {"frame": 150, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": [130, 170]})
    first_plan = plan_of("walk", base)
    with_stroke(base, synthetic_stroke(motion("walk"), first_plan,
                                       [("LeftArm", (0, 1, 0), -20.0)]))
    once = run_spec(motion("walk"), parse_spec(yaml.safe_dump(base))).motion
    second = {"camera": "cam", "frame": 160, "select": ["LeftArm", "LeftHand"],
              "target": "body_line", "range": [150, 190], "stroke": [[0.0, 0.0], [1.0, 1.0]]}
    alone = {**base, "edits": [second]}
    second_plan = plan_of(once, alone)
    with_stroke(alone, synthetic_stroke(once, second_plan, [("LeftForeArm", (0, -1, 0), 30.0)]))
    on_once, on_input = plan_of(once, alone), plan_of("walk", alone)

    def miss(plan) -> float:
        return float(np.linalg.norm(plan.target.px - plan.stroke_targets, axis=1).max())

    assert abs(miss(on_once) - miss(on_input)) > 5.0  # the first edit moved the arm at 160
    spec = {**base, "edits": [base["edits"][0], alone["edits"][0]]}
    run = run_edit(tmp_path, "walk", spec)
    assert_sound(run)
    assert run.code == 0
    assert [e["edit"] for e in run.edits] == [0, 1]
    assert run.edits[1]["residual_px"]["before"]["max"] == pytest.approx(miss(on_once),
                                                                         abs=1e-6)
    edited = run.bvh.values
    assert np.allclose(edited[130:151], once.values[130:151], atol=1e-5)
    assert not np.allclose(edited[131:150], motion("walk").values[131:150], atol=1e-3)


# --------------------------------------------------------------------------- 10 bad input


def _ok_spec() -> dict:
    """A valid spec (the walk arm swing example's shape with a reachable stroke)."""
    spec = draft("walk", {"frame": 150, "select": ARM, "target": {"joint_path": "LeftHand"},
                          "range": [130, 170]})
    plan = plan_of("walk", spec)
    return with_stroke(spec, synthetic_stroke(motion("walk"), plan,
                                              [("LeftArm", (0, 1, 0), -20.0)]))


def _edited(**changes) -> dict:
    spec = _ok_spec()
    edit = spec["edits"][0]
    for key, value in changes.items():
        if value is None:
            edit.pop(key)
        else:
            edit[key] = value
    return spec


BAD_SPECS = {
    "joint_typo": (dict(select=["LeftShoulder", "LeftHnad"], target=None),
                   r"spec\.yaml:\d+: edits\[0\]\.select\[1\]: no joint 'LeftHnad' in the "
                   r"skeleton \(did you mean 'LeftHand'\?\)"),
    "frame_outside": (dict(frame=300, range=None),
                      r"spec\.yaml:\d+: edits\[0\]\.frame: frame 300 is outside the clip "
                      r"\(frames 0\.\.299\)"),
    "range_outside": (dict(frame=280, range=[260, 320]),
                      r"spec\.yaml:\d+: edits\[0\]\.range: \[260, 320\] reaches outside the "
                      r"clip"),
    "local_not_ancestor": (dict(space={"local": "RightShoulder"}),
                           r"spec\.yaml:\d+: edits\[0\]\.space\.local: 'RightShoulder' is not "
                           r"an ancestor of 'LeftHand'"),
    "camera_undefined": (dict(camera="sied"),
                         r"spec\.yaml:\d+: edits\[0\]\.camera: unknown camera 'sied'"),
}


def assert_rejected(run: Run, pattern: str, folder: Path, before: set[str],
                    clip: Path) -> None:
    """Exit 2, exactly one `sketchimo: error: ...` line matching `pattern`, no file created
    (not even a temporary one), the clip unchanged."""
    assert run.exception is None, repr(run.exception)
    assert run.code == 2, (run.code, run.stderr)
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sketchimo: error: "), run.stderr
    assert re.search(pattern, lines[0]), lines[0]
    assert {p.name for p in folder.iterdir()} == before
    assert clip.read_bytes() == (SAMPLES / "walk.bvh").read_bytes()


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_bad_spec_is_one_line_exit_2_no_output(tmp_path, case):
    """Spec mistakes found against the clip: exit 2, one `FILE:LINE: path: ...` line (a
    did-you-mean for a joint typo), and neither the BVH nor the report is written."""
    changes, pattern = BAD_SPECS[case]
    clip = tmp_path / "walk.bvh"
    shutil.copyfile(SAMPLES / "walk.bvh", clip)
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_edited(**changes), sort_keys=False))
    before = {p.name for p in tmp_path.iterdir()}
    run = run_edit(tmp_path, clip, None, spec_path=spec)
    assert_rejected(run, pattern, tmp_path, before, clip)


BAD_PATHS = {
    # case: (output, report, extra args, expected message)
    "report_is_clip": ("out.bvh", "walk.bvh", [], r"walk\.bvh: output would overwrite an input"),
    "output_is_clip": ("walk.bvh", "report.json", [],
                       r"walk\.bvh: output would overwrite an input \(use --overwrite"),
    "output_is_spec": ("spec.yaml", "report.json", [], r"spec\.yaml: output would overwrite"),
    "output_folder_missing": ("missing/out.bvh", "report.json", [],
                              r"missing/out\.bvh: output folder '.*missing' does not exist"),
    "report_folder_missing": ("out.bvh", "missing/report.json", [],
                              r"missing/report\.json: output folder '.*missing' does not exist"),
    "output_is_report": ("same.out", "same.out", [], r"same\.out: .*same file"),
}


@pytest.mark.parametrize("case", sorted(BAD_PATHS))
def test_bad_output_path_is_one_line_exit_2_no_output(tmp_path, case):
    """Output paths that would overwrite an input (the clip, the spec), point into a missing
    folder, or name one file twice: exit 2, one error line, nothing written, clip intact."""
    output, report, extra, pattern = BAD_PATHS[case]
    clip = tmp_path / "walk.bvh"
    shutil.copyfile(SAMPLES / "walk.bvh", clip)
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_ok_spec(), sort_keys=False))
    before = {p.name for p in tmp_path.iterdir()}
    run = run_edit(tmp_path, clip, None, *extra, spec_path=spec, out=tmp_path / output,
                   rep=tmp_path / report)
    assert_rejected(run, pattern, tmp_path, before, clip)
    assert spec.read_text() == yaml.safe_dump(_ok_spec(), sort_keys=False)


def test_output_that_is_a_directory_is_rejected(tmp_path):
    """`-o` naming an existing folder is bad input: exit 2, one line, nothing written."""
    clip = tmp_path / "walk.bvh"
    shutil.copyfile(SAMPLES / "walk.bvh", clip)
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_ok_spec(), sort_keys=False))
    (tmp_path / "folder").mkdir()
    before = {p.name for p in tmp_path.iterdir()}
    run = run_edit(tmp_path, clip, None, spec_path=spec, out=tmp_path / "folder")
    assert_rejected(run, r"folder", tmp_path, before, clip)


def test_max_residual_nan_is_bad_input(tmp_path):
    """A non-finite --max-residual-px is bad input (exit 2), never a silent pass."""
    run = run_edit(tmp_path, "walk", unreachable_spec(), "--max-residual-px", "nan")
    assert run.code == 2, (run.code, run.stderr)
    assert not run.out.exists() and not run.rep.exists()


def test_report_never_replaces_the_clip(tmp_path):
    """Even with --overwrite the JSON report may not be written over the input clip."""
    clip = tmp_path / "walk.bvh"
    shutil.copyfile(SAMPLES / "walk.bvh", clip)
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(_ok_spec(), sort_keys=False))
    run = run_edit(tmp_path, clip, None, "--overwrite", spec_path=spec, rep=clip)
    assert run.code == 2, (run.code, run.stderr)
    assert clip.read_bytes() == (SAMPLES / "walk.bvh").read_bytes()


# --------------------------------------------------------------------------- 11 determinism


def test_unreachable_edit_is_deterministic(tmp_path):
    """The unreachable case run twice gives a byte-identical BVH and report (timings
    dropped)."""
    spec = unreachable_spec()
    texts = []
    for _ in range(2):
        run = run_edit(tmp_path, "walk", spec)
        assert run.code == 3
        report = run.report
        report.pop("timings")
        texts.append((run.out.read_bytes(), json.dumps(report, sort_keys=True)))
    assert texts[0] == texts[1]
