"""Long looping paths redrawn by hand (issue 10): a 300-400 frame hand path that passes its
own ends again, hooks where the pen lands and lifts. Each frame must land where the stroke
drew it (not 2-7% further along a path that overlaps itself), and a hook that is only a
flick is dropped even where the path turns sharply near its end."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.conditioning import end_turn, hooks_follow
from sketchimo_cli.sketch.matching import (
    TIMING_FLOOR_PX,
    arc_parameters,
    register_ends,
    timing_shift,
)
from sketchimo_cli.sketch.plan import place_candidate
from sketchimo_cli.spec.schema import parse_spec

from .handdrawn import CASES, Case, hand_drawn, variant_spec
from .synthetic import deformed_motion, framing_camera, synthetic_stroke

LOOPS = {
    "lafan1_right_hand_400": Case("lafan1_push1_subject2.bvh",
                                  {"frame": 1300, "select": ["RightShoulder", "RightHand"],
                                   "target": {"joint_path": "RightHand"},
                                   "range": [1100, 1500]}, "side",
                                  (("RightArm", (0, 0, 1), 8.0),)),
    "lafan1_right_hand_400_local": Case("lafan1_push1_subject2.bvh",
                                        {"frame": 1300, "select": ["RightShoulder", "RightHand"],
                                         "space": {"local": "Spine"},
                                         "target": {"joint_path": "RightHand"},
                                         "range": [1100, 1500]}, "side",
                                        (("RightArm", (0, 0, 1), 8.0),)),
    "cmu_left_hand_300_local": Case("cmu_01_01.bvh",
                                    {"frame": 700, "select": ["LeftShoulder", "LeftHand"],
                                     "space": {"local": "LowerBack"},
                                     "target": {"joint_path": "LeftHand"},
                                     "range": [550, 850]}, "side",
                                    (("LeftArm", (0, 0, 1), -10.0),)),
}
SEEDS = [(401, False), (402, True), (405, False), (406, True)]


def _looping_spec(case: Case, seed: int, reverse: bool, tmp_path):
    """The case's spec with a hand-drawn stroke (both hooks), and per frame the point the
    reachable stroke draws it at (the deformed motion's target, in the same space)."""
    motion = read_bvh(case.path)
    camera = framing_camera(motion, case.edit["frame"], case.view)
    draft = {"sketchimo": 1, "cameras": {case.view: camera},
             "edits": [{"camera": case.view, **case.edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), "loop"), solve=False).plans[0]
    turns = [tuple(t) for t in case.turns]
    clean = synthetic_stroke(motion, plan, turns, decimals=3)
    deformed = deformed_motion(motion, plan, turns)
    pos, rot = forward_kinematics(motion.skeleton, deformed.values)
    first, last = plan.frame_range
    drawn = place_candidate(plan.target.kind, plan.target.joints, plan.space, pos, rot,
                            np.arange(first, last + 1)).px
    draft["edits"][0]["stroke"] = hand_drawn(clean, seed, hooks="both", reverse=reverse).tolist()
    spec = tmp_path / "loop.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    return spec, drawn


@pytest.mark.slow
@pytest.mark.parametrize("seed,reverse", SEEDS)
@pytest.mark.parametrize("name", sorted(LOOPS))
def test_frames_of_a_looping_path_land_where_they_were_drawn(name, seed, reverse, tmp_path):
    """Before: the hooks were kept (the path turns sharply near its ends) or the path's
    pass near the stroke's start read as a stroke that stops short; frames landed on
    average 10-70 px (at most 40-180 px) from where they were drawn, some exit 0. Now both
    hooks go and frames land on average within 12 px (4.7-10.1 px here). What is left
    (at most 11-35 px at fast stretches) is the length the hand's sparse points cut off
    the path's turns (the stroke is 1-3% shorter than the path)."""
    case = LOOPS[name]
    if not case.path.is_file():
        pytest.skip(f"real clip not available: {case.path} is absent")
    spec, drawn = _looping_spec(case, seed, reverse, tmp_path)
    outcome = api.edit_clip(case.path, spec)
    e = outcome.report["edits"][0]
    assert e["status"] == "ok", e["shape_px"]
    assert e["shape_px"]["hausdorff"] <= 3.0 and e["shape_px"]["timing"]["full"] <= 0.02
    hooks = e["stroke"]["hook_removed_px"]
    assert hooks["start"] > 0 and hooks["end"] > 0, hooks
    first = e["range"][0]
    lo, hi = (f - first for f in e["shape_px"]["frames"])
    off = np.linalg.norm(np.asarray(e["edited_px"]) - drawn, axis=1)[lo:hi + 1]
    assert off.mean() <= 12.0 and off.max() <= 40.0, (off.mean(), off.max())


def _polyline(corners: list, step: float = 2.0) -> np.ndarray:
    """Points about `step` apart along straight pieces between corners (pixels)."""
    out = [np.asarray(corners[0], dtype=float)[None]]
    for a, b in zip(corners[:-1], corners[1:]):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        k = max(int(np.linalg.norm(b - a) / step), 1)
        out.append(a + np.outer(np.linspace(0, 1, k + 1)[1:], b - a))
    return np.vstack(out)


def test_a_path_passing_the_strokes_start_again_is_not_a_stroke_that_stops_short():
    """The stroke starts 100 px before the path (a leftover of its hook); the path loops
    back through that start 260 px further on. That pass is not where the stroke meets the
    path's start (before: read as a stroke that stops short, every frame's place shifted)."""
    loop = [(0, 0), (30, 0), (30, 40), (-100, 40), (-100, 0), (-100, -40), (2600, -40)]
    path = _polyline(loop)
    stroke = np.vstack([_polyline([(-100, 0), (0, 0)])[:-1], path])
    u_b, u_e, s_b, s_e = register_ends(path, stroke)
    assert u_b == 0.0 and u_e == 1.0 and s_e == 1.0
    # A stroke that truly stops short of the path's start (the start is off the stroke).
    straight = _polyline([(0, 0), (3000, 0)])
    u_b, _, s_b, _ = register_ends(straight, straight[40:] + [0.0, 1.0])
    assert u_b > 0.0 and s_b == 0.0
    # ... and one that runs past it.
    longer = np.vstack([_polyline([(-100, 1), (0, 1)])[:-1], straight + [0.0, 1.0]])
    u_b, _, s_b, _ = register_ends(straight, longer)
    assert u_b == 0.0 and s_b > 0.0


def test_ends_that_already_meet_are_no_gap():
    """A path that loops back near its end, and a stroke that follows it and ends 0.8 px
    beside the path's end, where the path passed earlier (a LaFAN1 hips path drawn from
    above with its hook dropped): the ends meet, within a hand's jitter, so nothing is read
    as short (before: the stroke 'stops 8% of the path's length short', the loop's frames
    sent to the stroke's end, 4.8 px off what was drawn). A path's end 2.5 px off the
    stroke still reads so."""
    path = _polyline([(0, 0), (300, 0), (308, 0), (308, 6), (300, 6), (300, 0.8)])
    stroke = _polyline([(0, 0), (300, 0), (308, 0), (308, 6), (300.8, 6), (300.8, 0)])
    assert register_ends(path, stroke) == (0.0, 1.0, 0.0, 1.0)
    path = _polyline([(0, 0), (300, 0), (308, 0), (308, 6), (300, 6), (300, 2.5)])
    stroke = _polyline([(0, 0), (300, 0), (308, 0), (308, 6), (303, 6), (303, 0)])
    assert register_ends(path, stroke)[1] < 0.95


def test_a_hook_is_kept_only_where_it_follows_the_target():
    """A pen that flicks off the stroke's start is a hook even where the target turns sharply
    near its start; a stroke tracing the target's own reversal keeps it. Of a straight
    flick's points, its far end is the corner."""
    t = np.linspace(0.0, 1.0, 200)
    target = np.column_stack([100 + 800 * t, 400 + 50 * np.sin(3 * t)])
    flick = target[0] + np.outer(np.linspace(20.0, 0.0, 5)[:-1], [0.9, 0.44])
    hooked = np.vstack([flick, target])
    cut, turn = end_turn(hooked)
    assert turn > 120 and cut == pytest.approx(np.linalg.norm(flick[0] - target[0]), abs=0.5)
    assert not hooks_follow(hooked, target)[0]
    # The target itself reverses near its start, and the stroke traces it.
    out = target[0] + np.outer(np.linspace(20.0, 0.0, 5)[:-1], [0.9, 0.44])
    reversing = np.vstack([out, target])
    assert hooks_follow(reversing, reversing)[0]


@pytest.mark.parametrize("change,words", [(0.06, "past the path's end"),
                                          (-0.06, "short of its end"), (0.0, None)])
def test_where_the_stroke_meets_the_path_is_said(change, words, tmp_path):
    """A stroke read as running past or stopping short of the path's end says so in a
    warning (its frames are placed along part of the stroke or of the path: never
    silently); a stroke that meets both ends says nothing."""
    text, _ = variant_spec("walk_arm_path", seed=4, hooks="none", length_change=change)
    spec = tmp_path / "meet.yaml"
    spec.write_text(text)
    outcome = api.edit_clip(CASES["walk_arm_path"].path, spec)
    said = [w for w in outcome.report["warnings"] if "the stroke" in w]
    assert outcome.report["edits"][0]["status"] == "ok"
    if words is None:
        assert not said, said
    else:
        assert len(said) == 1 and words in said[0], said


def test_the_timing_figure_of_a_short_path_is_measured_against_a_pixel_floor():
    """A near-static 1.6 px path whose middle frame moves 0.3 px along it: over 8% of
    its length but a fifth of a pixel, under the hand's jitter; measured against
    TIMING_FLOOR_PX it reads well under the 2% the timing keeps. The same path 200 times
    larger reads its plain fraction."""
    short = np.column_stack([np.linspace(0.0, 1.6, 11), np.zeros(11)])
    moved = short.copy()
    moved[5, 0] += 0.3
    full = np.ones(11, dtype=bool)
    plain = float(np.abs(arc_parameters(moved) - arc_parameters(short)).max())
    assert plain > 0.08
    inside, _ = timing_shift(short, moved, full)
    assert inside < 0.02 and inside == pytest.approx(plain * 1.88 / TIMING_FLOOR_PX, rel=0.01)
    inside, _ = timing_shift(short * 200.0, moved * 200.0, full)
    assert inside == pytest.approx(plain)
