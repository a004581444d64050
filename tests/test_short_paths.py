"""Short joint paths (fewer than 8 full-weight frames) from seeded hand-drawn strokes: a path
that barely moves (a planted foot) drawn out and back has its frames spread along the stroke,
so its tip gets a frame; and a short path's stroke coverage is reported, so a stroke the
frames meet point for point but never come near in between is warned of, not passed
silently."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import arc_parameters, match_cost, sample_at, spread_still
from sketchimo_cli.sketch.plan import place_candidate
from sketchimo_cli.spec.schema import parse_spec

from .conftest import SAMPLES
from .handdrawn import hand_drawn
from .synthetic import deformed_motion, framing_camera

# The walk's left foot is planted over frames 149-169: 7 frames in the middle of it.
PLANTED = {"frame": 159, "select": ["LeftUpLeg", "LeftFoot"],
           "target": {"joint_path": "LeftFoot"}, "range": [156, 162]}
KICK = (("LeftUpLeg", (0, 0, 1), 25.0),)


def _spec(edit: dict, turns, style: str, seed: int = 0, loop_px: float = 0.0,
          correspondence: str | None = None, clip: str = "walk.bvh", view: str = "front"):
    """A spec (the walk, from the front, by default) whose stroke is what the target path
    draws with `turns` applied by a bump over the range (a foot: out and back), exact or
    redrawn by hand (tests/handdrawn); `loop_px` bows the stroke that far out between the
    middle two frames (a detour no frame can take). Returns the spec text, the designed
    path (px) and the plan of the spec as first drafted."""
    motion = read_bvh(SAMPLES / clip)
    camera = framing_camera(motion, edit["frame"], view)
    draft = {"sketchimo": 1, "cameras": {view: camera},
             "edits": [{"camera": view, **edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    if correspondence:
        draft["edits"][0]["correspondence"] = correspondence
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), clip), solve=False).plans[0]
    pos, rot = forward_kinematics(motion.skeleton, deformed_motion(motion, plan, list(turns))
                                  .values)
    first, last = plan.frame_range
    moved = place_candidate(plan.target.kind, plan.target.joints, plan.space, pos, rot,
                            np.arange(first, last + 1))
    u = arc_parameters(moved.px)
    params = np.union1d(np.linspace(0.0, 1.0, 60), u)
    stroke = sample_at(moved.px, params)
    if loop_px:
        k = len(u) // 2 - 1
        a, b = moved.px[k], moved.px[k + 1]
        normal = np.array([-(b - a)[1], (b - a)[0]]) / np.linalg.norm(b - a)
        inside = (params > u[k]) & (params < u[k + 1])
        w = (params[inside] - u[k]) / (u[k + 1] - u[k])
        stroke[inside] += loop_px * np.sin(np.pi * w)[:, None] ** 2 * normal
    if style == "hand":
        stroke = hand_drawn(stroke, seed, jitter_px=1.5, hooks="none")
    draft["edits"][0]["stroke"] = np.round(stroke, 3).tolist()
    return yaml.safe_dump(draft, default_flow_style=None, width=100), moved.px, plan


def _edit(tmp_path, text, clip: str = "walk.bvh"):
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    return api.edit_clip(SAMPLES / clip, spec)


def test_a_still_path_is_spread_evenly_along_its_stroke():
    """A 2 px path's arc-length places are its jitter: the frames go evenly along the stroke
    (the one nearest a sharp turn on its tip); a path that moves keeps its own places."""
    still = np.array([[0.0, 0.0], [0.2, 0.1], [0.3, 0.0], [1.5, 0.1], [1.6, 0.0],
                      [1.8, 0.2], [2.0, 0.0]])
    out_and_back = np.array([[0.0, 0.0], [42.0, 0.0], [0.0, 3.0]])
    s = spread_still(still, out_and_back)
    tip = float(arc_parameters(out_and_back)[1])
    assert s is not None and s[0] == 0.0 and s[-1] == 1.0
    assert np.all(np.diff(s) > 0)
    assert np.min(np.abs(s - tip)) < 0.01, (s, tip)
    moving = np.column_stack([np.linspace(0.0, 30.0, 7), np.zeros(7)])
    assert spread_still(moving, out_and_back) is None
    # Such a path has no direction of its own: its stroke is taken in the order drawn (its
    # 2 px of jitter chose the direction before, either way about as often).
    away = np.array([[0.0, 0.0], [40.0, 10.0]])
    for end in (still, still[::-1], still[:, ::-1]):
        assert match_cost(end, away)[1] is False
        assert match_cost(end, away[::-1])[1] is False


@pytest.mark.parametrize("style,seed,correspondence", [
    ("hand", 3, None), ("hand", 4, None), ("exact", 0, None), ("hand", 3, "arc_length")],
    ids=["hand", "hand_seed4", "exact", "hand_arc_length"])
def test_a_planted_foot_drawn_out_and_back_reaches_the_tip(style, seed, correspondence,
                                                           tmp_path):
    """The planted foot kicked out and back over 7 frames: its input path is under a pixel
    long, so its frames' arc-length places are noise and the stroke's tip fell between two
    of them (main at 76f072a: exit 0 at 1.6-1.8 px per frame, Hausdorff 3.25-4.36 px, and a
    timing warning of 10% at the eased ends). Spread along the stroke, a frame takes the
    tip: 1.12-1.31 px, no timing warning."""
    text, design, plan = _spec(PLANTED, KICK, style, seed, correspondence=correspondence)
    assert np.sum(np.linalg.norm(np.diff(plan.target.px, axis=0), axis=1)) < 2.0
    outcome = _edit(tmp_path, text)
    e = outcome.report["edits"][0]
    assert e["status"] == "ok", (e["gate"], outcome.report["warnings"])
    assert e["shape_px"]["hausdorff"] < 3.0, e["shape_px"]
    assert e["shape_px"]["coverage"] < 3.0
    edited = np.asarray(e["edited_px"])
    drawn = np.asarray(e["stroke"]["conditioned_px"])
    tip = drawn[np.argmax(np.linalg.norm(drawn - drawn[0], axis=1))]
    assert np.linalg.norm(edited - tip, axis=1).min() < 3.0, (edited, tip)
    # No timing to keep: no timing figure, no timing warning.
    assert "timing" not in e["shape_px"]
    assert not [w for w in outcome.report["warnings"] if "timing" in w]


def test_a_short_path_whose_stroke_detours_between_frames_is_warned(tmp_path):
    """The jump's hand over 7 frames of its fast swing (40-50 px apart), the stroke bowed
    10 px out between the middle two frames: every frame meets its stroke point (0.02 px),
    but no frame comes near the bow (main at 76f072a: exit 0, no warning, gated on the
    per-frame residual alone). The report carries the stroke's coverage (9.1 px) and the
    run warns of it; still gated per frame (on so few frames the timing rule can keep a
    frame off a turn the shape asks for)."""
    edit = {"frame": 74, "select": ["LeftShoulder", "LeftHand"],
            "target": {"joint_path": "LeftHand"}, "range": [71, 77]}
    text, _, _ = _spec(edit, (("LeftArm", (0, 0, 1), 10.0),), "exact", loop_px=10.0,
                       clip="jump.bvh", view="side")
    outcome = _edit(tmp_path, text, "jump.bvh")
    e = outcome.report["edits"][0]
    first, last = e["shape_px"]["frames"]
    assert last - first + 1 < 8
    assert e["gate"]["figure"] == "per_frame.residual_px", e["gate"]
    assert e["gate"]["value"] < 1.0
    assert e["shape_px"]["coverage"] > 7.0
    passes = [w for w in outcome.report["warnings"] if "the stroke passes" in w]
    assert len(passes) == 1, outcome.report["warnings"]
    assert f"the stroke passes {e['shape_px']['coverage']:.1f} px from the edited path" \
        in passes[0]
