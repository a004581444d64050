"""BVH writer: untouched files diff clean, edited rotations stay continuous and exact."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sketchimo_cli.motion.bvh import format_bvh, parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics, local_rotations
from sketchimo_cli.motion.motion import nearest_equivalent_euler

from .conftest import shared_clip_params
from .test_bvh_read import TWO_JOINTS

_BREAK = re.compile(r"\r\n|\r|\n")


def motion_tokens(text: str) -> list[list[str]]:
    body = text.split("MOTION", 1)[1]
    lines = [line for line in _BREAK.split(body) if line.strip()]
    return [line.split() for line in lines]


def reencode_all_rotations(motion):
    """Set every joint's rotation from its own matrices, as an edit would."""
    edited = motion.copy()
    rots = local_rotations(motion.skeleton, motion.values)
    frames = np.arange(motion.num_frames)
    for j, joint in enumerate(motion.skeleton.joints):
        if len(joint.rotation_order) == 3:
            edited.set_rotations(j, frames, Rotation.from_matrix(rots[:, j]))
    return edited


@pytest.mark.parametrize("clip", shared_clip_params())
def test_untouched_round_trip_keeps_every_motion_token(clip):
    original = clip.read_bytes().decode("utf-8", "surrogateescape")
    motion = read_bvh(clip)
    written = format_bvh(motion)
    assert motion_tokens(written) == motion_tokens(original)
    again = parse_bvh(written.encode("utf-8", "surrogateescape"))
    sk, sk2 = motion.skeleton, again.skeleton
    assert sk2.names == sk.names
    assert list(sk2.parents) == list(sk.parents)
    assert [j.channels for j in sk2.joints] == [j.channels for j in sk.joints]
    assert [j.offset_text for j in sk2.joints] == [j.offset_text for j in sk.joints]
    assert [[t for _, t in j.end_sites] for j in sk2.joints] == \
        [[t for _, t in j.end_sites] for j in sk.joints]
    assert again.source.frame_time_text == motion.source.frame_time_text
    assert again.source.newline == motion.source.newline


@pytest.mark.parametrize("clip", shared_clip_params())
def test_reencoded_rotations_agree_and_stay_continuous(clip):
    motion = read_bvh(clip)
    edited = reencode_all_rotations(motion)
    # Force the writer to format every value (not reuse the tokens), then read it back.
    edited.values += 0.0
    edited.source = None
    written = format_bvh(edited)
    back = parse_bvh(written.encode("utf-8", "surrogateescape"))
    assert not any("e" in t.lower() for row in motion_tokens(written)[2:] for t in row)
    height = motion.skeleton.height()
    pos0, _ = forward_kinematics(motion.skeleton, motion.values)
    pos1, _ = forward_kinematics(back.skeleton, back.values)
    assert np.max(np.abs(pos1 - pos0)) <= 1e-6 * height
    for j in range(len(motion.skeleton)):
        cols = motion.skeleton.rotation_columns(j)
        if len(cols) == 3 and back.num_frames > 1:
            # No step over 180 degrees that the input did not have.
            had = np.abs(np.diff(motion.values[:, cols], axis=0)) > 180.0
            steps = np.abs(np.diff(back.values[:, cols], axis=0))
            assert not np.any((steps >= 180.0) & ~had), j


def test_unchanged_values_keep_their_text_and_changed_ones_are_fixed_notation():
    text = TWO_JOINTS.replace("1 2 3 90 0 0 0 0 0", "1 2 3 9e+01 0 0 2.3e-05 0 0")
    motion = parse_bvh(text.encode())
    assert format_bvh(motion) == text
    motion.values[1, 7] = 1.5e-07
    motion.values[1, 8] = -12345.678901234
    out = format_bvh(motion)
    last = out.strip().splitlines()[-1].split()
    assert last[:7] == ["1", "2", "3", "9e+01", "0", "0", "2.3e-05"]
    assert last[7] == "0" and last[8] == "-12345.678901"


def test_nearest_equivalent_euler_avoids_flips_for_every_order():
    rng = np.random.default_rng(3)
    for order in ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "ZXZ"]:
        # A joint spinning through several full turns about its first axis.
        angles = np.stack([np.linspace(0, 1000, 200), 20 + 10 * np.sin(np.linspace(0, 9, 200)),
                           rng.normal(0, 1, 200)], axis=1)
        rots = Rotation.from_euler(order, angles, degrees=True)
        raw = rots.as_euler(order, degrees=True)
        out = [angles[0]]
        for k in range(1, 200):
            out.append(nearest_equivalent_euler(raw[k], out[-1], order[0] == order[2]))
        out = np.array(out)
        assert np.max(np.abs(np.diff(out, axis=0))) < 30
        back = Rotation.from_euler(order, out, degrees=True)
        assert np.max((back.inv() * rots).magnitude()) < 1e-9


GIMBAL_CLIP = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Shoulder
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 5
Frame Time: .0333333
0 0 0 0 0 0 150.1 -89.1 28.3
0 0 0 0 0 0 150.1 -89.1 28.3
0 0 0 0 0 0 86.9 -88.5 91.5
0 0 0 0 0 0 64.3 -88.2 114.1
0 0 0 0 0 0 64.3 -88.2 114.1
"""


def test_set_rotations_at_gimbal_lock_adds_no_euler_step():
    """A shoulder at gimbal lock (ZYX, middle angle -89 degrees; the outer two sweep 60
    degrees a frame, as the LaFAN1 push has it), turned by an edit: near the lock a small
    turn slides the outer angles far, and each frame's triple nearest its own input lands on
    opposite branches (227 -> 43 degrees: a new 184-degree step). The run of frames takes,
    of each frame's two branches, those that make no new step (the same rotations)."""
    motion = parse_bvh(GIMBAL_CLIP.encode())
    before = motion.values.copy()
    frames = np.array([1, 2, 3])
    # The rotations an edit of the LaFAN1 push wrote there (frames 2358-2360).
    edited = Rotation.from_euler("ZYX", [[227.4, -88.0, -49.0], [43.1, -90.9, 135.3],
                                         [241.3, -89.7, -62.9]], degrees=True)
    motion.set_rotations(1, frames, edited)
    after = motion.values[:, 6:9]
    assert not np.any(np.abs(np.diff(after, axis=0)) > 180.0), after
    back = Rotation.from_euler("ZYX", after[1:4], degrees=True)
    assert np.max((back.inv() * edited).magnitude()) < 1e-9
    assert np.array_equal(motion.values[[0, 4]], before[[0, 4]])


def test_set_rotations_unwraps_against_previous_frame():
    motion = parse_bvh(TWO_JOINTS.replace("1 2 3 90 0 0 0 0 0", "1 2 3 179 0 0 0 0 0").encode())
    motion.values[0, 3] = 170.0
    motion.set_rotations(0, np.array([1]), Rotation.from_euler("Z", [[190.0]], degrees=True))
    assert motion.values[1, 3] == pytest.approx(190.0)
