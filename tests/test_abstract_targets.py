"""Abstract targets (paper Sec. 7.1) from reachable seeded strokes: a relational line of three
or more joints is read by the stroke's shape (each inner joint on the stroke's corner for it)
and gated on it; an average path with a member the edit cannot move (the selection's top
joint) reaches the stroke through the members that can. Global, local and dynamic spaces,
exact and hand-drawn strokes, drawn both ways."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import (
    arc_parameters,
    curve_distances,
    sample_at,
    shape_distances,
)
from sketchimo_cli.sketch.plan import place_candidate
from sketchimo_cli.spec.schema import parse_spec
from sketchimo_cli.targets.relational_line import shape_goals, shape_parameters

from .conftest import SAMPLES
from .handdrawn import hand_drawn
from .synthetic import deformed_motion, framing_camera

HANDS_HEAD = {"relational": ["LeftHand", "Head", "RightHand"]}
ARMS = (("LeftArm", (0, 0, 1), 10.0), ("RightArm", (0, 0, 1), 10.0))


def _spec(clip: str, edit: dict, view: str, turns, style: str = "exact", seed: int = 0,
          reverse: bool = False, bump_px: float = 0.0):
    """A spec whose stroke is what the clip's target draws with `turns` applied by a bump over
    the range (through the line's joints), exact or redrawn by hand (tests/handdrawn), and
    the designed target's points (px). `bump_px` bows the stroke between the first two
    vertices out of the line (a shape no relational line can take)."""
    motion = read_bvh(SAMPLES / clip)
    camera = framing_camera(motion, edit["frame"], view)
    draft = {"sketchimo": 1, "cameras": {view: camera},
             "edits": [{"camera": view, **edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), clip), solve=False).plans[0]
    deformed = deformed_motion(motion, plan, list(turns))
    pos, rot = forward_kinematics(motion.skeleton, deformed.values)
    first, last = plan.frame_range
    moved = place_candidate(plan.target.kind, plan.target.joints, plan.space, pos, rot,
                            np.arange(first, last + 1))
    params = np.union1d(np.linspace(0.0, 1.0, 40), arc_parameters(moved.px))
    stroke = sample_at(moved.px, params)
    if bump_px:
        u = arc_parameters(moved.px)
        a, b = moved.px[0], moved.px[1]
        normal = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        inside = (params > u[0]) & (params < u[1])
        w = (params[inside] - u[0]) / (u[1] - u[0])
        stroke[inside] += bump_px * np.sin(np.pi * w)[:, None] ** 2 * normal
    if style == "hand":
        stroke = hand_drawn(stroke, seed, hooks="both")
    elif reverse:
        stroke = stroke[::-1]
    if style == "hand" and reverse:
        stroke = stroke[::-1]
    draft["edits"][0]["stroke"] = np.round(stroke, 3).tolist()
    return yaml.safe_dump(draft, default_flow_style=None, width=100), moved.px


def _edit(tmp_path, clip, text):
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    return api.edit_clip(SAMPLES / clip, spec)


# ------------------------------------------------------------------- relational lines


def test_shape_parameters_put_an_inner_joint_on_the_stroke_corner():
    """Arms turned, head kept: the stroke's corner is where the head is, not at the head's
    arc-length fraction of the line (which the longer arm's side moves)."""
    line = np.array([[0.0, 0.0], [100.0, -40.0], [200.0, 0.0]])
    stroke = np.array([[-30.0, 10.0], [100.0, -40.0], [200.0, 20.0]])
    s = shape_parameters(line, stroke)
    corner = sample_at(stroke, s)[1]
    assert np.linalg.norm(corner - [100.0, -40.0]) < 0.5, corner
    plain = sample_at(stroke, arc_parameters(line))[1]
    assert np.linalg.norm(plain - [100.0, -40.0]) > 10.0   # the paper's fraction misses it
    # A straight stroke has no corner: the joint keeps its fraction.
    straight = np.array([[0.0, 0.0], [300.0, 0.0]])
    np.testing.assert_allclose(shape_parameters(line, straight), arc_parameters(line))


def test_a_rounded_corner_puts_the_joint_inside_the_stroke_tip():
    """A hand rounds the corner it draws (here a 90-degree corner cut by a 12 px arc): the
    line's straight sides meet 4.97 px beyond the stroke's tip, so a joint on the tip leaves
    the stroke's sides 3.3 px from the line (main at 76f072a). The goal lies between the tip
    and where the sides meet, where the line fits the stroke best (2.05 px)."""
    line = np.array([[0.0, 0.0], [100.0, -100.0], [200.0, 0.0]])
    centre = np.array([100.0, -100.0 + 12.0 * np.sqrt(2.0)])
    turn = np.radians(np.linspace(225.0, 315.0, 30))
    arc = centre + 12.0 * np.column_stack([np.cos(turn), np.sin(turn)])
    stroke = np.vstack([np.linspace([0.0, 0.0], arc[0], 50), arc,
                        np.linspace(arc[-1], [200.0, 0.0], 50)])
    params, goals = shape_goals(line, stroke)
    tip = sample_at(stroke, params)[1]
    assert np.linalg.norm(tip - arc[15]) < 0.5, tip
    assert -100.0 < goals[1][1] < tip[1] - 1.0, (goals, tip)
    assert shape_distances([goals], stroke)["hausdorff"] < 2.2
    assert shape_distances([sample_at(stroke, params)], stroke)["hausdorff"] > 3.2


@pytest.mark.parametrize("space", [None, {"local": "Spine"}, {"dynamic": 0.5}],
                         ids=["global", "local", "dynamic"])
@pytest.mark.parametrize("style,seed,reverse", [("exact", 0, False), ("exact", 0, True),
                                                ("hand", 11, False), ("hand", 12, True)],
                         ids=["exact", "exact_rev", "hand", "hand_rev"])
def test_relational_line_of_three_joints_takes_the_stroke_shape(space, style, seed, reverse,
                                                                 tmp_path):
    """Only the arms turn in the design, so the head stays: the edit leaves it there (within
    1.5 px of the design) and the line lies on the stroke (Hausdorff, the gated figure, under
    3 px). Main sent the head to its arc-length fraction: 19 px off, Hausdorff 8.6 px."""
    edit = {"frame": 100, "select": HANDS_HEAD, "range": [90, 110]}
    if space:
        edit["space"] = space
    text, design = _spec("jump.bvh", edit, "front", ARMS, style, seed, reverse)
    outcome = _edit(tmp_path, "jump.bvh", text)
    e = outcome.report["edits"][0]
    assert e["gate"]["figure"] == "shape_px.hausdorff", e["gate"]
    assert e["status"] == "ok", (e["gate"], outcome.report["warnings"])
    edited = np.asarray(e["edited_px"])
    limit = 1.5 if style == "exact" else 3.0
    assert np.linalg.norm(edited[1] - design[1]) < limit, (edited, design)
    assert e["shape_px"]["hausdorff"] < (1.5 if style == "exact" else 3.0)
    stroke = np.asarray(e["stroke"]["conditioned_px"])
    assert curve_distances(edited, stroke).max() < limit
    # A line has no timing: the head's place along it changes as drawn (main warned of it).
    assert "timing" not in e["shape_px"]
    assert not [w for w in outcome.report["warnings"] if "timing" in w]


@pytest.mark.parametrize("clip,edit,view,turns,seed", [
    ("walk.bvh", {"frame": 150, "select": {"relational": ["LeftHand", "Head", "RightFoot"]},
                  "range": [140, 160]}, "side",
     (("LeftArm", (0, 0, 1), 10.0), ("RightUpLeg", (0, 0, 1), -6.0)), 30),
    ("wave.bvh", {"frame": 120, "select": {"relational": ["LeftHand", "LeftShoulder",
                                                        "RightShoulder", "RightHand"]},
                  "range": [100, 140]}, "front",
     (("LeftArm", (0, 0, 1), 10.0), ("RightArm", (0, 0, 1), -10.0)), 33),
    ("walk.bvh", {"frame": 150, "select": {"relational": ["LeftHand", "LeftArm", "RightArm",
                                                        "RightHand"]},
                  "range": [140, 160]}, "front",
     (("LeftArm", (0, 0, 1), 12.0), ("RightArm", (0, 0, 1), -12.0)), 1),
    ("walk.bvh", {"frame": 150, "select": {"relational": ["LeftHand", "LeftArm", "RightArm",
                                                        "RightHand"]},
                  "range": [140, 160]}, "front",
     (("LeftArm", (0, 0, 1), 12.0), ("RightArm", (0, 0, 1), -12.0)), 2),
    ("jump.bvh", {"frame": 100, "select": {"relational": ["LeftHand", "LeftArm", "RightArm",
                                                        "RightHand"]},
                  "range": [90, 110]}, "front",
     (("LeftArm", (0, 0, 1), 12.0), ("RightArm", (0, 0, 1), -12.0)), 1),
], ids=["walk_hand_head_foot", "wave_hands_shoulders", "walk_arms_shoulders_1",
        "walk_arms_shoulders_2", "jump_arms_shoulders"])
def test_relational_lines_with_sharp_and_several_corners(clip, edit, view, turns, seed,
                                                         tmp_path):
    """A hand up to the head and down to the foot turns 180 degrees at the head: long chords
    read that turn all along its sides, so the head goes to the corner's tip (main: 37 px
    Hausdorff on this stroke, the head 40 px down the arm). Four joints, two corners. Both
    arms turned about the still shoulders on the walk: the right shoulder's corner is sharper
    and within the left one's reach, and the left shoulder took it (main at 76f072a: 18.1 and
    18.2 px Hausdorff, the shoulders 19 px off; jump: 3.14 px); each joint takes the corner
    nearest its place now."""
    text, design = _spec(clip, edit, view, turns, "hand", seed)
    outcome = _edit(tmp_path, clip, text)
    e = outcome.report["edits"][0]
    assert e["status"] == "ok", (e["gate"], outcome.report["warnings"])
    assert e["shape_px"]["hausdorff"] < 3.0
    assert e["shape_px"]["mean"] < 1.0
    edited = np.asarray(e["edited_px"])
    assert np.linalg.norm(edited - design, axis=1).max() < 3.0, (edited, design)


def test_relational_line_of_three_joints_is_gated_on_its_shape(tmp_path):
    """A stroke bowed 25 px out between the left hand and the head: no straight line between
    the joints follows it, so the edit fails on the Hausdorff distance, the gated figure
    (main gated the line on its largest per-vertex residual)."""
    edit = {"frame": 100, "select": HANDS_HEAD, "range": [90, 110]}
    text, _ = _spec("jump.bvh", edit, "front", ARMS, bump_px=25.0)
    outcome = _edit(tmp_path, "jump.bvh", text)
    e = outcome.report["edits"][0]
    assert {k: e["gate"][k] for k in ("figure", "value", "limit")} == {
        "figure": "shape_px.hausdorff", "value": e["shape_px"]["hausdorff"], "limit": 3.0}
    assert e["shape_px"]["hausdorff"] > 15.0
    assert e["status"] == "residual_over_limit"
    assert any("stroke not reached: Hausdorff distance" in w
               for w in outcome.report["warnings"]), outcome.report["warnings"]


def test_two_joint_relational_line_keeps_its_per_vertex_gate(tmp_path):
    edit = {"frame": 100, "select": {"relational": ["LeftHand", "RightHand"]},
            "range": [90, 110]}
    text, design = _spec("jump.bvh", edit, "front", ARMS, "hand", 5)
    outcome = _edit(tmp_path, "jump.bvh", text)
    e = outcome.report["edits"][0]
    assert e["gate"]["figure"] == "residual_px.after.max"
    assert e["status"] == "ok", e["gate"]


# ------------------------------------------------------------------- average paths

TOP_AND_HAND = {"frame": 100, "select": {"average": ["Spine2", "LeftHand"]}, "range": [80, 120]}


@pytest.mark.parametrize("space", [None, {"local": "Hips"}, {"dynamic": 0.5}],
                         ids=["global", "local", "dynamic"])
@pytest.mark.parametrize("style,seed,reverse", [("exact", 0, False), ("hand", 21, True)],
                         ids=["exact", "hand_rev"])
def test_average_with_a_held_member_reaches_the_stroke(space, style, seed, reverse, tmp_path):
    """The average of Spine2 (the selection's top joint: it keeps its world position) and the
    left hand, the left arm turned in the design: the hand carries the top's share (it moves
    2x the average's offset), so the average meets the stroke. Main moved the hand by the
    average's offset alone: half way, residual 0.5 x the offset."""
    edit = dict(TOP_AND_HAND)
    if space:
        edit["space"] = space
    text, _ = _spec("jump.bvh", edit, "front", (("LeftArm", (0, 0, 1), 15.0),), style, seed,
                    reverse)
    outcome = _edit(tmp_path, "jump.bvh", text)
    e = outcome.report["edits"][0]
    assert e["status"] == "ok", (e["gate"], outcome.report["warnings"])
    assert e["shape_px"]["hausdorff"] < (1.0 if style == "exact" else 2.0), e["shape_px"]
    note = [w for w in outcome.report["warnings"] if "cannot move" in w]
    assert len(note) == 1 and "Spine2" in note[0] and "2x" in note[0], note
    # The top joint did not move; the hand moved where the design put it.
    sk = outcome.run.motion.skeleton
    before = forward_kinematics(sk, read_bvh(SAMPLES / "jump.bvh").values[100:101])[0][0]
    after = forward_kinematics(sk, outcome.run.motion.values[100:101])[0][0]
    top = sk.index["Spine2"]
    assert np.linalg.norm(after[top] - before[top]) < 1e-6 * sk.height()


def test_held_members_are_named_at_plan_time(tmp_path):
    """--dry-run says which member cannot move, in one line; an average none of whose
    members can move says it cannot follow the stroke."""
    text, _ = _spec("jump.bvh", TOP_AND_HAND, "front", (("LeftArm", (0, 0, 1), 15.0),))
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    _, warnings = api.dry_run(SAMPLES / "jump.bvh", spec)
    assert warnings == ["edits[0]: the average path's member Spine2 cannot move (Spine2 is "
                        "the selection's top joint, which keeps its world position): the "
                        "other member moves 2x the stroke's offset to carry the average"]
    doc = yaml.safe_load(text)
    # Spine2 has three branches (neck, both shoulders), so with only the neck selected it
    # does not turn, and the neck hangs rigidly from it.
    doc["edits"][0]["select"] = {"average": ["Spine2", "Neck"]}
    spec.write_text(yaml.safe_dump(doc))
    _, warnings = api.dry_run(SAMPLES / "jump.bvh", spec)
    assert len(warnings) == 1 and warnings[0].startswith(
        "edits[0]: no member of the average path can move (Spine2 is the selection's top "
        "joint, which keeps its world position, and nothing between it and Neck turns)"), warnings


def test_average_without_held_members_is_unchanged(tmp_path):
    """Both hands can move: no note, each hand moves by the average's offset (Eq. 21)."""
    edit = {"frame": 100, "select": {"average": ["LeftHand", "RightHand"]}, "range": [85, 115]}
    text, _ = _spec("jump.bvh", edit, "front",
                    (("LeftArm", (0, 0, 1), 15.0), ("RightArm", (0, 0, 1), -15.0)))
    outcome = _edit(tmp_path, "jump.bvh", text)
    e = outcome.report["edits"][0]
    assert e["status"] == "ok" and e["shape_px"]["hausdorff"] < 1.0, e["shape_px"]
    assert not [w for w in outcome.report["warnings"] if "cannot move" in w]
