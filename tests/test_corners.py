"""Issue 10, stroke conditioning of a path's sharp corner (the tester's bug 5): on a stroke of
uneven spacing the smoothing scale reaches 8-9 px (sigma = max(smooth_px, median spacing)),
and a kick's 89-degree turn smoothed across came out 4.5 px inside its tip. A turn over
conditioning.CORNER_DEG (60 degrees, was 100) is fitted on each side apart: the corner keeps
its tip, the jitter on either side is still removed. A turn short of a reversal is kept only
where the matched target's own path has that corner (its frames cannot meet one they round)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.conditioning import condition_stroke
from sketchimo_cli.sketch.matching import arc_parameters, curve_distances, sample_at
from sketchimo_cli.spec.schema import parse_spec

from .conftest import SHARED_MOCAP
from .handdrawn import hand_drawn
from .synthetic import framing_camera, synthetic_stroke


def _corner(turn_deg: float, arm: float = 200.0) -> np.ndarray:
    """Two straight 200 px arms meeting at (600, 400), the second turned by turn_deg."""
    a = np.radians(turn_deg)
    t = np.linspace(0.0, 1.0, 101)
    first = np.column_stack([-arm * (1 - t), np.zeros_like(t)])
    second = np.outer(arm * t[1:], [np.cos(a), np.sin(a)])
    return np.vstack([first, second]) + [600.0, 400.0]


@pytest.mark.parametrize("turn", [90, 120])
def test_a_hand_drawn_corner_keeps_its_tip(turn):
    """A 90 or 120-degree corner drawn by hand (points 2-14 px apart, +-2 px, seeds 1-6):
    the conditioned stroke passes 0.1-4.0 px from the tip, 2.0-2.1 px on average (smoothed
    across: 0.3-8.9 px, 3.0-5.8 on average), and its jitter is removed along the arms
    (mean distance to the clean corner at most 0.65 x the drawn points')."""
    tips, means = [], []
    for seed in range(1, 7):
        clean = _corner(turn)
        raw = hand_drawn(clean, seed, hooks="none")
        cond = condition_stroke(raw)
        assert cond.sigma_px > 4.0, cond.sigma_px         # smoothed, at the sparse scale
        tips.append(curve_distances(np.array([[600.0, 400.0]]), cond.points)[0])
        means.append(curve_distances(cond.points, clean).mean()
                     / curve_distances(raw, clean).mean())
    assert max(tips) <= 4.1 and np.mean(tips) <= 2.3, np.round(tips, 2)
    assert max(means) <= 0.65, np.round(means, 2)


def _round_bend(turn_deg: float, radius: float, arm: float = 200.0) -> np.ndarray:
    """_corner's two arms joined by an arc of `radius` px instead of the corner (a path whose
    frames round the turn)."""
    a = np.radians(turn_deg)
    cut = radius * np.tan(a / 2)
    phi = np.linspace(0.0, a, 60)
    arc = np.column_stack([-cut + radius * np.sin(phi), radius * (1 - np.cos(phi))])
    first = np.column_stack([np.linspace(-arm, -cut, 50), np.zeros(50)])
    second = np.array([cut * np.cos(a), cut * np.sin(a)]) + np.outer(np.linspace(0, arm - cut, 50),
                                                                    [np.cos(a), np.sin(a)])
    return np.vstack([first, arc[1:], second[1:]]) + [600.0, 400.0]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_corner_is_kept_only_where_the_target_turns_so(seed):
    """The hand-drawn 90-degree corner conditioned for a matched target (its path): kept
    where that path has the corner itself (the stroke as conditioned with no target), but
    smoothed across where the path rounds the turn (radius 25 px): a fast path's frames
    round it off, and a corner kept there is one the edit cannot meet (the tester's four
    Bandai / LaFAN1 path edits, exit 3 at 3.2-4.1 px since the 60-degree rule, 1.9-2.7 px
    smoothed across). A reversal stays a corner whatever the target."""
    clean = _corner(90)
    raw = hand_drawn(clean, seed, hooks="none")
    alone = condition_stroke(raw).points
    kept = condition_stroke(raw, target_px=clean).points
    rounded = condition_stroke(raw, target_px=_round_bend(90, 25.0)).points
    assert np.array_equal(kept, alone)
    tip = np.array([[600.0, 400.0]])
    assert curve_distances(tip, rounded)[0] > curve_distances(tip, kept)[0] + 1.0, (
        curve_distances(tip, rounded)[0], curve_distances(tip, kept)[0])
    back = _corner(160)
    raw = hand_drawn(back, seed, hooks="none")
    assert np.array_equal(condition_stroke(raw, target_px=_round_bend(160, 25.0)).points,
                          condition_stroke(raw).points)


KICK = SHARED_MOCAP / "bandai_dataset-1_kick_normal_001.bvh"


def _oblique_kick(axis: tuple | None = None) -> tuple[dict, object]:
    """The Bandai kick's right foot path seen by a camera 45 degrees between the side and the
    front views and 30 degrees above, the design turning the thigh 6 degrees about the
    camera's view axis (so the foot's depth barely changes), or about its own `axis`: the
    spec with its exact stroke, and the clip."""
    motion = read_bvh(KICK)
    frame = 180
    side, front = framing_camera(motion, frame, "side"), framing_camera(motion, frame, "front")
    centre = np.asarray(side["look_at"])
    up = np.asarray(side["up"], dtype=float)
    across = (np.asarray(side["position"]) + np.asarray(front["position"])) / 2 - centre
    across /= np.linalg.norm(across)
    away = np.cos(np.radians(30.0)) * across + np.sin(np.radians(30.0)) * up
    eye = centre + 3.0 * motion.skeleton.height() * away
    camera = {**side, "position": [round(float(v), 3) for v in eye]}
    edit = {"frame": frame, "select": ["UpperLeg_R", "Foot_R"],
            "target": {"joint_path": "Foot_R"}, "range": [160, 200]}
    draft = {"sketchimo": 1, "cameras": {"oblique": camera},
             "edits": [{"camera": "oblique", **edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), "kick"), solve=False).plans[0]
    view = (centre - eye) / np.linalg.norm(centre - eye)
    _, rot = forward_kinematics(motion.skeleton, motion.values[frame:frame + 1])
    if axis is None:
        axis = tuple(rot[0, motion.skeleton.index["UpperLeg_R"]].T @ view)
    stroke = synthetic_stroke(motion, plan, [("UpperLeg_R", tuple(axis), 6.0)], (0.0, 0.0, 0.0),
                              3, through_joints=True)
    draft["edits"][0]["stroke"] = stroke.tolist()
    return draft, motion


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3, 5])
def test_a_kicks_turn_survives_conditioning(seed, tmp_path):
    """The Bandai kick (foot path, oblique camera) redrawn by hand: the conditioned stroke
    the report carries stays within 2.5 px of the clean one away from its ends (1.4-1.8 px;
    the turn smoothed across lay 4.6-5.0 px inside its tip), and the edit meets it."""
    if not KICK.is_file():
        pytest.skip(f"real clip not available: {KICK} is absent")
    draft, _ = _oblique_kick()
    clean = np.asarray(draft["edits"][0]["stroke"], dtype=float)
    draft["edits"][0]["stroke"] = hand_drawn(clean, seed).tolist()
    spec = tmp_path / "kick.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    e = api.edit_clip(KICK, spec).report["edits"][0]
    off = curve_distances(clean, np.asarray(e["stroke"]["conditioned_px"]))
    u = arc_parameters(clean)
    inside = (u > 0.05) & (u < 0.95)
    assert off[inside].max() <= 2.5, (off[inside].max(), u[inside][np.argmax(off[inside])])
    assert e["status"] == "ok", e["gate"]


def _flicked(clean: np.ndarray, seed: int, flick_px: float = 11.0) -> np.ndarray:
    """A stroke drawn over `clean` whose pen lands flick_px beyond its start, on the far side
    along its first stretch, and comes straight back to it (a hook turned about 170
    degrees); +-0.3 px on every point."""
    rng = np.random.default_rng(seed)
    start = clean[0]
    ahead = clean[np.argmax(np.linalg.norm(clean - start, axis=1) > 3.0)] - start
    side = np.array([-ahead[1], ahead[0]]) / np.linalg.norm(ahead)
    land = start + flick_px * ahead / np.linalg.norm(ahead) + 3.0 * side
    drawn = np.vstack([np.linspace(land, start, 8)[:-1],
                       sample_at(clean, np.linspace(0.0, 1.0, 600))])
    return np.round(drawn + rng.uniform(-0.3, 0.3, drawn.shape), 2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_hook_straight_back_before_a_turn_is_dropped(seed):
    """A stroke that runs 15 px, then turns 130 degrees and runs 800 px, its pen landing
    11 px beyond the start and flicking straight back: the chord over 6% of the length
    from the hook's corner already follows the turn (52 degrees, no hook), read over twice
    the flick it turns back (127+): the hook is dropped and the stroke starts within 1 px
    of the clean start (kept: 11 px off it)."""
    a = np.radians(50.0)
    clean = np.array([[600.0, 400.0], [615.0, 400.0],
                      [615.0 - 800 * np.cos(a), 400.0 - 800 * np.sin(a)]])
    cond = condition_stroke(_flicked(clean, seed))
    assert cond.hooks_px[0] > 8.0, cond.hooks_px
    assert np.linalg.norm(cond.points[0] - clean[0]) <= 1.0, cond.points[0]


@pytest.mark.slow
def test_a_dense_kick_stroke_with_a_flick_back(tmp_path):
    """The oblique kick (the thigh turned about its own axis: the foot's path runs 13 px
    and turns back up) drawn as Grease Pencil gives it (a point every 0.5 px, a slow
    +-1.6 px wobble), its pen landing 12 px beyond the start and flicking back: the hook is
    dropped (11 px) and the edit meets the stroke, 2.05 px (kept, it carried the frames
    along the stroke: 3.23 px, exit 3; the tester's such stroke read 6.29 px)."""
    if not KICK.is_file():
        pytest.skip(f"real clip not available: {KICK} is absent")
    from .test_conditioning import dense_drawn

    draft, _ = _oblique_kick((0.0, 1.0, 0.0))
    clean = np.asarray(draft["edits"][0]["stroke"], dtype=float)
    drawn = dense_drawn(clean, 4)
    draft["edits"][0]["stroke"] = np.vstack([_flicked(clean, 4, 12.0)[:7], drawn]).tolist()
    spec = tmp_path / "kick.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    e = api.edit_clip(KICK, spec).report["edits"][0]
    assert e["stroke"]["hook_removed_px"]["start"] > 8.0, e["stroke"]["hook_removed_px"]
    assert e["status"] == "ok" and e["gate"]["value"] <= 3.0, e["gate"]
