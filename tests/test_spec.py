"""Stroke spec loader: a full spec types correctly, and every bad input is one SpecError line
naming the YAML path and the right line; checks against a clip give errors and warnings."""

from __future__ import annotations

import json
import os

import jsonschema
import numpy as np
import pytest

from sketchimo_cli.errors import SpecError
from sketchimo_cli.motion.bvh import parse_bvh
from sketchimo_cli.spec.camera import Camera
from sketchimo_cli.spec.model import BrushSpec, Selection, Settings, SpaceSpec, TargetSpec
from sketchimo_cli.spec.schema import (
    check_spec_against_motion,
    load_spec,
    parse_spec,
    spec_schema,
)

from .conftest import ROOT

# Line numbers matter: the cases below name them.
BASE = """\
sketchimo: 1
cameras:
  side:
    position: [300, 100, 0]
    look_at: [0, 100, 0]
    fov_y: 40
edits:
  - camera: side
    frame: 10
    select: [LeftShoulder, LeftHand]
    stroke:
      - [812.0, 400.5]
      - [830.2, 380.0]
"""

FULL = """\
sketchimo: 1
cameras:
  side:
    position: [300, 100, 0]
    look_at: [0, 100, 0]
  top:
    world_from_camera:
      - [1, 0, 0, 0]
      - [0, 0, 1, 400]
      - [0, -1, 0, 0]
      - [0, 0, 0, 1]
    intrinsics: {fx: 800, fy: 810, cx: 320, cy: 240}
    resolution: [640, 480]
  wide:
    position: [0, 100, 500]
    look_at: [0, 100, 0]
    up: [0, 2, 0]
    fov_y: 60
    resolution: [1280, 720]
edits:
  - camera: side
    frame: 10
    select: [LeftShoulder, LeftHand]
    stroke: [[812.0, 400.5], [830.2, 380.0]]
  - camera: top
    frame: 12
    select: [LeftHand]
    space: {local: LeftArm, dynamic: 0.5}
    target: {joint_path: LeftHand}
    range: [0, 20]
    brush: {retime: {weight: 2, radius_px: 10}}
    stroke: [[1, 2], [3, 4], [5, 6]]
  - camera: wide
    frame: 0
    select: {average: [LeftHand, RightHand]}
    space: {dynamic: 1}
    target: average_path
    brush: {smooth: {weight: 0.5}}
    stroke: [[1, 2], [3, 4]]
  - camera: wide
    frame: 3
    select: {relational: [LeftHand, RightHand, LeftFoot]}
    target: relational_line
    brush: {line: {level: 5}}
    stroke: [[1, 2], [3, 4]]
  - camera: side
    frame: 4
    select: [LeftHand, RightHand]
    space: {local: Spine}
    target: body_line
    stroke: [[1, 2], [3, 4]]
  - camera: side
    frame: 5
    select: [LeftShoulder, LeftHand]
    target: {joint_path: LeftHand}
    brush: linearize
    stroke: [[1, 2], [3, 4]]
settings:
  weights: {pose: 0.1, sketch: 50, depth: 2, constraint: 3, root: 4}
  range: {eta_px: 300, frames_per_height: 10, max_frames: 60, speed_threshold: 0.25}
  profile: cmu
  contact_joints: [LeftFoot]
"""

# Hips -> Spine -> Chest -> {Neck -> Head, Left/Right arm}, Hips -> LeftUpLeg -> LeftLeg ->
# LeftFoot, and a second ROOT (a prop) that no joint of the body connects to.
JOINTS = [
    ("Hips", None, (0, 0, 0)), ("Spine", "Hips", (0, 10, 0)), ("Chest", "Spine", (0, 15, 0)),
    ("Neck", "Chest", (0, 20, 0)), ("Head", "Neck", (0, 8, 0)),
    ("LeftShoulder", "Chest", (5, 18, 0)), ("LeftArm", "LeftShoulder", (12, 0, 0)),
    ("LeftForeArm", "LeftArm", (28, 0, 0)), ("LeftHand", "LeftForeArm", (25, 0, 0)),
    ("RightShoulder", "Chest", (-5, 18, 0)), ("RightArm", "RightShoulder", (-12, 0, 0)),
    ("RightForeArm", "RightArm", (-28, 0, 0)), ("RightHand", "RightForeArm", (-25, 0, 0)),
    ("LeftUpLeg", "Hips", (9, -8, 0)), ("LeftLeg", "LeftUpLeg", (0, -42, 0)),
    ("LeftFoot", "LeftLeg", (0, -40, 0)), ("Prop", None, (50, 0, 0)),
]
NUM_FRAMES = 30


def _bvh_text() -> str:
    children: dict = {}
    for name, parent, _ in JOINTS:
        children.setdefault(parent, []).append(name)
    offsets = {name: off for name, _, off in JOINTS}
    out = ["HIERARCHY"]

    def block(name: str, depth: int, root: bool) -> None:
        pad = "  " * depth
        out.append(f"{pad}{'ROOT' if root else 'JOINT'} {name}")
        out.append(f"{pad}{{")
        out.append(f"{pad}  OFFSET {' '.join(str(v) for v in offsets[name])}")
        chans = "6 Xposition Yposition Zposition" if root else "3"
        out.append(f"{pad}  CHANNELS {chans} Zrotation Xrotation Yrotation")
        for child in children.get(name, []):
            block(child, depth + 1, False)
        if name not in children:
            out.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 5 0",
                        f"{pad}  }}"])
        out.append(f"{pad}}}")

    for root in children[None]:
        block(root, 0, True)
    num_channels = 3 * len(JOINTS) + 3 * len(children[None])
    out += ["MOTION", f"Frames: {NUM_FRAMES}", "Frame Time: 0.0333333"]
    out += [" ".join(["0"] * num_channels)] * NUM_FRAMES
    return "\n".join(out) + "\n"


@pytest.fixture(scope="module")
def skeleton():
    return parse_bvh(_bvh_text(), "inline.bvh").skeleton


def write(tmp_path, text: str, name: str = "spec.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def edited(old: str, new: str, text: str = BASE) -> str:
    assert text.count(old) == 1, old
    return text.replace(old, new)


def spec_error(tmp_path, text: str) -> SpecError:
    with pytest.raises(SpecError) as info:
        load_spec(write(tmp_path, text))
    return info.value


# --------------------------------------------------------------------------- valid specs

def test_full_spec_types(tmp_path):
    spec = load_spec(write(tmp_path, FULL))
    assert spec.version == 1 and spec.source == str(tmp_path / "spec.yaml")
    assert list(spec.cameras) == ["side", "top", "wide"]

    side = spec.cameras["side"]
    ref = Camera.look_at("side", [300, 100, 0], [0, 100, 0])
    np.testing.assert_allclose(side.world_from_camera, ref.world_from_camera)
    assert (side.width, side.height) == (1920, 1080)  # defaults: resolution, fov_y 40, up +Y
    assert side.fx == pytest.approx(540 / np.tan(np.radians(20)))
    assert (side.cx, side.cy) == (960, 540)
    np.testing.assert_allclose(side.view_direction, [-1, 0, 0], atol=1e-12)

    top = spec.cameras["top"]
    np.testing.assert_array_equal(top.world_from_camera, [[1, 0, 0, 0], [0, 0, 1, 400],
                                                          [0, -1, 0, 0], [0, 0, 0, 1]])
    assert (top.fx, top.fy, top.cx, top.cy, top.width, top.height) == (800, 810, 320, 240,
                                                                         640, 480)
    wide = spec.cameras["wide"]
    ref = Camera.look_at("wide", [0, 100, 500], [0, 100, 0], (0, 1, 0), 60, (1280, 720))
    np.testing.assert_allclose(wide.world_from_camera, ref.world_from_camera)
    assert wide.fy == pytest.approx(ref.fy)

    e0, e1, e2, e3, e4, e5 = spec.edits
    assert (e0.index, e0.camera, e0.frame, e0.path, e0.line) == (0, "side", 10, "edits[0]", 21)
    assert e0.select == Selection("chain", ("LeftShoulder", "LeftHand"))
    assert e0.space == SpaceSpec() and e0.target == TargetSpec() and e0.brush == BrushSpec()
    assert e0.frame_range is None
    assert e0.stroke.dtype == float and e0.stroke.shape == (2, 2)
    np.testing.assert_array_equal(e0.stroke, [[812.0, 400.5], [830.2, 380.0]])

    assert e1.select == Selection("single", ("LeftHand",))
    assert e1.space == SpaceSpec(local="LeftArm", dynamic=0.5)
    assert e1.target == TargetSpec("joint_path", "LeftHand")
    assert e1.frame_range == (0, 20)
    assert e1.brush == BrushSpec("retime", level=3, weight=2.0, radius_px=10.0)
    assert e1.stroke.shape == (3, 2)

    assert e2.select == Selection("average", ("LeftHand", "RightHand"))
    assert e2.space == SpaceSpec(local=None, dynamic=1.0)
    assert e2.target == TargetSpec("average_path")
    assert e2.brush == BrushSpec("smooth", weight=0.5, radius_px=25.0)
    assert e3.select == Selection("relational", ("LeftHand", "RightHand", "LeftFoot"))
    assert e3.target == TargetSpec("relational_line")
    assert e3.brush == BrushSpec("line", level=5)
    assert e4.space == SpaceSpec(local="Spine") and e4.target == TargetSpec("body_line")
    assert e4.brush == BrushSpec()
    assert e5.target == TargetSpec("joint_path", "LeftHand")
    assert e5.brush == BrushSpec("linearize")

    assert spec.settings == Settings(w_pose=0.1, w_sketch=50, w_depth=2, w_constraint=3,
                                     w_root=4, eta_px=300, frames_per_height=10, max_frames=60,
                                     speed_threshold=0.25, profile="cmu",
                                     contact_joints=["LeftFoot"])
    assert spec.lines["cameras.top.intrinsics.fy"] == 12
    assert spec.lines["cameras.top.world_from_camera[1]"] == 9
    assert spec.lines["edits[1].stroke[2]"] == 32
    assert spec.line_of("edits[1].brush.retime.nonexistent") == 31


def test_defaults_and_block_style_lines(tmp_path):
    spec = load_spec(write(tmp_path, BASE))
    assert spec.settings == Settings()
    assert spec.lines["edits[0].stroke"] == 11
    assert spec.lines["edits[0].stroke[1]"] == 13
    assert spec.lines["cameras.side.fov_y"] == 6


def test_empty_edits_is_valid(tmp_path):
    spec = load_spec(write(tmp_path, "sketchimo: 1\ncameras: {}\nedits: []\n"))
    assert spec.edits == [] and spec.cameras == {} and spec.settings == Settings()


def test_yaml_anchors_and_merge_keys(tmp_path):
    text = edited("  side:\n", "  base: &cam\n    position: [1, 2, 3]\n    look_at: [0, 0, 0]\n"
                  "  other:\n    <<: *cam\n    fov_y: 30\n  side:\n")
    spec = load_spec(write(tmp_path, text))
    np.testing.assert_allclose(spec.cameras["other"].position, [1, 2, 3])
    assert spec.lines["cameras.other.fov_y"] == 8


# --------------------------------------------------------------------------- bad specs

BAD_SPECS = {
    # name: (old, new, line, YAML path, message part)
    "missing key": ("    frame: 10\n", "", 8, "edits[0]", "missing required key 'frame'"),
    "unknown key": ("    stroke:\n", "    strok:\n", 11, "edits[0].strok",
                    "unknown key 'strok' (did you mean 'stroke'?)"),
    "unknown camera key": ("    fov_y: 40", "    fov: 40", 6, "cameras.side.fov",
                           "did you mean 'fov_y'?"),
    "wrong type": ("frame: 10", "frame: ten", 9, "edits[0].frame",
                   "expected an integer, got the string 'ten'"),
    "unquoted boolean name": ("[LeftShoulder, LeftHand]", "[yes, LeftHand]", 10,
                              "edits[0].select[0]", "quote it"),
    "one stroke point": ("      - [830.2, 380.0]\n", "", 11, "edits[0].stroke",
                         "needs at least 2 points"),
    "three coordinates": ("[830.2, 380.0]", "[830.2, 380.0, 1]", 13, "edits[0].stroke[1]",
                          "needs exactly 2 coordinates"),
    "nan stroke point": ("[830.2, 380.0]", "[830.2, .nan]", 13, "edits[0].stroke[1]",
                         "not a finite number (.nan)"),
    "inf stroke point": ("[812.0, 400.5]", "[-.inf, 400.5]", 12, "edits[0].stroke[0]",
                         "not a finite number (-.inf)"),
    "look_at equals position": ("look_at: [0, 100, 0]", "look_at: [300, 100, 0]", 5,
                                "cameras.side.look_at", "equals position"),
    "up parallel": ("    fov_y: 40\n", "    fov_y: 40\n    up: [1, 0, 0]\n", 7, "cameras.side.up",
                    "parallel to the view direction"),
    "default up parallel": ("look_at: [0, 100, 0]", "look_at: [300, 0, 0]", 3, "cameras.side",
                            "the default up [0, 1, 0] is parallel"),
    "zero up": ("    fov_y: 40\n", "    fov_y: 40\n    up: [0, 0, 0]\n", 7, "cameras.side.up",
                "zero vector"),
    "fov_y 0": ("fov_y: 40", "fov_y: 0", 6, "cameras.side.fov_y", "must be > 0 and < 180"),
    "fov_y 180": ("fov_y: 40", "fov_y: 180", 6, "cameras.side.fov_y", "must be > 0 and < 180"),
    "undefined camera": ("camera: side", "camera: sied", 8, "edits[0].camera",
                         "unknown camera 'sied' (defined: 'side'; did you mean 'side'?)"),
    "version": ("sketchimo: 1", "sketchimo: 2", 1, "sketchimo", "unsupported format version 2"),
    "missing top-level key": ("sketchimo: 1\n", "", 1, "top level",
                              "missing required key 'sketchimo'"),
    "duplicate key": ("    frame: 10\n", "    frame: 10\n    frame: 11\n", 10, "edits[0]",
                      "duplicate key 'frame' (first on line 9)"),
    "range reversed": ("    frame: 10\n", "    frame: 10\n    range: [20, 5]\n", 10,
                       "edits[0].range", "first frame 20 is after last frame 5"),
    "t_c outside range": ("    frame: 10\n", "    frame: 10\n    range: [11, 20]\n", 10,
                          "edits[0].range", "does not contain the edit's frame 10"),
    "same end joints": ("[LeftShoulder, LeftHand]", "[LeftHand, LeftHand]", 10,
                        "edits[0].select", "lists 'LeftHand' more than once"),
    "joint_path not selected": ("    frame: 10\n",
                                "    frame: 10\n    target: {joint_path: Neck}\n",
                                10, "edits[0].target.joint_path",
                                "'Neck' is not one of the selected joints"),
    "body_line needs chain": ("[LeftShoulder, LeftHand]", "[LeftHand]\n    target: body_line",
                              11, "edits[0].target", "needs a selection of two end joints"),
    "average_path needs average": ("    frame: 10\n",
                                   "    frame: 10\n    target: average_path\n", 10,
                                   "edits[0].target", "{average: [A, B, ...]}"),
    "relational_line needs relational": ("    frame: 10\n",
                                         "    frame: 10\n    target: relational_line\n", 10,
                                         "edits[0].target", "{relational: [A, B, ...]}"),
    "bad enum value": ("    frame: 10\n", "    frame: 10\n    brush: linearise\n", 10,
                       "edits[0].brush", "unknown value 'linearise' (allowed: 'line', "
                       "'linearize', or {line: {level: h}}"),
    "bare option word": ("    frame: 10\n", "    frame: 10\n    brush: retime\n", 10,
                         "edits[0].brush", "'retime' needs a value: write {retime: {weight: w}}"),
    "brush level": ("    frame: 10\n", "    frame: 10\n    brush: {line: {level: 7}}\n", 10,
                    "edits[0].brush.line.level", "7 is out of range: must be >= 1 and <= 6"),
    "retime weight": ("    frame: 10\n", "    frame: 10\n    brush: {retime: {weight: 0}}\n",
                      10, "edits[0].brush.retime.weight", "must be > 0"),
    "two brushes": ("    frame: 10\n", "    frame: 10\n    brush: {line: {}, linearize: {}}\n",
                    10, "edits[0].brush", "give exactly one of"),
    "settings typo": (None, "settings:\n  weights: {pose: 1, skecth: 2}\n", 15,
                      "settings.weights.skecth", "did you mean 'sketch'?"),
    "negative weight": (None, "settings:\n  weights:\n    depth: -1\n", 16,
                        "settings.weights.depth", "-1 is out of range: must be >= 0"),
    "non-orthonormal matrix": ("    position: [300, 100, 0]\n    look_at: [0, 100, 0]\n"
                               "    fov_y: 40\n",
                               "    world_from_camera: [[1, 0, 0, 0], [0, 1, 0, 0],\n"
                               "                        [0, 0, 1.01, 0], [0, 0, 0, 1]]\n"
                               "    intrinsics: {fx: 1, fy: 1, cx: 0, cy: 0}\n"
                               "    resolution: [10, 10]\n", 4, "cameras.side.world_from_camera",
                               "not orthonormal"),
    "reflection matrix": ("    position: [300, 100, 0]\n    look_at: [0, 100, 0]\n"
                          "    fov_y: 40\n",
                          "    world_from_camera: [[1, 0, 0, 0], [0, 1, 0, 0],\n"
                          "                        [0, 0, -1, 0], [0, 0, 0, 1]]\n"
                          "    intrinsics: {fx: 1, fy: 1, cx: 0, cy: 0}\n"
                          "    resolution: [10, 10]\n", 4, "cameras.side.world_from_camera",
                          "determinant -1"),
    "matrix camera without resolution": ("    position: [300, 100, 0]\n    look_at: [0, 100, 0]\n"
                                         "    fov_y: 40\n",
                                         "    world_from_camera: [[1, 0, 0, 0], [0, 1, 0, 0],"
                                         " [0, 0, 1, 0], [0, 0, 0, 1]]\n"
                                         "    intrinsics: {fx: 1, fy: 1, cx: 0, cy: 0}\n", 3,
                                         "cameras.side", "missing required key 'resolution'"),
    "yaml syntax": ("    frame: 10\n", "    frame: [10\n", 10, None, "invalid YAML"),
}


@pytest.mark.parametrize("case", BAD_SPECS, ids=list(BAD_SPECS))
def test_bad_spec_is_one_error_line(tmp_path, case):
    old, new, line, path, part = BAD_SPECS[case]
    text = BASE + new if old is None else edited(old, new)
    err = spec_error(tmp_path, text)
    source = str(tmp_path / "spec.yaml")
    assert err.line == line, err.one_line()
    prefix = f"{source}:{line}: " + (f"{path}: " if path else "")
    assert err.one_line().startswith(prefix), err.one_line()
    assert part in err.one_line()
    assert "\n" not in err.one_line()


def test_empty_edit_list_needs_brackets(tmp_path):
    err = spec_error(tmp_path, "sketchimo: 1\ncameras: {}\nedits:\n")
    assert err.one_line().endswith(":3: edits: expected a list, got nothing (null)")


@pytest.mark.parametrize("content, line, part", [
    (b"", 1, "empty file"),
    (b"# only a comment\n", 1, "empty file"),
    (b"sketchimo: 1\ncameras: {}\nedits: [\xff]\n", 3, "not UTF-8 text (byte 0xff"),
    (b"sketchimo: 1\n  cameras: {}\n", 2, "invalid YAML"),
    (b"- 1\n", 1, "top level: expected a mapping, got a list"),
    (b"a: &x [*x]\n", 1, "alias"),
])
def test_unreadable_file_contents(tmp_path, content, line, part):
    path = tmp_path / "spec.yaml"
    path.write_bytes(content)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert info.value.line == line and part in info.value.one_line()
    assert info.value.one_line().startswith(f"{path}:{line}: ")


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(SpecError, match="no such file"):
        load_spec(tmp_path / "nope.yaml")
    with pytest.raises(SpecError, match="is a directory"):
        load_spec(tmp_path)


def test_parse_spec_accepts_text_and_bom():
    spec = parse_spec("\ufeff" + BASE, "inline")
    assert spec.source == "inline" and spec.edits[0].line == 8


# --------------------------------------------------------------------------- against a clip

def test_valid_spec_fits_clip(skeleton):
    spec = parse_spec(FULL, "full.yaml")
    stroke_warnings = check_spec_against_motion(spec, skeleton, NUM_FRAMES)
    # edits 1-4 draw near the image origin of 640 or 1280 wide images: inside, no warning.
    assert stroke_warnings == []


def motion_error(skeleton, text: str) -> SpecError:
    spec = parse_spec(text, "spec.yaml")
    with pytest.raises(SpecError) as info:
        check_spec_against_motion(spec, skeleton, NUM_FRAMES)
    return info.value


@pytest.mark.parametrize("old, new, expected", [
    ("[LeftShoulder, LeftHand]", "[LeftShoulder, LeftHnad]",
     "spec.yaml:10: edits[0].select[1]: no joint 'LeftHnad' in the skeleton "
     "(did you mean 'LeftHand'?)"),
    ("[LeftShoulder, LeftHand]", "[leftshoulder, LeftHand]",
     "spec.yaml:10: edits[0].select[0]: no joint 'leftshoulder' in the skeleton "
     "(did you mean 'LeftShoulder'?)"),
    ("    frame: 10\n", "    frame: 10\n    space: {local: Spin}\n",
     "spec.yaml:10: edits[0].space.local: no joint 'Spin' in the skeleton "
     "(did you mean 'Spine'?)"),
    ("frame: 10", "frame: 30",
     "spec.yaml:9: edits[0].frame: frame 30 is outside the clip (frames 0..29)"),
    ("    frame: 10\n", "    frame: 10\n    range: [5, 40]\n",
     "spec.yaml:10: edits[0].range: [5, 40] reaches outside the clip (frames 0..29)"),
    ("    frame: 10\n", "    frame: 10\n    space: {local: LeftHand}\n",
     "spec.yaml:10: edits[0].space.local: 'LeftHand' is not an ancestor of 'LeftHand' (its "
     "ancestors, nearest first: 'LeftForeArm', 'LeftArm', 'LeftShoulder', 'Chest', 'Spine', "
     "...)"),
    ("    frame: 10\n", "    frame: 10\n    space: {local: RightShoulder}\n",
     "spec.yaml:10: edits[0].space.local: 'RightShoulder' is not an ancestor of 'LeftHand'"),
    ("[LeftShoulder, LeftHand]", "[Hips]\n    space: {local: Hips}",
     "spec.yaml:11: edits[0].space.local: 'Hips' is not an ancestor of 'Hips'"),
    ("[LeftShoulder, LeftHand]", "{average: [LeftHand, Head]}\n    space: {local: LeftArm}",
     "spec.yaml:11: edits[0].space.local: 'LeftArm' is not an ancestor of 'Head'"),
    ("[LeftShoulder, LeftHand]", "[LeftShoulder, Prop]",
     "spec.yaml:10: edits[0].select: 'LeftShoulder' and 'Prop' are not connected"),
    ("    frame: 10\n", "    frame: 10\n    target: {joint_path: LeftShoulder}\n",
     "spec.yaml:10: edits[0].target.joint_path: 'LeftShoulder' is the chain's top-most joint"),
])
def test_spec_against_clip_errors(skeleton, old, new, expected):
    err = motion_error(skeleton, edited(old, new))
    assert err.one_line().startswith(expected), err.one_line()


def test_local_frame_rules_follow_the_drawn_joints(skeleton):
    # A chain LeftShoulder..LeftHand draws only LeftHand's path: LeftArm is a proper ancestor
    # of it (LeftShoulder itself, the top-most joint, need not be below the frame joint).
    ok = edited("    frame: 10\n", "    frame: 10\n    space: {local: LeftArm}\n")
    assert check_spec_against_motion(parse_spec(ok), skeleton, NUM_FRAMES) == []
    # Hands of both arms: both are drawn, the common Chest is an ancestor of both.
    both = edited("[LeftShoulder, LeftHand]", "[LeftHand, RightHand]\n    space: {local: Chest}")
    assert check_spec_against_motion(parse_spec(both), skeleton, NUM_FRAMES) == []
    # ...but RightShoulder is not an ancestor of LeftHand.
    bad = edited("[LeftShoulder, LeftHand]", "[LeftHand, RightHand]\n"
                 "    space: {local: RightShoulder}")
    with pytest.raises(SpecError, match="'RightShoulder' is not an ancestor of 'LeftHand'"):
        check_spec_against_motion(parse_spec(bad), skeleton, NUM_FRAMES)


def test_first_problem_in_file_order(skeleton):
    text = BASE.replace("cameras:", "settings:\n  contact_joints: [LeftFot]\ncameras:", 1)
    text = text.replace("LeftHand]", "LeftHnd]")
    err = motion_error(skeleton, text)
    assert err.one_line().startswith("spec.yaml:3: settings.contact_joints[0]: no joint "
                                     "'LeftFot' in the skeleton (did you mean 'LeftFoot'?)")


@pytest.mark.parametrize("stroke, warns", [
    ("[[-50, 10], [-10, 500]]", True),             # left of the image
    ("[[100, 2000], [900, 1500], [5, 1081]]", True),  # below it
    ("[[-50, 500], [2000, 520]]", False),          # both ends outside, the segment crosses
    ("[[1920, 1080], [2500, 1200]]", False),       # touches the corner
])
def test_stroke_outside_the_image_warns(skeleton, stroke, warns):
    text = edited("    stroke:\n      - [812.0, 400.5]\n      - [830.2, 380.0]\n",
                  f"    stroke: {stroke}\n")
    warnings = check_spec_against_motion(parse_spec(text), skeleton, NUM_FRAMES)
    expected = ["edits[0].stroke: entirely outside the image of camera 'side' "
                "([0, 1920] x [0, 1080] px)"]
    assert warnings == (expected if warns else [])


# --------------------------------------------------------------------------- the schema file

def test_schema_is_valid_and_documented():
    schema = spec_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$id"].endswith("spec_v1.schema.json")
    defs = schema["$defs"]

    def resolved(sub: dict) -> dict:
        ref = sub.get("$ref", "")
        base = resolved(defs[ref.split("/")[-1]]) if ref else {}
        return {**base, **sub}

    undocumented = []
    for owner, sub in [("(root)", schema)] + list(defs.items()):
        stack = [(owner, sub)]
        while stack:
            where, node = stack.pop()
            for key, prop in node.get("properties", {}).items():
                full = resolved(prop)
                if not full.get("title") or not full.get("description"):
                    undocumented.append(f"{where}.{key}")
                stack.append((f"{where}.{key}", prop))
    assert undocumented == []


def test_schema_has_one_source():
    link = ROOT / "stroke_specs" / "spec_v1.schema.json"
    package_file = ROOT / "sketchimo_cli" / "spec" / "spec_v1.schema.json"
    assert link.is_symlink()
    assert os.readlink(link) == "../sketchimo_cli/spec/spec_v1.schema.json"
    assert json.loads(link.read_text(encoding="utf-8")) == spec_schema()
    assert link.resolve() == package_file.resolve()
