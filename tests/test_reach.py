"""Exact, reachable strokes over fast turns and in a dynamic space are reached (issue 10,
point 8: an edit is called unreached only where no refinement meets the stroke).

Each real-clip case is made by tests.synthetic: joints turned by a sin^2 bump over the
range, the edited target projected in the spec's own space, the polyline kept exact."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.contacts import default_effectors, estimate_up
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import (
    correspondence_parameters,
    sample_at,
    shape_distances,
)
from sketchimo_cli.spec.schema import parse_spec

from .conftest import SHARED_MOCAP
from .synthetic import framing_camera, synthetic_stroke


def _camera(motion, frame: int, view: str) -> dict:
    """framing_camera's side or front view, or "oblique": 45 degrees round from the side
    and 35 degrees up, 3 heights from the pose centroid."""
    if view != "oblique":
        return framing_camera(motion, frame, view)
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    up = estimate_up(pos, default_effectors(motion.skeleton))
    axis = int(np.argmax(np.abs(up)))
    a, b = [k for k in range(3) if k != axis]
    direction = np.zeros(3)
    direction[a] = direction[b] = np.cos(np.radians(35)) / np.sqrt(2)
    direction[axis] = np.sin(np.radians(35)) * np.sign(up[axis])
    centroid = pos[frame].mean(axis=0)
    eye = centroid + 3.0 * motion.skeleton.height() * direction
    up_vec = [0.0, 0.0, 0.0]
    up_vec[axis] = float(np.sign(up[axis]) or 1.0)
    return {"position": [round(float(v), 3) for v in eye],
            "look_at": [round(float(v), 3) for v in centroid], "up": up_vec, "fov_y": 40.0,
            "resolution": [1920, 1080]}


def _exact_spec(clip: str, edit: dict, view: str, turns) -> tuple[str, object]:
    """The YAML of a one-edit spec whose stroke is the exact target of the motion with
    `turns` applied (reachable by construction), and the clip."""
    path = SHARED_MOCAP / clip
    if not path.is_file():
        pytest.skip(f"real clip not available: {path} is absent")
    motion = read_bvh(path)
    draft = {"sketchimo": 1, "cameras": {"cam": _camera(motion, edit["frame"], view)},
             "edits": [{"camera": "cam", **edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), clip), solve=False).plans[0]
    draft["edits"][0]["stroke"] = synthetic_stroke(motion, plan, list(turns), decimals=3).tolist()
    return yaml.safe_dump(draft, default_flow_style=None, width=100), motion


def _edit(tmp_path, clip: str, edit: dict, view: str, turns):
    text, _ = _exact_spec(clip, edit, view, turns)
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    return api.edit_clip(SHARED_MOCAP / clip, spec).report["edits"][0]


def test_an_exact_stroke_gets_a_frame_on_its_sharp_turn():
    """An exact polyline keeps its arc-length points, but the frame nearest a sharp turn of
    the stroke goes onto its tip (as on a hand-drawn stroke): else a turn drawn between two
    frames' places is cut by both."""
    t = np.linspace(0.0, 1.0, 10)
    # a hairpin out along x and back, its tip (100, 10) between two vertices of the path
    target = np.stack([100 * (1 - np.abs(2 * t - 1)), 20 * t], axis=1)
    s = np.linspace(0.0, 1.0, 201)
    stroke = np.stack([100 * (1 - np.abs(2 * s - 1)), 20 * s], axis=1)
    tip = np.array([100.0, 10.0])
    params = correspondence_parameters(target, stroke, False, "timing", slack=0.0)
    assert np.min(np.linalg.norm(sample_at(stroke, params) - tip, axis=1)) < 0.1
    assert np.all(np.diff(params) >= 0)
    # arc_length stays the paper's plain parameters
    plain = correspondence_parameters(target, stroke, False, "arc_length", slack=0.0)
    assert np.min(np.linalg.norm(sample_at(stroke, plain) - tip, axis=1)) > 1.0


def test_the_shape_figure_reads_a_fast_turn_on_the_curve_through_the_frames():
    """A fast path's frames on a round turn: their chords cut it, the curve through them
    follows it. Every frame counts on either reading; between frames the nearer one is
    read, both ways of the Hausdorff distance."""
    angle = np.linspace(0.0, np.pi, 400)
    turn = np.stack([100 * np.cos(angle), 100 * np.sin(angle)], axis=1)
    frames = turn[::57]                            # 8 frames, 25 degrees apart
    from sketchimo_cli.sketch.curves import spline_through

    chords_only = shape_distances([frames], turn[:frames.shape[0] * 57 - 56])
    both = shape_distances([frames, spline_through(frames, 8)], turn[:frames.shape[0] * 57 - 56])
    assert chords_only["hausdorff"] > 2.0
    assert both["hausdorff"] < 0.5
    # a frame off the turn is a miss whichever reading is taken
    off = frames.copy()
    off[3] *= 1.06
    missed = shape_distances([off, spline_through(off, 8)], turn[:frames.shape[0] * 57 - 56])
    assert missed["hausdorff"] > 5.0


@pytest.mark.slow
def test_exact_stroke_on_a_long_local_hand_path_with_a_hairpin(tmp_path):
    """LaFAN1 push, 400-frame right-hand path in the spine's space with a hairpin near
    frame 1192, redrawn vertex by vertex 15 px off the path (a sin^2 bulge across its
    chord): the exact polyline's tip falls between two frames' arc-length places; a frame
    goes onto it and the stroke is reached (it read 3.6 px with the tip cut)."""
    clip = "lafan1_push1_subject2.bvh"
    text, _ = _exact_spec(clip, {"frame": 1300, "select": ["RightShoulder", "RightHand"],
                                 "space": {"local": "Spine"},
                                 "target": {"joint_path": "RightHand"},
                                 "range": [1100, 1500]}, "side", [])
    draft = yaml.safe_load(text)
    motion = read_bvh(SHARED_MOCAP / clip)
    plan = run_spec(motion, parse_spec(text, clip), solve=False).plans[0]
    px = plan.target.px
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(px, axis=0), axis=1))])
    chord = px[-1] - px[0]
    normal = np.array([-chord[1], chord[0]]) / np.linalg.norm(chord)
    stroke = px + 15.0 * np.sin(np.pi * u / u[-1])[:, None] ** 2 * normal
    draft["edits"][0]["stroke"] = np.round(stroke, 2).tolist()
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    e = api.edit_clip(SHARED_MOCAP / clip, spec).report["edits"][0]
    assert e["status"] == "ok", e["gate"]
    assert e["shape_px"]["hausdorff"] <= 3.0 and e["shape_px"]["mean"] <= 1.0
    assert e["shape_px"]["timing"]["full"] <= 0.02


@pytest.mark.slow
def test_exact_stroke_on_a_kick_seen_obliquely(tmp_path):
    """Bandai kick, right foot path under an oblique camera: the exact stroke's kick turn
    lies between two frames the foot passes 25-35 px apart; it is reached."""
    e = _edit(tmp_path, "bandai_dataset-1_kick_normal_001.bvh",
              {"frame": 180, "select": ["UpperLeg_R", "Foot_R"],
               "target": {"joint_path": "Foot_R"}, "range": [160, 200]}, "oblique",
              [("UpperLeg_R", (0, 1, 0), 6.0)])
    assert e["status"] == "ok", e["gate"]
    assert e["shape_px"]["hausdorff"] <= 3.0 and e["shape_px"]["mean"] <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.02, 0.2])
def test_exact_stroke_on_an_elephant_ear_in_a_dynamic_space(tmp_path, alpha):
    """Truebones elephant, left ear (BN_Ear_L_01 the one joint that turns), front camera,
    dynamic space: the turn moves the ear along the warped path (9% of its length at
    alpha 0.02), which the correspondence's places cannot follow at held depth; the goals
    slide along the stroke to where the ear reaches it (solve.reach), as the global space
    reaches the same design (it read 4.9 px at alpha 0.02, 4.1 at 0.2)."""
    e = _edit(tmp_path, "truebones_elephant_idle1.bvh",
              {"frame": 100, "select": ["BN_Ear_L_01", "BN_Ear_L_02"],
               "space": {"dynamic": alpha}, "target": {"joint_path": "BN_Ear_L_02"},
               "range": [80, 120]}, "front", [("BN_Ear_L_01", (0, 0, 1), 20.0)])
    assert e["status"] == "ok", e["gate"]
    assert e["shape_px"]["hausdorff"] <= 3.0 and e["shape_px"]["mean"] <= 1.0
    assert e["depth_change"]["mean_of_height"] <= 0.01
    solver = e["solver"]
    assert 1 <= solver["stroke_slides"] <= 6, solver
    assert solver["levels"] == 3 + solver["stroke_refinement_levels"], solver
    assert len(solver["paths"]) == solver["levels"] + solver["stroke_slides"], solver


DYNAMIC_HANDS = {
    "lafan1_hand_dyn_local": {"frame": 1300, "select": ["LeftShoulder", "LeftHand"],
                              "space": {"dynamic": 0.5, "local": "Spine"},
                              "target": {"joint_path": "LeftHand"}, "range": [1270, 1330]},
    "lafan1_hand_head_avg_dyn": {"frame": 1500, "select": {"average": ["LeftHand", "Head"]},
                                 "space": {"dynamic": 0.5}, "range": [1470, 1530]},
}
DYNAMIC_VARIANTS = [(1, {"hooks": "both"}),
                    (2, {"hooks": "start", "length_change": 0.04, "reverse": True}),
                    (3, {"hooks": "end", "length_change": -0.04}), (4, {"hooks": "both"})]


@pytest.mark.slow
@pytest.mark.parametrize("seed,variant", DYNAMIC_VARIANTS)
@pytest.mark.parametrize("name", sorted(DYNAMIC_HANDS))
def test_a_dynamic_path_met_along_the_stroke_is_not_slid(name, seed, variant, tmp_path,
                                                         monkeypatch):
    """A LaFAN1 hand (in the spine's local space) and a hand-and-head average, in dynamic
    spaces, redrawn by hand: after the refinement levels the frames lie on the stroke,
    some a little off their places along it, so goals slide along the stroke at most once
    (a slide is for frames missing the stroke itself; it was tried before the refinement
    levels and on frames merely off their goals: 3-6 rounds on 5 of these 8, timing up to
    2.2%, and the tester's such average 1.5 -> 7.1 px, exit 3) and the timing stays within
    1.5% (0.7-1.2%)."""
    from . import handdrawn

    case = handdrawn.Case("lafan1_push1_subject2.bvh", DYNAMIC_HANDS[name], "side",
                          (("LeftArm", (0, 0, 1), 12.0),))
    if not case.path.is_file():
        pytest.skip(f"real clip not available: {case.path} is absent")
    monkeypatch.setitem(handdrawn.CASES, name, case)
    text, motion = handdrawn.variant_spec(name, seed, **variant)
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(text)
    outcome = api.edit_clip(case.path, spec)
    f = handdrawn.figures(outcome, motion)
    solver = outcome.report["edits"][0]["solver"]
    assert solver.get("stroke_slides", 0) <= 1, solver
    assert f["status"] == "ok" and f["timing_pct"] <= 1.5, f
