"""Write the example specs in this folder from the sample motions.

Each stroke is one a user could have drawn and the skeleton can reach (see
tests/synthetic.py): some joints are turned by a smooth bump over the range and
the target is projected on that deformed motion.
Run: .venv/bin/python stroke_specs/examples/make_examples.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from sketchimo_cli.motion.bvh import read_bvh  # noqa: E402
from sketchimo_cli.pipeline import run_spec  # noqa: E402
from sketchimo_cli.sketch.matching import sample_at  # noqa: E402
from sketchimo_cli.spec.schema import parse_spec  # noqa: E402
from tests.synthetic import (  # noqa: E402
    framing_camera,
    synthetic_stroke,
    twist_arc,
)

HERE = Path(__file__).resolve().parent

# Each example's camera ("view": side or front) is framed on the pose at t_c.

EXAMPLES = {
    "wave_hand_path": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"],
                 "space": {"dynamic": 1.5}, "target": {"joint_path": "RightHand"},
                 "range": [96, 144]},
        "deform": [("RightArm", (0, 0, 1), -12.0)],
        "about": "Raise the waving hand's arcs (dynamic space spreads the frames apart)",
    },
    "wave_hand_raise": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"],
                 "target": {"joint_path": "RightHand"}, "range": [96, 144]},
        "deform": [("RightArm", (0, 0, 1), -45.0), ("RightForeArm", (0, 0, 1), -20.0)],
        "about": "Wave with the hand held much higher (the demo: strokes tens of px away)",
    },
    "wave_local_arc": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 60, "select": ["RightShoulder", "RightHand"],
                 "space": {"local": "RightShoulder"}, "target": {"joint_path": "RightHand"},
                 "range": [40, 80]},
        "deform": [("RightArm", (0, 1, 0), 8.0)],
        "about": "Swing the hand further forward about the shoulder (local space)",
    },
    "walk_arm_swing": {
        "clip": "walk.bvh", "view": "side",
        "edit": {"frame": 150, "select": ["LeftShoulder", "LeftHand"],
                 "target": {"joint_path": "LeftHand"}, "range": [130, 170]},
        "deform": [("LeftArm", (0, 1, 0), -20.0)],
        "about": "Swing the left hand further forward during the walk",
    },
    "walk_hips_path": {
        "clip": "walk.bvh", "view": "side",
        "edit": {"frame": 150, "select": ["Hips"], "range": [120, 180]},
        "shift": (0.0, -6.0, 0.0),
        "about": "Lower the hips (a deeper, heavier walk); the feet stay planted",
    },
    "jump_body_line": {
        "clip": "jump.bvh", "view": "side",
        "edit": {"frame": 100, "select": ["Spine", "Head"], "target": "body_line",
                 "range": [80, 120]},
        "deform": [("Spine1", (1, 0, 0), 12.0), ("Spine2", (1, 0, 0), 12.0)],
        "about": "Curl the spine forward at the top of the jump (a static body-line edit)",
    },
    "jump_hands_average": {
        "clip": "jump.bvh", "view": "front",
        "edit": {"frame": 100, "select": {"average": ["LeftHand", "RightHand"]},
                 "range": [85, 115]},
        "deform": [("LeftArm", (0, 0, 1), 15.0), ("RightArm", (0, 0, 1), -15.0)],
        "about": "Throw both hands higher together (average path)",
    },
    "walk_hand_retime": {
        "clip": "walk.bvh", "view": "side",
        "edit": {"frame": 150, "select": ["LeftShoulder", "LeftHand"],
                 "space": {"local": "LeftShoulder"}, "target": {"joint_path": "LeftHand"},
                 "range": [120, 180], "brush": {"retime": {"weight": 2.0, "radius_px": 6}}},
        "brush_part": (0.35, 0.65),
        "about": ("Ask for the middle of the left hand's swing 2x faster, relative to the torso "
                  "(re-timing brush in local space); the swing turns there, where 2x the speed "
                  "is 4x the acceleration, so the brush stops near 1.06x to keep the joints' "
                  "peak acceleration within 1.5x the input's, and says so in a warning"),
    },
    "wave_hand_linearize": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"],
                 "space": {"dynamic": 1.5}, "target": {"joint_path": "RightHand"},
                 "range": [100, 140], "brush": {"linearize": {"radius_px": 6}}},
        "brush_part": (0.25, 0.75),
        "about": "Even out the waving hand's timing (linearize brush)",
    },
    "wave_hand_smooth": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"],
                 "space": {"dynamic": 1.5}, "target": {"joint_path": "RightHand"},
                 "range": [100, 140], "brush": {"smooth": {"weight": 3.0, "radius_px": 8}}},
        "brush_part": (0.3, 0.7),
        "about": "Smooth out the middle of the waving hand's arcs (smoothing brush)",
    },
    "wave_pinned_hand": {
        "clip": "wave.bvh", "view": "side",
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"], "target": "body_line",
                 "range": [100, 140], "pins": [{"joint": "RightHand"}]},
        "deform": [("RightArm", "swivel:RightHand", 30.0)],
        # The swing turns the upper arm out of the view plane: depth is freed to meet it.
        "settings": {"weights": {"depth": 0.01}},
        "about": ("Swing the elbow out while the hand stays pinned where it is (a body-line "
                  "stroke with a pin; the elbow swings out in depth, so depth is freed)"),
    },
    "wave_hand_exaggerate": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 120, "select": ["RightShoulder", "RightHand"],
                 "space": {"dynamic": 1.5}, "target": {"joint_path": "RightHand"},
                 "range": [80, 160], "brush": {"exaggerate": {"weight": 2.0, "radius_px": 8}}},
        "brush_part": (0.35, 0.65),
        "about": ("Exaggerate the middle of the wave: its deviation from the low-passed path "
                  "doubles (cartoon animation filter brush)"),
    },
    "walk_time_stretch": {
        "clip": "walk.bvh", "view": "side",
        "edit": {"frame": 140, "select": ["LeftShoulder", "LeftHand"],
                 "target": {"joint_path": "LeftHand"}, "range": [120, 159],
                 "brush": {"retime": {"weight": 0.5, "radius_px": 6, "keep_length": False}}},
        "brush_part": (0.0, 1.0),
        "about": ("Play 40 frames of the walk at half speed: the range becomes 80 frames and "
                  "the rest of the clip moves 40 frames later (time stretch)"),
    },
    "wave_forearm_twist": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 120, "range": [100, 140],
                 "twist": {"joint": "RightForeArm", "degrees": 30.0}},
        "about": "Turn the waving forearm 30 degrees about its own axis (explicit twist)",
    },
    "wave_forearm_twist_stroke": {
        "clip": "wave.bvh", "view": "front",
        "edit": {"frame": 60, "range": [40, 80], "twist": {"joint": "RightForeArm"}},
        "twist_arc": -40.0,
        "about": ("Turn the forearm back about its own axis with a short arc drawn across it "
                  "(twist stroke)"),
    },
}


def resolve_axes(motion, frame: int, deform: list) -> list:
    """Deform turns with "swivel:J" axes made concrete: the joint's local direction to J at
    `frame` (turning about it leaves J where it is)."""
    from sketchimo_cli.motion.kinematics import forward_kinematics

    pos, rot = forward_kinematics(motion.skeleton, motion.values[frame:frame + 1])
    out = []
    for name, axis, degrees in deform:
        if isinstance(axis, str):
            a, b = (motion.skeleton.index[n] for n in (name, axis.split(":", 1)[1]))
            axis = tuple(float(v) for v in rot[0, a].T @ (pos[0, b] - pos[0, a]))
        out.append((name, axis, degrees))
    return out


def brush_stroke(path_px, start: float, end: float) -> np.ndarray:
    """A stroke along the projected path between two arc-length shares, 0.1 px rounded."""
    return np.round(sample_at(path_px, np.linspace(start, end, 40)), 1)


def spec_document(ex: dict, camera: dict, stroke: list) -> dict:
    name = ex["view"]
    edit = {"camera": name, **ex["edit"], "stroke": stroke}
    doc = {"sketchimo": 1, "cameras": {name: camera}, "edits": [edit]}
    if "settings" in ex:
        doc["settings"] = ex["settings"]
    return doc


def make(name: str, ex: dict) -> str:
    motion = read_bvh(ROOT / "sample_motions" / ex["clip"])
    camera = framing_camera(motion, ex["edit"]["frame"], ex["view"], distance=2.2)
    if "twist" in ex["edit"]:
        return twist_example(ex, motion, camera)
    draft = spec_document(ex, camera, [[0.0, 0.0], [1.0, 1.0]])
    draft["edits"][0].pop("brush", None)  # the path itself, before any brush
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), name), solve=False).plans[0]
    if "brush_part" in ex:  # a brush stroke drawn over part of the path
        stroke = brush_stroke(plan.target.px, *ex["brush_part"])
    else:
        stroke = synthetic_stroke(motion, plan,
                                  resolve_axes(motion, ex["edit"]["frame"], ex.get("deform", [])),
                                  ex.get("shift", (0.0, 0.0, 0.0)))
    doc = spec_document(ex, camera, [[float(x), float(y)] for x, y in stroke])
    if "brush_part" in ex:
        how = f"the stroke runs over the path's {list(ex['brush_part'])} share (by arc length)"
    else:
        what = ex.get("deform") or f"root shifted by {list(ex['shift'])}"
        how = (f"the target's projection after {what} (degrees about local axes, smooth over "
               "the range)")
    header = (f"# {ex['about']}.\n# Clip: sample_motions/{ex['clip']}. Generated by "
              f"make_examples.py: {how}.\n")
    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)


def twist_example(ex: dict, motion, camera: dict) -> str:
    """A twist edit: explicit degrees, or an arc stroke drawn across the limb."""
    edit = ex["edit"]
    if "twist_arc" in ex:
        stroke = twist_arc(motion, camera, edit["frame"], edit["twist"]["joint"],
                           ex["twist_arc"])
        doc = spec_document(ex, camera, [[float(x), float(y)] for x, y in stroke])
        how = (f"an arc on the limb's surface sweeping {ex['twist_arc']:g} degrees about its "
               "bone, projected")
    else:
        doc = {"sketchimo": 1, "cameras": {ex["view"]: camera},
               "edits": [{"camera": ex["view"], **edit}]}
        how = "no stroke: the angle is given"
    header = (f"# {ex['about']}.\n# Clip: sample_motions/{ex['clip']}. Generated by "
              f"make_examples.py: {how}.\n")
    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)


def main() -> None:
    """Write every example, or only those named on the command line."""
    for name, ex in EXAMPLES.items():
        if sys.argv[1:] and name not in sys.argv[1:]:
            continue
        (HERE / f"{name}.yaml").write_text(make(name, ex))
        print(f"wrote stroke_specs/examples/{name}.yaml")


if __name__ == "__main__":
    main()
