"""Regression diff of two clips: world-position differences, tolerance, comparability."""

from __future__ import annotations

import dataclasses
import json
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sketchimo_cli.errors import InputError
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh, write_bvh
from sketchimo_cli.motion.frames import parse_frame_spec
from sketchimo_cli.motion.kinematics import local_rotations
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.motion.skeleton import POSITION_CHANNELS, Skeleton
from sketchimo_cli.report.diff import (
    FRAMES_OVER_LIMIT,
    NotComparable,
    compare_motions,
    diff_files,
    exit_code,
    format_diff,
    frame_ranges,
)

from .conftest import SAMPLES, shared_clip

WALK = SAMPLES / "walk.bvh"

# Root with positions, one child 1 unit along +X; rotations stay zero, so every world position
# is exact and a root shift of 0.5 gives distances of exactly 0.5.
TINY = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 1 0 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 1 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0
0 0 0 0 0 0 0 0 0
0 0 0 0 0 0 0 0 0
"""


@pytest.fixture(scope="module")
def walk() -> Motion:
    return read_bvh(WALK)


def tiny(frames: int = 3) -> Motion:
    motion = parse_bvh(TINY.encode())
    if frames != motion.num_frames:
        motion = Motion(motion.skeleton, np.zeros((frames, motion.skeleton.num_channels)),
                        motion.frame_time)
    return motion


def joint(result: dict, name: str) -> dict:
    return next(j for j in result["joints"] if j["name"] == name)


def descendants(skeleton: Skeleton, j: int) -> set[int]:
    return {k for k in range(len(skeleton)) if j in skeleton.ancestors(k)}


def reencode(motion: Motion, order: str = "XYZ") -> Motion:
    """The same motion with another channel layout: rotations first, in `order`, then
    positions; the angles recomputed from each joint's rotation matrices."""
    skeleton = motion.skeleton
    rots = local_rotations(skeleton, motion.values)
    joints, columns = [], []
    for j, jt in enumerate(skeleton.joints):
        full = len(jt.rotation_order) == 3
        rot_channels = ([f"{a}rotation" for a in order] if full
                        else [c for c in jt.channels if c.endswith("rotation")])
        pos_map = skeleton.position_columns(j)
        pos_channels = [POSITION_CHANNELS[a] for a in sorted(pos_map)]
        joints.append(dataclasses.replace(jt, channels=rot_channels + pos_channels))
        if full:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # gimbal lock is still the same rotation
                columns.append(Rotation.from_matrix(rots[:, j]).as_euler(order, degrees=True))
        else:
            columns.append(motion.values[:, skeleton.rotation_columns(j)])
        columns.append(motion.values[:, [pos_map[a] for a in sorted(pos_map)]])
    values = np.concatenate(columns, axis=1)
    return Motion(Skeleton(joints), values, motion.frame_time)


# --- identical and edited clips ---------------------------------------------------------------

def test_identical_files_are_within_with_max_zero():
    result = diff_files(WALK, WALK, 0.0)
    assert result["comparable"] and result["within_tolerance"]
    assert result["max"] == 0.0 and result["rms"] == 0.0
    assert result["frames_over"] == [] and result["frames_over_count"] == 0
    assert result["frames_over_ranges"] == ""
    assert all(j["max"] == 0.0 and j["first_over"] is None for j in result["joints"])
    assert result["warnings"] == []
    assert exit_code(result) == 0
    text = format_diff(result)
    assert text.startswith("within tolerance 0: max 0\n")
    assert "identical world positions" in text


def test_rotation_edit_on_frames_10_to_20_shows_in_descendants_only(walk, tmp_path):
    sk = walk.skeleton
    arm = sk.index["LeftArm"]
    edited = walk.copy()
    edited.values[10:21, sk.rotation_columns(arm)[0]] += 20.0
    path = tmp_path / "edited.bvh"
    write_bvh(edited, path)
    tol = 1e-3 * sk.height()

    result = diff_files(WALK, path, tol)

    assert not result["within_tolerance"] and exit_code(result) == 1
    assert result["frames_over"] == list(range(10, 21))
    assert result["frames_over_count"] == 11
    assert result["frames_over_ranges"] == "10-20"
    below = {sk.names[k] for k in descendants(sk, arm)}
    moved = {j["name"] for j in result["joints"]
             if j["name"] in below or j["name"].split(" (End Site")[0] in below}
    assert moved >= {"LeftForeArm", "LeftHand", "LeftHand (End Site)"}
    for j in result["joints"]:
        if j["name"] in moved:
            assert (j["frames_over"], j["first_over"]) == (11, 10), j
            assert 10 <= j["max_frame"] <= 20
        else:
            # Rotating LeftArm moves neither LeftArm itself nor its ancestors nor other limbs:
            # the rest of each frame is read back from the same text tokens, so exactly 0.
            assert j["max"] == 0.0 and j["frames_over"] == 0 and j["first_over"] is None, j
    assert result["worst"]["joint"] in moved and 10 <= result["worst"]["frame"] <= 20
    assert result["joints_over"] == len(moved)

    text = format_diff(result)
    verdict = text.splitlines()[0]
    assert verdict.startswith(f"OVER tolerance {tol:.6g}: max ")
    assert f"at {result['worst']['joint']} frame {result['worst']['frame']}" in verdict
    assert "11 of 300 frames over" in text and ": 10-20" in text
    rows = text.splitlines()[text.splitlines().index("joints over tolerance (3):") + 1:]
    assert len(rows) == 4 and rows[0].split()[:2] == ["joint", "max"]
    assert len({len(r) for r in rows}) == 1  # aligned columns
    assert [r.split("  ")[1].strip() for r in rows[1:]] == sorted(
        moved, key=lambda n: -joint(result, n)["max"])


def test_leaf_rotation_shows_in_its_end_site(walk):
    head = walk.skeleton.index["Head"]
    edited = walk.copy()
    edited.values[5, walk.skeleton.rotation_columns(head)[1]] += 30.0
    result = compare_motions(walk, edited, 1e-6)
    assert [j["name"] for j in result["joints"] if j["frames_over"]] == ["Head (End Site)"]
    # End Site 19 units above the head, turned 30 degrees: a chord of 2 * 19 * sin(15 deg).
    assert result["max"] == pytest.approx(2 * 19 * np.sin(np.radians(15)), rel=1e-9)
    plain = compare_motions(walk, edited, 1e-6, end_sites=False)
    assert plain["within_tolerance"] and "Head (End Site)" not in {
        j["name"] for j in plain["joints"]}


def test_result_is_json_and_deterministic(walk):
    edited = walk.copy()
    edited.values[:, 0] += np.linspace(0, 2, walk.num_frames)
    first = json.dumps(compare_motions(walk, edited, 1.0, "a.bvh", "b.bvh"), sort_keys=True)
    second = json.dumps(compare_motions(walk, edited, 1.0, "a.bvh", "b.bvh"), sort_keys=True)
    assert first == second
    result = json.loads(first)
    assert [j["name"] for j in result["joints"] if not j["end_site"]] == walk.skeleton.names
    assert (result["a"], result["b"], result["frames"]) == ("a.bvh", "b.bvh", 300)
    assert result["height"] == pytest.approx(walk.skeleton.height())
    assert parse_frame_spec(result["frames_over_ranges"], 300).tolist() == result["frames_over"]


# --- tolerance boundary -----------------------------------------------------------------------

def test_distance_exactly_at_tolerance_is_within():
    a, b = tiny(), tiny()
    b.values[1, 0] = 0.5  # every point of frame 1 moves exactly 0.5 along X
    at = compare_motions(a, b, 0.5)
    assert at["max"] == 0.5 and at["within_tolerance"] and at["frames_over"] == []
    below = compare_motions(a, b, np.nextafter(0.5, 0))
    assert not below["within_tolerance"] and below["frames_over"] == [1]
    assert [j["frames_over"] for j in below["joints"]] == [1, 1, 1]
    assert below["worst"] == {"joint": "Hips", "frame": 1, "distance": 0.5}


def test_boundary_at_the_computed_max_of_a_real_edit(walk):
    edited = walk.copy()
    edited.values[40:43, walk.skeleton.rotation_columns(walk.skeleton.index["Spine"])[2]] -= 3
    m = compare_motions(walk, edited, 0.0)["max"]
    assert compare_motions(walk, edited, m)["within_tolerance"]
    over = compare_motions(walk, edited, np.nextafter(m, 0))
    assert not over["within_tolerance"]
    assert over["frames_over_count"] >= 1 and over["worst"]["frame"] in over["frames_over"]


@pytest.mark.parametrize("tol", [-0.1, float("nan"), float("inf"), "x"])
def test_bad_tolerance_is_an_input_error(walk, tol):
    with pytest.raises(InputError, match="--tol"):
        compare_motions(walk, walk, tol)


# --- frames over: ranges and cap --------------------------------------------------------------

def test_frames_over_ranges_and_cap():
    a, b = tiny(1500), tiny(1500)
    b.values[:, 1] = 1.0
    result = compare_motions(a, b, 0.1)
    assert result["frames_over_count"] == 1500
    assert result["frames_over"] == list(range(FRAMES_OVER_LIMIT))
    assert result["frames_over_ranges"] == "0-1499"
    b.values[:, 1] = 0.0
    b.values[[3, 4, 5, 9, 20, 21], 1] = 1.0
    result = compare_motions(a, b, 0.1)
    assert result["frames_over_ranges"] == "3-5,9,20-21"
    assert frame_ranges([]) == "" and frame_ranges([7]) == "7"


# --- comparability ----------------------------------------------------------------------------

def test_other_frame_count_is_not_comparable(walk):
    shorter = Motion(walk.skeleton, walk.values[:-1], walk.frame_time)
    with pytest.raises(NotComparable) as info:
        compare_motions(walk, shorter, 0.1)
    assert info.value.reason == "A has 300 frames, B has 299"
    assert info.value.kind == "frames"
    assert isinstance(info.value, InputError)
    assert info.value.one_line() == "B: not comparable with A: A has 300 frames, B has 299"
    assert info.value.as_dict() == {"comparable": False, "a": "A", "b": "B", "kind": "frames",
                                    "reason": "A has 300 frames, B has 299"}


def test_other_joint_name_is_not_comparable(tmp_path):
    renamed = tmp_path / "renamed.bvh"
    renamed.write_text(WALK.read_text().replace("JOINT LeftHand", "JOINT LeftPalm"))
    with pytest.raises(NotComparable, match="joint 9 is 'LeftHand' in .*walk.bvh, "
                       "'LeftPalm' in .*renamed.bvh") as info:
        diff_files(WALK, renamed, 0.1)
    assert info.value.kind == "joint_names"
    assert info.value.one_line().startswith(f"{renamed}: not comparable with {WALK}: ")


def test_other_joint_count_and_parents_are_not_comparable(walk):
    sk = walk.skeleton
    fewer = Skeleton(sk.joints[:-1])
    cut = Motion(fewer, walk.values[:, :fewer.num_channels], walk.frame_time)
    with pytest.raises(NotComparable, match=r"A has 22 joints, B has 21 \(first extra joint "
                       r"in A: 'RightToeBase', index 21\)"):
        compare_motions(walk, cut, 0.1)

    hand = sk.index["LeftHand"]
    moved = [dataclasses.replace(j, parent=sk.index["LeftArm"]) if i == hand else j
             for i, j in enumerate(sk.joints)]
    other = Motion(Skeleton(moved), walk.values, walk.frame_time)
    with pytest.raises(NotComparable, match="joint 'LeftHand' \\(index 9\\) has parent "
                       "'LeftForeArm' in A, 'LeftArm' in B") as info:
        compare_motions(walk, other, 0.1)
    assert info.value.kind == "parents"


def test_other_end_sites_are_not_comparable_unless_ignored():
    a = tiny()
    b = parse_bvh(TINY.replace("\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n", "").encode())
    with pytest.raises(NotComparable, match="joint 'Spine' \\(index 1\\) has 1 End Site"):
        compare_motions(a, b, 0.1)
    assert compare_motions(a, b, 0.1, end_sites=False)["within_tolerance"]


def test_frame_time_and_layout_differences_are_warnings(walk):
    slower = Motion(walk.skeleton, walk.values, 1 / 30)
    result = compare_motions(walk, slower, 0.0)
    assert result["within_tolerance"]
    assert len(result["warnings"]) == 1 and result["warnings"][0].startswith(
        "frame time differs: A 0.0166667 s (60 fps), B 0.03333333 s (30 fps)")
    assert "warning: frame time differs" in format_diff(result)

    reordered = reencode(walk)
    assert reordered.skeleton.joints[0].channels[:3] == ["Xrotation", "Yrotation", "Zrotation"]
    result = compare_motions(walk, reordered, 1e-9 * walk.skeleton.height())
    assert result["within_tolerance"], result["worst"]
    assert len(result["warnings"]) == 1
    assert result["warnings"][0].startswith("channel layouts differ on 22 joint(s), first 'Hips'")


# --- a real clip ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["mocapbank_test_mocapbank.bvh",
                                  "bandai_dataset-1_kick_normal_001.bvh"])
def test_real_clip_against_itself_reencoded(name, tmp_path):
    clip = shared_clip(name)
    original = read_bvh(clip)
    out = tmp_path / "reencoded.bvh"
    write_bvh(reencode(original, "YXZ"), out)  # 6-decimal fixed notation, other layout
    result = diff_files(clip, out, 1e-5 * original.skeleton.height())
    assert result["comparable"] and result["within_tolerance"], format_diff(result)
    assert 0 < result["max"] and result["frames"] == original.num_frames
    assert any(w.startswith("channel layouts differ") for w in result["warnings"])
    assert format_diff(result).startswith("within tolerance ")
