"""Write the example specs in this folder from the sample motions.

Each stroke is one a user could have drawn and the skeleton can reach: some joints of the
selection are turned by a smooth bump over the range (sin^2, full at t_c for body lines),
the target is projected in its sketch space on that deformed motion, and the polyline is
resampled to evenly spaced, tablet-like points.
Run: .venv/bin/python stroke_specs/examples/make_examples.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from sketchimo_cli.motion.bvh import read_bvh  # noqa: E402
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations  # noqa: E402
from sketchimo_cli.pipeline import run_spec  # noqa: E402
from sketchimo_cli.sketch.matching import sample_at  # noqa: E402
from sketchimo_cli.sketch.plan import place_candidate  # noqa: E402
from sketchimo_cli.spec.schema import parse_spec  # noqa: E402

HERE = Path(__file__).resolve().parent

FRONT = {"position": [0, 130, 480], "look_at": [0, 100, 0], "fov_y": 40,
         "resolution": [1920, 1080]}
SIDE = {"position": [520, 110, 60], "look_at": [0, 90, 60], "fov_y": 40,
        "resolution": [1920, 1080]}

EXAMPLES = {
    "wave_hand_path": {
        "clip": "wave.bvh", "camera": ("front", FRONT),
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"],
                 "space": {"dynamic": 1.5}, "target": {"joint_path": "RightHand"},
                 "range": [96, 144]},
        "deform": [("RightArm", (0, 0, 1), -12.0)],
        "about": "Raise the waving hand's arcs (dynamic space spreads the frames apart)",
    },
    "wave_local_arc": {
        "clip": "wave.bvh", "camera": ("front", FRONT),
        "edit": {"frame": 60, "select": ["RightShoulder", "RightHand"],
                 "space": {"local": "RightShoulder"}, "target": {"joint_path": "RightHand"},
                 "range": [40, 80]},
        "deform": [("RightArm", (0, 1, 0), 15.0)],
        "about": "Swing the hand further forward about the shoulder (local space)",
    },
    "walk_arm_swing": {
        "clip": "walk.bvh", "camera": ("side", SIDE),
        "edit": {"frame": 150, "select": ["LeftShoulder", "LeftHand"],
                 "target": {"joint_path": "LeftHand"}, "range": [130, 170]},
        "deform": [("LeftArm", (0, 1, 0), -20.0)],
        "about": "Swing the left hand further forward during the walk",
    },
    "walk_hips_path": {
        "clip": "walk.bvh", "camera": ("side", SIDE),
        "edit": {"frame": 150, "select": ["Hips"], "range": [120, 180]},
        "shift": (0.0, -6.0, 0.0),
        "about": "Lower the hips (a deeper, heavier walk); the feet stay planted",
    },
    "jump_body_line": {
        "clip": "jump.bvh", "camera": ("side", SIDE),
        "edit": {"frame": 100, "select": ["Spine", "Head"], "target": "body_line",
                 "range": [80, 120]},
        "deform": [("Spine1", (1, 0, 0), 12.0), ("Spine2", (1, 0, 0), 12.0)],
        "about": "Curl the spine forward at the top of the jump (a static body-line edit)",
    },
    "jump_hands_average": {
        "clip": "jump.bvh", "camera": ("front", FRONT),
        "edit": {"frame": 100, "select": {"average": ["LeftHand", "RightHand"]},
                 "range": [85, 115]},
        "deform": [("LeftArm", (0, 0, 1), 15.0), ("RightArm", (0, 0, 1), -15.0)],
        "about": "Throw both hands higher together (average path)",
    },
}


def deformed_values(motion, ex: dict, first: int, last: int, t_c: int,
                    static: bool) -> np.ndarray:
    """Channel values with the example's joints turned (or root shifted) by a smooth bump."""
    sk = motion.skeleton
    frames = np.arange(first, last + 1)
    phase = (frames - first) / max(last - first, 1)
    weight = np.sin(np.pi * phase) ** 2
    if static:
        weight = (frames == t_c).astype(float)
    edited = motion.copy()
    rots = local_rotations(sk, motion.values[frames])
    for name, axis, degrees in ex.get("deform", []):
        j = sk.index[name]
        turn = Rotation.from_rotvec(np.outer(weight * np.radians(degrees), axis))
        edited.set_rotations(j, frames, Rotation.from_matrix(rots[:, j]) * turn)
    for axis, col in sk.position_columns(0).items():
        edited.values[frames, col] += weight * ex.get("shift", (0.0, 0.0, 0.0))[axis]
    return edited.values


def drawn_stroke(points_px: np.ndarray) -> np.ndarray:
    """The polyline resampled to evenly spaced points, twice as dense as its vertices."""
    return sample_at(points_px, np.linspace(0.0, 1.0, max(24, 2 * len(points_px) + 1)))


def spec_document(name: str, ex: dict, stroke: list) -> dict:
    cam_name, cam = ex["camera"]
    edit = {"camera": cam_name, **ex["edit"], "stroke": stroke}
    return {"sketchimo": 1, "cameras": {cam_name: cam}, "edits": [edit]}


def make(name: str, ex: dict) -> str:
    motion = read_bvh(ROOT / "sample_motions" / ex["clip"])
    draft = spec_document(name, ex, [[0.0, 0.0], [1.0, 1.0]])
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), name), solve=False).plans[0]
    first, last = plan.frame_range
    target = plan.target
    values = deformed_values(motion, ex, first, last, plan.edit.frame,
                             target.kind == "body_line")
    pos, rot = forward_kinematics(motion.skeleton, values)
    moved = place_candidate(target.kind, target.joints, plan.space, pos, rot,
                            np.arange(first, last + 1))
    stroke = drawn_stroke(moved.px)
    doc = spec_document(name, ex, [[round(float(x), 1), round(float(y), 1)] for x, y in stroke])
    what = ex.get("deform") or f"root shifted by {list(ex['shift'])}"
    header = (f"# {ex['about']}.\n# Clip: sample_motions/{ex['clip']}. Generated by "
              f"make_examples.py: the target's projection after {what} (degrees about local "
              "axes, smooth over the range).\n")
    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)


def main() -> None:
    for name, ex in EXAMPLES.items():
        (HERE / f"{name}.yaml").write_text(make(name, ex))
        print(f"wrote stroke_specs/examples/{name}.yaml")


if __name__ == "__main__":
    main()
