"""BVH reader: layouts studios write, and one clear error line for every kind of bad input."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from sketchimo_cli.cli import main
from sketchimo_cli.errors import BVHError
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics

from .conftest import shared_clip_params

TWO_JOINTS = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: .0083333
1 2 3 0 0 0 0 0 0
1 2 3 90 0 0 0 0 0
"""


def axis_matrix(axis: str, degrees: float) -> np.ndarray:
    """A rotation about one axis written out by hand (independent of scipy)."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    if axis == "X":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "Y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_two_joint_chain_positions_by_hand():
    motion = parse_bvh(TWO_JOINTS.encode())
    assert motion.frame_time == pytest.approx(0.0083333)
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [1, 12, 3]])
    # Zrotation 90 on the root turns the spine's +Y offset to -X.
    np.testing.assert_allclose(pos[1], [[1, 2, 3], [-9, 2, 3]], atol=1e-12)


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_each_rotation_order_composes_in_listed_order(order):
    channels = " ".join(f"{a}rotation" for a in order)
    angles = [30.0, -45.0, 60.0]
    text = TWO_JOINTS.replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                              f"CHANNELS 3 {channels}")
    text = text.split("MOTION")[0] + "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 " + \
        " ".join(str(a) for a in angles) + "\n"
    motion = parse_bvh(text.encode())
    _, rot = forward_kinematics(motion.skeleton, motion.values)
    expected = axis_matrix(order[0], angles[0]) @ axis_matrix(order[1], angles[1]) \
        @ axis_matrix(order[2], angles[2])
    np.testing.assert_allclose(rot[0, 1], expected, atol=1e-12)
    assert motion.skeleton.joints[1].rotation_order == order


def test_joints_with_0_3_and_6_channels_and_position_channels_replace_offset():
    text = """HIERARCHY
ROOT Root
{
  OFFSET 5 5 5
  CHANNELS 0
  JOINT Mid
  {
    OFFSET 1 2 3
    CHANNELS 6 Yrotation Xposition Yposition Zposition Xrotation Zrotation
    JOINT Tip
    {
      OFFSET 0 1 0
      CHANNELS 4 Zposition Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0 1 0
      }
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.04
0 10 20 30 0 0 7 0 0 0
"""
    motion = parse_bvh(text.encode())
    sk = motion.skeleton
    assert [len(j.channels) for j in sk.joints] == [0, 6, 4]
    pos, _ = forward_kinematics(sk, motion.values)
    # Root has no channels: it sits at its OFFSET. Mid's position channels replace its OFFSET.
    np.testing.assert_allclose(pos[0, 0], [5, 5, 5])
    np.testing.assert_allclose(pos[0, 1], [15, 25, 35])
    # Tip's Zposition replaces only the Z component; X and Y keep the OFFSET's.
    np.testing.assert_allclose(pos[0, 2], [15, 26, 42])


def test_line_endings_tabs_exponents_and_names():
    body = TWO_JOINTS.replace("Hips", "mixamorig7:Hips.001 L").replace(
        "1 2 3 90 0 0 0 0 0", "1 2 3 9e+01 0 0 2.3e-05 0 0")
    for newline in ("\r\n", "\r", "\n"):
        motion = parse_bvh(body.replace("\n", newline).encode())
        assert motion.skeleton.names[0] == "mixamorig7:Hips.001 L"
        assert motion.values[1, 3] == 90.0 and motion.values[1, 6] == 2.3e-05
        assert motion.source.newline == newline
    lines = body.split("\n")
    mixed = "".join(line + ("\r\n" if k % 2 else "\n") for k, line in enumerate(lines))
    motion = parse_bvh(mixed.encode())
    assert motion.num_frames == 2


def test_several_roots():
    root2 = TWO_JOINTS.split("MOTION")[0].replace("HIERARCHY\n", "").replace("Hips", "Prop") \
        .replace("Spine", "PropTip")
    text = TWO_JOINTS.split("MOTION")[0] + root2 + \
        "MOTION\nFrames: 1\nFrame Time: 0.1\n" + " ".join(["0"] * 18) + "\n"
    motion = parse_bvh(text.encode())
    assert motion.skeleton.roots() == [0, 2]


BAD_INPUTS = {
    "truncated": (TWO_JOINTS[:120], "never closed"),
    "missing MOTION": (TWO_JOINTS.split("MOTION")[0], "missing MOTION"),
    "non-numeric": (TWO_JOINTS.replace("1 2 3 90", "1 2 x 90"), "'x' is not a number"),
    "wrong count": (TWO_JOINTS.replace("1 2 3 90 0 0 0 0 0", "1 2 3 90 0 0 0 0"),
                    "has 8 values, expected 9"),
    "unknown channel": (TWO_JOINTS.replace("Zrotation Xrotation Yrotation\n\t\tEnd",
                                           "Zrot Xrotation Yrotation\n\t\tEnd"),
                        "unknown channel name 'Zrot'"),
    "duplicate names": (TWO_JOINTS.replace("JOINT Spine", "JOINT Hips"),
                        "duplicate joint name 'Hips'"),
    "two-number OFFSET": (TWO_JOINTS.replace("OFFSET 0 10 0", "OFFSET 0 10"),
                          "OFFSET needs 3 numbers, found 2"),
    "NaN": (TWO_JOINTS.replace("1 2 3 90", "1 2 nan 90"), "not a finite number"),
    "inf": (TWO_JOINTS.replace("OFFSET 0 10 0", "OFFSET 0 inf 0"), "not a finite number"),
    "empty": ("", "empty file"),
    "frames mismatch": (TWO_JOINTS.replace("Frames: 2", "Frames: 3"),
                        "Frames: says 3 but there are 2 data lines"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_input_is_one_line_with_file_and_line_exit_2(tmp_path, case):
    text, expected = BAD_INPUTS[case]
    path = tmp_path / "bad.bvh"
    path.write_text(text, newline="")
    out = tmp_path / "out.json"
    result = CliRunner().invoke(main, ["positions", str(path), "-o", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"sketchimo: error: {path}:")
    assert expected in lines[0]
    assert "Traceback" not in result.output
    assert not out.exists()


def test_error_lines_name_the_right_line(tmp_path):
    with pytest.raises(BVHError) as err:
        parse_bvh(TWO_JOINTS.replace("1 2 3 90", "1 2 x 90").encode(), "clip.bvh")
    assert err.value.line == 20
    with pytest.raises(BVHError) as err:
        parse_bvh(TWO_JOINTS.replace("Frames: 2", "Frames: 3").encode(), "clip.bvh")
    assert err.value.line == 17


@pytest.mark.parametrize("kind", ["binary", "directory", "missing"])
def test_unreadable_paths(tmp_path, kind):
    if kind == "binary":
        path = tmp_path / "junk.bvh"
        path.write_bytes(bytes(range(256)) * 4)
    elif kind == "directory":
        path = tmp_path
    else:
        path = tmp_path / "nothere.bvh"
    result = CliRunner().invoke(main, ["info", str(path)])
    assert result.exit_code == 2
    assert result.output.startswith(f"sketchimo: error: {path}")
    assert len(result.output.strip().splitlines()) == 1


def test_lenient_reads_data_lines_and_warns():
    motion = parse_bvh(TWO_JOINTS.replace("Frames: 2", "Frames: 5").encode(), "c.bvh",
                       lenient=True)
    assert motion.num_frames == 2
    assert "Frames: says 5 but there are 2 data lines" in motion.warnings[0]


@pytest.mark.parametrize("clip", shared_clip_params())
def test_shared_clip_loads_and_evaluates(clip):
    motion = read_bvh(clip)
    pos, rot = forward_kinematics(motion.skeleton, motion.values)
    assert pos.shape == (motion.num_frames, len(motion.skeleton), 3)
    assert np.all(np.isfinite(pos))
    # Rotations are proper orthonormal matrices.
    det = np.linalg.det(rot[:: max(1, motion.num_frames // 50)])
    np.testing.assert_allclose(det, 1.0, atol=1e-9)
    assert Rotation.from_matrix(rot[0, 0]).magnitude() >= 0
