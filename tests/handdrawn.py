"""Hand-drawn-like strokes for tests: a reachable synthetic stroke (sketch.synthetic) redrawn
the way a hand draws it -- seeded jitter, uneven point spacing, a hook where the pen lands
or lifts, a little too short or too long, either direction -- and the figures issue 10
judges an edit by (shape, timing, depth, contacts, Euler steps)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.contacts import default_effectors, estimate_up
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.pipeline import run_spec
from sketchimo_cli.sketch.matching import arc_parameters, sample_at
from sketchimo_cli.solve.figures import full_weight, timing_figure
from sketchimo_cli.spec.schema import parse_spec

from .conftest import SAMPLES, SHARED_MOCAP
from .synthetic import framing_camera, synthetic_stroke


@dataclass(frozen=True)
class Case:
    """A reachable edit: clip, edit (without camera and stroke), view, turns, root shift."""

    clip: str
    edit: dict
    view: str = "side"
    turns: tuple = ()
    shift_of_height: float = 0.0
    settings: dict = field(default_factory=dict)

    @property
    def path(self) -> Path:
        return SAMPLES / self.clip if (SAMPLES / self.clip).is_file() else SHARED_MOCAP / self.clip


CASES = {
    # sample motions
    "walk_hips_root": Case("walk.bvh", {"frame": 150, "select": ["Hips"], "range": [110, 190]},
                           shift_of_height=-0.035),
    "wave_hand_dynamic": Case("wave.bvh", {"frame": 120, "select": ["RightShoulder", "RightHand"],
                                           "space": {"dynamic": 1.5},
                                           "target": {"joint_path": "RightHand"},
                                           "range": [96, 144]}, "front",
                              (("RightArm", (0, 0, 1), -12.0),)),
    "walk_arm_path": Case("walk.bvh", {"frame": 150, "select": ["LeftShoulder", "LeftHand"],
                                       "target": {"joint_path": "LeftHand"},
                                       "range": [120, 180]}, "side",
                          (("LeftArm", (0, 0, 1), 14.0),)),
    "jump_spine_line": Case("jump.bvh", {"frame": 100, "select": ["Spine", "Head"],
                                         "target": "body_line", "range": [80, 120]}, "side",
                            (("Spine1", (1, 0, 0), 12.0), ("Spine2", (1, 0, 0), 12.0))),
    "walk_head_foot_line": Case("walk.bvh", {"frame": 150, "select": ["Head", "LeftFoot"],
                                             "target": "body_line", "range": [135, 165]},
                                "side", (("Spine1", (0, 0, 1), 10.0),
                                         ("LeftUpLeg", (0, 0, 1), -8.0))),
    "jump_hands_average": Case("jump.bvh", {"frame": 100,
                                            "select": {"average": ["LeftHand", "RightHand"]},
                                            "range": [85, 115]}, "front",
                               (("LeftArm", (0, 0, 1), 15.0), ("RightArm", (0, 0, 1), -15.0))),
    "wave_hands_relational": Case("wave.bvh", {"frame": 120, "select": {
        "relational": ["LeftHand", "RightHand"]}, "range": [100, 140]}, "front",
        (("LeftArm", (0, 0, 1), 10.0), ("RightArm", (0, 0, 1), -10.0))),
    # real clips
    "cmu_hand_long": Case("cmu_01_01.bvh", {"frame": 700, "select": ["LeftShoulder", "LeftHand"],
                                            "target": {"joint_path": "LeftHand"},
                                            "range": [530, 870]}, "side",
                          (("LeftArm", (0, 0, 1), 12.0),)),
    "lafan1_hips_long": Case("lafan1_push1_subject2.bvh", {"frame": 1300, "select": ["Hips"],
                                                           "range": [1000, 1600]}, "side",
                             shift_of_height=-0.03),
    "mixamo_hips": Case("mixamo_Walk-In-Circle.bvh", {"frame": 300,
                                                      "select": ["mixamorig7:Hips"],
                                                      "range": [270, 330]},
                        shift_of_height=-0.03),
    "bandai_foot": Case("bandai_dataset-1_kick_normal_001.bvh",
                        {"frame": 180, "select": ["UpperLeg_R", "Foot_R"],
                         "target": {"joint_path": "Foot_R"}, "range": [160, 200]}, "side",
                        (("UpperLeg_R", (0, 1, 0), 6.0),)),
    "lafan1_spine_line": Case("lafan1_push1_subject2.bvh", {"frame": 1500,
                                                            "select": ["Spine", "Head"],
                                                            "target": "body_line",
                                                            "range": [1480, 1520]}, "side",
                              (("Spine1", (0, 0, 1), 10.0), ("Spine2", (0, 0, 1), 10.0))),
    "mocapbank_wrist": Case("mocapbank_test_mocapbank.bvh",
                            {"frame": 200, "select": ["LeftShoulder", "LeftWrist"],
                             "space": {"dynamic": 0.5}, "target": {"joint_path": "LeftWrist"},
                             "range": [180, 220]}, "front",
                            (("LeftShoulder", (0, 1, 0), 6.0),)),
    # fast motion: the LaFAN1 push's hands at their fastest relative to the hips (about 3
    # skeleton heights per second), each path in the local space of the spine
    "lafan1_hand_fast": Case("lafan1_push1_subject2.bvh",
                             {"frame": 2073, "select": ["LeftShoulder", "LeftHand"],
                              "space": {"local": "Spine"}, "target": {"joint_path": "LeftHand"},
                              "range": [2053, 2093]}, "side", (("LeftArm", (0, 0, 1), 12.0),)),
    "lafan1_right_hand_fast": Case("lafan1_push1_subject2.bvh",
                                   {"frame": 1599, "select": ["RightShoulder", "RightHand"],
                                    "space": {"local": "Spine"},
                                    "target": {"joint_path": "RightHand"},
                                    "range": [1579, 1619]}, "side",
                                   (("RightArm", (0, 0, 1), 12.0),)),
    "lafan1_hand_hairpin": Case("lafan1_push1_subject2.bvh",
                                {"frame": 2361, "select": ["LeftShoulder", "LeftHand"],
                                 "space": {"local": "Spine"},
                                 "target": {"joint_path": "LeftHand"},
                                 "range": [2341, 2381]}, "front",
                                (("LeftArm", (0, 0, 1), 12.0),)),
    "walk_hand_foot_line": Case("walk.bvh", {"frame": 150, "select": ["LeftHand", "RightFoot"],
                                             "target": "body_line", "range": [140, 160]},
                                "side", (("Spine1", (0, 0, 1), 5.0),
                                         ("RightUpLeg", (0, 0, 1), -4.0))),
    "elephant_neck_line": Case("truebones_elephant_idle1.bvh",
                               {"frame": 100, "select": ["Bip01_Spine1", "Bip01_Head"],
                                "target": "body_line", "range": [85, 115]}, "side",
                               (("Bip01_Spine2", (0, 0, 1), 3.0), ("Bip01_Neck", (0, 0, 1), 3.0))),
    # short ranges (fewer than 8 full-weight frames: gated per frame, the eased ends apart)
    "walk_hand_short": Case("walk.bvh", {"frame": 150, "select": ["LeftShoulder", "LeftHand"],
                                         "target": {"joint_path": "LeftHand"},
                                         "range": [146, 154]}, "side",
                            (("LeftArm", (0, 0, 1), 10.0),)),
    "bandai_hips_short": Case("bandai_dataset-1_kick_normal_001.bvh",
                              {"frame": 180, "select": ["Hips"], "range": [175, 183]},
                              shift_of_height=-0.03),
    "lafan1_hand_short": Case("lafan1_push1_subject2.bvh",
                              {"frame": 1500, "select": ["RightShoulder", "RightHand"],
                               "target": {"joint_path": "RightHand"}, "range": [1497, 1503]},
                              "side", (("RightArm", (0, 0, 1), 10.0),)),
    "elephant_trunk": Case("truebones_elephant_idle1.bvh",
                           {"frame": 100, "select": ["BN_Nose_01", "BN_Nose_06"],
                            "target": {"joint_path": "BN_Nose_06"}, "range": [70, 130]},
                           "side", (("BN_Nose_02", (0, 0, 1), 10.0),)),
}


def available(name: str) -> bool:
    return CASES[name].path.is_file()


def clean_spec(name: str) -> tuple[dict, object]:
    """The case's spec (as a dict) with its exact, reachable stroke, and the clip."""
    case = CASES[name]
    motion = read_bvh(case.path)
    camera = framing_camera(motion, case.edit["frame"], case.view)
    draft = {"sketchimo": 1, "cameras": {case.view: camera},
             "edits": [{"camera": case.view, **case.edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    if case.settings:
        draft["settings"] = case.settings
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), name), solve=False).plans[0]
    shift = np.zeros(3)
    if case.shift_of_height:
        pos, _ = forward_kinematics(motion.skeleton, motion.values[:1])
        up = estimate_up(pos, default_effectors(motion.skeleton))
        shift = case.shift_of_height * motion.skeleton.height() * up
    stroke = synthetic_stroke(motion, plan, [tuple(t) for t in case.turns], tuple(shift), 3,
                              through_joints=True)
    draft["edits"][0]["stroke"] = stroke.tolist()
    return draft, motion


def hand_drawn(stroke: np.ndarray, seed: int, jitter_px: float = 2.0, hooks: str = "both",
               length_change: float = 0.0, reverse: bool = False) -> np.ndarray:
    """Redraw a clean stroke as a hand would: points at uneven spacing (2-14 px), each moved
    by up to +-jitter_px, a hook (1.5-2.8% of the length, turned 110-170 degrees) at the
    start, end or both, the stroke trimmed (< 0) or extended (> 0) by `length_change` of its
    length at its end, drawn backwards when `reverse`."""
    rng = np.random.default_rng(seed)
    pts = np.asarray(stroke, dtype=float)
    u = arc_parameters(pts)
    total = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    if length_change < 0:
        pts = sample_at(pts, np.linspace(0.0, 1.0 + length_change, 400))
    elif length_change > 0:
        tangent = pts[-1] - sample_at(pts, np.array([0.97]))[0]
        tangent /= max(np.linalg.norm(tangent), 1e-9)
        extra = pts[-1] + np.outer(np.linspace(0, length_change * total, 20)[1:], tangent)
        pts = np.vstack([pts, extra])
    u = arc_parameters(pts)
    total = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    spacing = rng.uniform(2.0, 14.0, size=int(total / 2) + 2)
    s = np.concatenate([[0.0], np.cumsum(spacing)])
    s = s[s < total] / total
    drawn = sample_at(pts, np.concatenate([s, [1.0]]))
    drawn += rng.uniform(-jitter_px, jitter_px, size=drawn.shape)

    def hook(points: np.ndarray) -> np.ndarray:
        direction = points[min(5, len(points) - 1)] - points[0]
        direction /= max(np.linalg.norm(direction), 1e-9)
        angle = np.radians(rng.uniform(110, 170)) * rng.choice([-1, 1])
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        length = rng.uniform(0.015, 0.028) * total
        # The pen travels along rot @ direction, then turns 110-170 degrees into the stroke.
        flick = points[0] - np.outer(np.linspace(length, 0, 4)[:-1], rot @ direction)
        return np.vstack([flick + rng.uniform(-0.5, 0.5, flick.shape), points])

    if hooks in ("start", "both"):
        drawn = hook(drawn)
    if hooks in ("end", "both"):
        drawn = hook(drawn[::-1])[::-1]
    del u
    return np.round(drawn[::-1] if reverse else drawn, 2)


def pen_drawn(stroke: np.ndarray, seed: int, rate_hz: float = 200.0, top_speed: float = 700.0,
              jitter_px: float = 0.7, wobble_px: float = 1.5, hooks_px: tuple = (9.0, 12.0),
              reverse: bool = False, quantise: bool = True) -> np.ndarray:
    """Redraw a clean stroke as a pen records it: a point every 1/rate_hz s along a pen whose
    speed (at most top_speed px/s) is slow where it lands and lifts and at bends (the 2/3
    power law), so points crowd there and spread out on fast stretches; a slow wobble (up to
    wobble_px, over ~40 px) and per-point noise (jitter_px sd); a hook of a pen's own size
    (hooks_px at the start and end, turned 100-170 degrees into the stroke, whatever the
    stroke's length); drawn backwards when `reverse`; rounded to whole pixels (a tablet)
    when `quantise`."""
    rng = np.random.default_rng(seed)
    pts = np.asarray(stroke, dtype=float)[::-1] if reverse else np.asarray(stroke, dtype=float)
    total = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    s = np.linspace(0.0, total, max(int(total / 0.5), 8))
    dense = sample_at(pts, s / total)
    heading = np.unwrap(np.arctan2(*np.gradient(dense, axis=0).T[::-1]))
    bend = np.abs(np.gradient(heading)) / max(s[1], 1e-9)
    speed = top_speed * (0.12 + 0.88 * np.clip(np.sin(np.pi * s / total), 0, 1) ** 0.7) \
        / (1.0 + 40.0 * bend) ** (1 / 3)
    clock = np.concatenate([[0.0], np.cumsum(np.diff(s) / speed[1:])])
    at = np.append(np.interp(np.arange(0.0, clock[-1], 1.0 / rate_hz), clock, s), total)
    drawn = sample_at(pts, at / total)
    knots = np.linspace(-20.0, total + 20.0, max(int(total / 40.0), 1) + 3)
    slow = rng.uniform(-1.0, 1.0, (len(knots), 2))
    drawn += wobble_px * np.column_stack([np.interp(at, knots, slow[:, k]) for k in range(2)])
    drawn += rng.normal(0.0, jitter_px, drawn.shape)

    def hook(points: np.ndarray, length: float) -> np.ndarray:
        if length <= 0:
            return points
        away = np.flatnonzero(np.linalg.norm(points - points[0], axis=1) >= 8.0)
        into = points[away[0] if len(away) else -1] - points[0]  # past the slow pen's crowd
        into /= max(np.linalg.norm(into), 1e-9)
        angle = np.radians(rng.uniform(100, 170)) * rng.choice([-1, 1])
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        count = int(rng.integers(3, 6))
        flick = points[0] - np.outer(np.linspace(length, 0, count + 1)[:-1], rot @ into)
        return np.vstack([flick, points])

    drawn = hook(drawn, hooks_px[0])
    drawn = hook(drawn[::-1], hooks_px[1])[::-1]
    return np.round(drawn) if quantise else np.round(drawn, 2)


def variant_spec(name: str, seed: int, **kwargs) -> tuple[str, object]:
    """YAML text of the case with a hand-drawn stroke, and the clip."""
    draft, motion = clean_spec(name)
    clean = np.asarray(draft["edits"][0]["stroke"])
    draft["edits"][0]["stroke"] = hand_drawn(clean, seed, **kwargs).tolist()
    return yaml.safe_dump(draft, default_flow_style=None, width=100), motion


def new_euler_steps(before: np.ndarray, after: np.ndarray, rotation_columns: list[int]) -> int:
    """Frame-to-frame steps over 180 degrees in `after` that `before` does not have."""
    b = np.abs(np.diff(before[:, rotation_columns], axis=0)) > 180.0
    a = np.abs(np.diff(after[:, rotation_columns], axis=0)) > 180.0
    return int(np.sum(a & ~b))


def figures(outcome, motion) -> dict:
    """The issue-10 figures of a one-edit run: status, shape (px), timing (% of the path's
    length: over the frames asked for in full, and apart over the eased ends), mean depth
    change (% of height), drift of held contacts (% of height), new Euler steps over 180
    degrees, and whether untouched frames are byte-identical."""
    e = outcome.report["edits"][0]
    plan = outcome.run.plans[0]
    target = plan.target
    out = {"status": e["status"], "hausdorff_px": e.get("shape_px", {}).get("hausdorff"),
           "mean_px": e.get("shape_px", {}).get("mean"),
           "depth_mean_pct": 100 * e["depth_change"]["mean_of_height"],
           "held_drift_pct": 100 * max([c["drift_of_height"] for c in e["contacts"]
                                        if c["held"]], default=0.0)}
    if target.kind in ("joint_path", "average_path"):
        # The report's own figure, checked against the edited path the report shows.
        timing = e["shape_px"]["timing"]
        shift = timing_figure(plan, np.asarray(e["edited_px"]), full_weight(plan, motion.fps),
                              motion.fps)
        assert (shift.full, shift.eased_ends) == (timing["full"], timing["eased_ends"]), timing
        inside, ends = shift.full, shift.eased_ends
        out["timing_pct"], out["timing_eased_pct"] = 100 * inside, 100 * ends
    sk = motion.skeleton
    cols = [c for j in range(len(sk)) for c in sk.rotation_columns(j)]
    out["new_euler_steps"] = new_euler_steps(motion.values, outcome.run.motion.values, cols)
    first, last = e["range"]
    outside = np.ones(motion.num_frames, dtype=bool)
    outside[first:last + 1] = False
    out["outside_identical"] = bool(np.array_equal(motion.values[outside],
                                                   outcome.run.motion.values[outside]))
    return out
