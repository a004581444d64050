"""Write the regression specs for the real clips in ../shared/mocap (kept in tests/specs/).

Each camera looks at the pose centroid at t_c from 3 skeleton heights away, horizontally
(the up axis estimated from the clip); each stroke is synthetic and reachable
(sketchimo_cli.sketch.synthetic). Run: .venv/bin/python tests/specs/make_shared_specs.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from sketchimo_cli.motion.bvh import read_bvh  # noqa: E402
from sketchimo_cli.motion.contacts import default_effectors, estimate_up  # noqa: E402
from sketchimo_cli.motion.kinematics import forward_kinematics  # noqa: E402
from sketchimo_cli.pipeline import run_spec  # noqa: E402
from sketchimo_cli.sketch.synthetic import synthetic_stroke  # noqa: E402
from sketchimo_cli.spec.schema import parse_spec  # noqa: E402

SHARED = ROOT.parent / "shared" / "mocap"
HERE = Path(__file__).resolve().parent

# name -> clip, edit (without camera/stroke), view ("side" or "front"), turns, root shift
SPECS = {
    "cmu_hand_path": ("cmu_01_01.bvh", {"frame": 600, "select": ["LeftShoulder", "LeftHand"],
                                        "target": {"joint_path": "LeftHand"},
                                        "range": [570, 630]},
                      "side", [("LeftArm", (0, 0, 1), 15.0)], None),
    "cmu_local_forearm": ("cmu_01_01.bvh", {"frame": 1200,
                                            "select": ["RightArm", "RightHand"],
                                            "space": {"local": "RightArm"},
                                            "range": [1180, 1220]},
                          "front", [("RightArm", (1, 0, 0), 12.0)], None),
    "lafan1_body_line": ("lafan1_push1_subject2.bvh", {"frame": 1500,
                                                       "select": ["Spine", "Head"],
                                                       "target": "body_line",
                                                       "range": [1480, 1520]},
                         "side", [("Spine1", (0, 0, 1), 10.0), ("Spine2", (0, 0, 1), 10.0)],
                         None),
    "mixamo_hips_path": ("mixamo_Walk-In-Circle.bvh", {"frame": 300,
                                                       "select": ["mixamorig7:Hips"],
                                                       "range": [270, 330]},
                         "side", [], -0.03),
    "bandai_kick_foot": ("bandai_dataset-1_kick_normal_001.bvh",
                         {"frame": 180, "select": ["UpperLeg_R", "Foot_R"],
                          "target": {"joint_path": "Foot_R"}, "range": [160, 200],
                          "brush": {"line": {"level": 4}}},
                         "side", [("UpperLeg_R", (0, 1, 0), 10.0)], None),
    "mocapbank_wrist_dynamic": ("mocapbank_test_mocapbank.bvh",
                                {"frame": 200, "select": ["LeftShoulder", "LeftWrist"],
                                 "space": {"dynamic": 0.5},
                                 "target": {"joint_path": "LeftWrist"},
                                 "range": [180, 220]},
                                "front", [("LeftShoulder", (0, 1, 0), 12.0)], None),
}


def camera_for(motion, frame: int, view: str) -> dict:
    """A look-at camera 3 heights from the pose centroid, horizontal, up = the clip's up."""
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    up = estimate_up(pos, default_effectors(motion.skeleton))
    axis = int(np.argmax(np.abs(up)))
    horizontal = [a for a in range(3) if a != axis]
    centroid = pos[frame].mean(axis=0)
    direction = np.zeros(3)
    direction[horizontal[0] if view == "side" else horizontal[1]] = 1.0
    eye = centroid + 3.0 * motion.skeleton.height() * direction
    up_vec = [0.0, 0.0, 0.0]
    up_vec[axis] = float(np.sign(up[axis]) or 1.0)
    return {"position": [round(float(v), 3) for v in eye],
            "look_at": [round(float(v), 3) for v in centroid], "up": up_vec, "fov_y": 40,
            "resolution": [1920, 1080]}


def make(name: str) -> str:
    clip, edit, view, turns, shift_of_height = SPECS[name]
    motion = read_bvh(SHARED / clip)
    camera = camera_for(motion, edit["frame"], view)
    draft = {"sketchimo": 1, "cameras": {view: camera},
             "edits": [{"camera": view, **edit, "stroke": [[0.0, 0.0], [1.0, 1.0]]}]}
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), name), solve=False).plans[0]
    shift = np.zeros(3)
    if shift_of_height:
        pos, _ = forward_kinematics(motion.skeleton, motion.values[:1])
        up = estimate_up(pos, default_effectors(motion.skeleton))
        shift = shift_of_height * motion.skeleton.height() * up
    stroke = synthetic_stroke(motion, plan, turns, tuple(shift))
    draft["edits"][0]["stroke"] = [[float(x), float(y)] for x, y in stroke]
    header = (f"# Regression spec for ../shared/mocap/{clip} (generated by "
              f"make_shared_specs.py: turns {turns}, root shift {shift_of_height} x height).\n")
    return header + yaml.safe_dump(draft, sort_keys=False, default_flow_style=None, width=100)


def main() -> None:
    if not SHARED.is_dir():
        sys.exit(f"{SHARED} is absent")
    for name in SPECS:
        (HERE / f"{name}.yaml").write_text(make(name))
        print(f"wrote tests/specs/{name}.yaml")


if __name__ == "__main__":
    main()
