"""Sketch layer (paper Sec. 4, 5, 6.1) against numbers worked out by hand.

Every expected value below is derived on paper from the BVH offsets, 90-degree rotations and
cameras on an axis; none is produced by the code under test. Conventions used in the derivations:

* FK: a joint's world position is its parent's position plus the parent's world rotation applied
  to its OFFSET; `Zrotation Xrotation Yrotation` composes as Rz Rx Ry. By hand:
  Rz(90) (x, y, z) = (-y, x, z), Rx(90) (x, y, z) = (x, -z, y), Ry(90) (x, y, z) = (z, y, -x).
* Camera: x = cx + f X / d, y = cy - f Y / d, d = depth along the view direction, with X, Y the
  point's coordinates along the camera's right and up axes. Unless a test says otherwise the
  cameras are 200 x 100 px with fov_y = 90, so f = 50 / tan(45 deg) = 50, cx = 100, cy = 50.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sketchimo_cli.motion.bvh import parse_bvh
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.motion.skeleton import Joint, Skeleton
from sketchimo_cli.sketch.bounds import speed_based_range, view_dependent_range
from sketchimo_cli.sketch.matching import (
    arc_parameters,
    choose_target,
    correspond,
    match_cost,
    sample_at,
)
from sketchimo_cli.sketch.plan import plan_edit, plan_to_dict
from sketchimo_cli.sketch.selection import (
    chain_between,
    chain_top,
    drawn_joints,
    moving_joints,
)
from sketchimo_cli.sketch.spaces import build_space
from sketchimo_cli.spec.camera import Camera
from sketchimo_cli.spec.model import BrushSpec, EditSpec, Selection, Settings, SpaceSpec, TargetSpec
from sketchimo_cli.targets import offered_targets

EXACT = 1e-9
SQRT2 = math.sqrt(2.0)

# Root -> Upper -> Lower, each bone 2 long along +Y. Rest: (0,0,0), (0,2,0), (0,4,0).
CHAIN = """HIERARCHY
ROOT Root
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Upper
\t{
\t\tOFFSET 0 2 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT Lower
\t\t{
\t\t\tOFFSET 0 2 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 1 0
\t\t\t}
\t\t}
\t}
}
MOTION
Frames: 1
Frame Time: 0.04
0 0 0 0 0 0 0 0 0 0 0 0
"""


def _arm(side: str, sign: str) -> str:
    return f"""\t\tJOINT {side}Shoulder
\t\t{{
\t\t\tOFFSET {sign}2 0 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tJOINT {side}Elbow
\t\t\t{{
\t\t\t\tOFFSET {sign}3 0 0
\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\tJOINT {side}Hand
\t\t\t\t{{
\t\t\t\t\tOFFSET {sign}3 0 0
\t\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\t\tEnd Site
\t\t\t\t\t{{
\t\t\t\t\t\tOFFSET {sign}1 0 0
\t\t\t\t\t}}
\t\t\t\t}}
\t\t\t}}
\t\t}}
"""


# Hips(0) -> Chest(1) at +10 Y; LeftShoulder(2) LeftElbow(3) LeftHand(4) along +X at 2, 5, 8;
# RightShoulder(5) RightElbow(6) RightHand(7) along -X. Rest: LeftHand (8, 10, 0).
HUMANOID = (
    "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Chest\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
    + _arm("Left", "")
    + _arm("Right", "-")
    + "\t}\n}\nMOTION\nFrames: 1\nFrame Time: 0.04\n"
    + " ".join(["0"] * 27)
    + "\n"
)

HIPS, CHEST, L_SHOULDER, L_ELBOW, L_HAND, R_SHOULDER, R_ELBOW, R_HAND = range(8)


def skeleton_of(bvh: str) -> Skeleton:
    return parse_bvh(bvh.encode()).skeleton


def animate(bvh: str, frames: int, channels: dict[tuple[str, str], list[float]]) -> Motion:
    """A clip of `frames` frames, all channels 0 except the (joint, channel) sequences given."""
    sk = skeleton_of(bvh)
    values = np.zeros((frames, sk.num_channels))
    for (name, channel), seq in channels.items():
        j = sk.index[name]
        values[:, sk.channel_columns(j)[sk.joints[j].channels.index(channel)]] = seq
    return Motion(sk, values, 0.04)


def cam(position, target, up=(0.0, 1.0, 0.0)) -> Camera:
    return Camera.look_at("cam", position, target, up=up, fov_y=90.0, resolution=(200, 100))


def exact_camera(distance: float) -> Camera:
    """A camera at (0, 0, distance) looking down -Z with f = 50 exactly (no tan rounding)."""
    world_from_camera = np.eye(4)
    world_from_camera[2, 3] = distance
    return Camera("exact", world_from_camera, 50.0, 50.0, 100.0, 50.0, 200, 100)


def edit(select: Selection, stroke, frame: int, frame_range=None, space=None,
         target=None) -> EditSpec:
    return EditSpec(index=0, camera="cam", frame=frame, select=select,
                    space=space or SpaceSpec(), target=target or TargetSpec(),
                    frame_range=frame_range, brush=BrushSpec(),
                    stroke=np.asarray(stroke, dtype=float), path="edits[0]")


# --------------------------------------------------------------------------------------------
# Camera: pixels and depths (Sec. 6.1: "first two components screen coordinates, third depth")
# --------------------------------------------------------------------------------------------


def test_look_at_intrinsics_and_axes_by_hand():
    """fx = fy = (h/2)/tan(fov/2), principal point at the image centre; a camera on +X looking
    at the origin has view direction -X and screen-right -Z (forward x up = (-X) x Y = -Z)."""
    c = Camera.look_at("c", (10, 0, 0), (0, 0, 0), fov_y=60.0, resolution=(201, 100))
    assert c.fx == pytest.approx(50.0 * math.sqrt(3.0), abs=EXACT)  # 50 / tan(30 deg)
    assert c.fy == pytest.approx(50.0 * math.sqrt(3.0), abs=EXACT)
    assert (c.cx, c.cy) == (100.5, 50.0)
    np.testing.assert_allclose(c.view_direction, [-1, 0, 0], atol=EXACT)
    np.testing.assert_allclose(c.x_axis, [0, 0, -1], atol=EXACT)
    np.testing.assert_allclose(c.world_from_camera[:3, 1], [0, 1, 0], atol=EXACT)
    np.testing.assert_allclose(c.camera_from_world @ c.world_from_camera, np.eye(4), atol=EXACT)


def test_look_at_rejects_undefined_views():
    """A camera looking at its own position, or along its up vector, has no frame."""
    with pytest.raises(ValueError, match="undefined"):
        Camera.look_at("c", (1, 2, 3), (1, 2, 3))
    with pytest.raises(ValueError, match="parallel"):
        Camera.look_at("c", (0, 10, 0), (0, 0, 0))


def test_three_joint_chain_world_positions_by_hand():
    """FK of the chain: Root at its position channels (2,0,0); root Rz(90) turns Upper's
    (0,2,0) into (-2,0,0) so Upper is at the origin; Upper Rx(90) turns Lower's (0,2,0) into
    (0,0,2), which Rz(90) leaves alone, so Lower is at (0,0,2)."""
    motion = animate(CHAIN, 1, {("Root", "Xposition"): [2], ("Root", "Zrotation"): [90],
                                ("Upper", "Xrotation"): [90]})
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    np.testing.assert_allclose(pos[0], [[2, 0, 0], [0, 0, 0], [0, 0, 2]], atol=EXACT)


@pytest.mark.parametrize(
    "position, target, up, pixels, depths",
    [
        # On +X at height 5: d = 10 - x, X = -z, Y = y - 5.
        ((10, 5, 0), (0, 5, 0), (0, 1, 0),
         [[100, 50 + 50 * 5 / 8], [100, 75], [90, 75]], [8, 10, 10]),
        # Above, looking down with screen-up = world -Z: d = 10 - y, X = x, Y = -z.
        ((0, 10, 0), (0, 0, 0), (0, 0, -1),
         [[110, 50], [100, 50], [100, 60]], [10, 10, 10]),
        # On +Z (the usual front view): d = 10 - z, X = x, Y = y.
        ((0, 0, 10), (0, 0, 0), (0, 1, 0),
         [[100 + 50 * 2 / 10, 50], [100, 50], [100, 50]], [10, 10, 8]),
    ],
    ids=["from-plus-x", "from-above", "from-front"],
)
def test_chain_pixels_and_depths_by_hand(position, target, up, pixels, depths):
    """The chain's joints (2,0,0), (0,0,0), (0,0,2) project to the hand-derived pixels (origin
    top-left, y down) and depths, to 1e-9."""
    motion = animate(CHAIN, 1, {("Root", "Xposition"): [2], ("Root", "Zrotation"): [90],
                                ("Upper", "Xrotation"): [90]})
    pos, _ = forward_kinematics(motion.skeleton, motion.values)
    camera = cam(position, target, up)
    px, depth = camera.project(pos[0])
    np.testing.assert_allclose(px, pixels, rtol=0, atol=EXACT)
    np.testing.assert_allclose(depth, depths, rtol=0, atol=EXACT)
    np.testing.assert_allclose(camera.depth(pos[0]), depths, rtol=0, atol=EXACT)


# --------------------------------------------------------------------------------------------
# Targets and selection (Sec. 4)
# --------------------------------------------------------------------------------------------


def test_chain_between_is_the_tree_path_in_selection_order():
    """The body line is the shortest tree path, from the first selected joint to the second."""
    sk = skeleton_of(HUMANOID)
    assert chain_between(sk, L_SHOULDER, L_HAND) == [L_SHOULDER, L_ELBOW, L_HAND]
    assert chain_between(sk, L_HAND, L_SHOULDER) == [L_HAND, L_ELBOW, L_SHOULDER]
    assert chain_between(sk, L_HAND, R_HAND) == [
        L_HAND, L_ELBOW, L_SHOULDER, CHEST, R_SHOULDER, R_ELBOW, R_HAND]
    assert chain_between(sk, HIPS, L_ELBOW) == [HIPS, CHEST, L_SHOULDER, L_ELBOW]
    assert chain_between(sk, L_ELBOW, L_ELBOW) == [L_ELBOW]


def test_lowest_common_ancestor_and_separate_roots():  # Skeleton.common_ancestor
    """LCA of the two hands is the Chest, of a joint and its descendant the joint itself; two
    separate roots have none, and chain_between says they are not connected."""
    sk = skeleton_of(HUMANOID)
    assert sk.common_ancestor(L_HAND, R_HAND) == CHEST
    assert sk.common_ancestor(L_SHOULDER, L_HAND) == L_SHOULDER
    assert sk.common_ancestor(R_ELBOW, HIPS) == HIPS
    two = Skeleton([Joint("A", -1, np.zeros(3), []), Joint("B", -1, np.zeros(3), [])])
    assert two.common_ancestor(0, 1) is None
    with pytest.raises(ValueError, match="not connected"):
        chain_between(two, 0, 1)


def test_shoulder_to_hand_offers_body_line_and_hand_path():
    """[LeftShoulder, LeftHand]: one body line and the path of the chain's leaf, LeftHand; the
    shoulder is the top-most joint (positionally fixed) and draws no path (Fig. 3 left)."""
    sk = skeleton_of(HUMANOID)
    for order in [("LeftShoulder", "LeftHand"), ("LeftHand", "LeftShoulder")]:
        sel = Selection("chain", order)
        targets = offered_targets(sk, sel)
        line = chain_between(sk, sk.index[order[0]], sk.index[order[1]])
        assert [(t.kind, t.joints) for t in targets] == [
            ("body_line", tuple(line)), ("joint_path", (L_HAND,))]
        assert chain_top(sk, sel) == L_SHOULDER
        assert drawn_joints(sk, sel) == [L_HAND]
        assert moving_joints(sk, sel) == [L_SHOULDER, L_ELBOW]


def test_two_hands_offer_body_line_and_both_paths():
    """[LeftHand, RightHand]: the body line through the Chest and both hands' paths (Fig. 3
    right); the Chest is the top-most joint and its rotation is free (it swings both arms), the
    hands' own rotations are not (they do not move the hands' positions)."""
    sk = skeleton_of(HUMANOID)
    sel = Selection("chain", ("LeftHand", "RightHand"))
    assert [(t.kind, t.joints) for t in offered_targets(sk, sel)] == [
        ("body_line", (L_HAND, L_ELBOW, L_SHOULDER, CHEST, R_SHOULDER, R_ELBOW, R_HAND)),
        ("joint_path", (L_HAND,)),
        ("joint_path", (R_HAND,)),
    ]
    assert chain_top(sk, sel) == CHEST
    assert drawn_joints(sk, sel) == [L_HAND, R_HAND]
    moving = moving_joints(sk, sel)
    assert moving == [CHEST, L_SHOULDER, L_ELBOW, R_SHOULDER, R_ELBOW]
    assert L_HAND not in moving and R_HAND not in moving and HIPS not in moving


def test_single_joint_offers_its_own_path_under_fk_control_of_its_parent():
    """A single joint offers just its path; its parent is the fixed top (FK control) and the
    parent's rotation is the only one that moves it."""
    sk = skeleton_of(HUMANOID)
    sel = Selection("single", ("LeftElbow",))
    assert [(t.kind, t.joints) for t in offered_targets(sk, sel)] == [
        ("joint_path", (L_ELBOW,))]
    assert chain_top(sk, sel) == L_SHOULDER
    assert moving_joints(sk, sel) == [L_SHOULDER]
    root = Selection("single", ("Hips",))
    assert chain_top(sk, root) == HIPS  # a root has no parent to hold


# --------------------------------------------------------------------------------------------
# Sketch spaces (Sec. 5.1, Eq. 4-8)
# --------------------------------------------------------------------------------------------

# Three frames of the humanoid with the left arm straight, whose world motion is:
#   f0: rest.                 LeftShoulder (2,10,0), LeftHand (8,10,0).
#   f1: Hips at (1,0,0), LeftShoulder Rz(90).
#       Chest (1,10,0), LeftShoulder (3,10,0), LeftHand (3,10,0) + Rz90 (6,0,0) = (3,16,0).
#   f2: Hips at (0,0,4), Chest Ry(90), LeftShoulder Rz(90).
#       Chest (0,10,4), LeftShoulder (0,10,4) + Ry90 (2,0,0) = (0,10,2),
#       LeftHand (0,10,2) + Ry90 Rz90 (6,0,0) = (0,10,2) + (0,6,0) = (0,16,2).
SWING = {
    ("Hips", "Xposition"): [0, 1, 0],
    ("Hips", "Zposition"): [0, 0, 4],
    ("Chest", "Yrotation"): [0, 0, 90],
    ("LeftShoulder", "Zrotation"): [0, 90, 90],
}
SWING_HAND = [[8, 10, 0], [3, 16, 0], [0, 16, 2]]


def swing():
    motion = animate(HUMANOID, 3, SWING)
    pos, rot = forward_kinematics(motion.skeleton, motion.values)
    return motion, pos, rot


def test_swing_world_positions_by_hand():
    """The world FK the local-space cases start from (see SWING)."""
    _, pos, _ = swing()
    np.testing.assert_allclose(pos[:, L_HAND], SWING_HAND, atol=EXACT)
    np.testing.assert_allclose(pos[:, L_SHOULDER], [[2, 10, 0], [3, 10, 0], [0, 10, 2]],
                               atol=EXACT)


def test_global_space_and_root_frame_joint_show_world_points():
    """Eq. 4: the global space is the world; a root as frame joint has no parent to freeze, so
    it is the global space too. Without a warp factor the warp is zero."""
    motion, pos, rot = swing()
    camera = cam((0, 5, 20), (0, 5, 0))
    for frame_joint in (None, HIPS):
        space = build_space(motion.skeleton, pos, rot, camera, 1, frame_joint, 0.0)
        assert space.parent_joint is None
        np.testing.assert_array_equal(space.warp, np.zeros((3, 3)))
        shown = space.shown_joint(pos, rot, L_HAND, [0, 1, 2])
        np.testing.assert_allclose(shown, SWING_HAND, atol=EXACT)


def test_local_point_equals_global_point_at_current_frame():
    """Eq. 5 at t = t_c: M_k(t_c) composed with the chain below k at t_c is plain FK, for every
    frame joint k, every joint j and every t_c."""
    motion, pos, rot = swing()
    camera = cam((0, 5, 20), (0, 5, 0))
    for k in range(8):
        for t_c in range(3):
            space = build_space(motion.skeleton, pos, rot, camera, t_c, k, 0.0)
            for j in range(8):
                shown = space.shown_joint(pos, rot, j, [t_c])
                np.testing.assert_allclose(shown[0], pos[t_c, j], atol=EXACT)


def test_local_path_is_fixed_when_only_the_frozen_parent_moves():
    """Frame joint LeftElbow: its parent LeftShoulder is frozen at t_c. The shoulder (and the
    root and chest above it) move and turn 90 degrees between frames while the elbow and hand
    are still, so the hand's local path is a single fixed point: M_k(t_c) applied to the
    elbow-local offset. t_c = 0: (2,10,0) + (6,0,0) = (8,10,0); t_c = 1: (3,10,0) +
    Rz90 (6,0,0) = (3,16,0) -- the hand's world point at t_c, every frame."""
    motion, pos, rot = swing()
    camera = cam((0, 5, 20), (0, 5, 0))
    for t_c, expected, frozen_r, frozen_p in [
        (0, [8, 10, 0], np.eye(3), [2, 10, 0]),
        (1, [3, 16, 0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], [3, 10, 0]),
    ]:
        space = build_space(motion.skeleton, pos, rot, camera, t_c, L_ELBOW, 0.0)
        assert space.parent_joint == L_SHOULDER
        np.testing.assert_allclose(space.frozen_rotation, frozen_r, atol=EXACT)
        np.testing.assert_allclose(space.frozen_position, frozen_p, atol=EXACT)
        shown = space.shown_joint(pos, rot, L_HAND, [0, 1, 2])
        np.testing.assert_allclose(shown, [expected] * 3, atol=EXACT)


def test_local_space_animates_the_frame_joint_itself():
    """Frame joint LeftShoulder: only the Chest is frozen; the shoulder's own rotation stays in
    the path while the root translation and chest turn are removed. t_c = 0 (Chest frozen at
    (0,10,0), identity): hand relative to the chest is (8,0,0), (2,6,0), and at f2
    Ry(-90) ((0,16,2) - (0,10,4)) = Ry(-90) (0,6,-2) = (2,6,0); so the path is
    (8,10,0), (2,16,0), (2,16,0). t_c = 2 (Chest frozen at (0,10,4), Ry90): Ry90 of those
    offsets plus (0,10,4) = (0,10,-4), (0,16,2), (0,16,2)."""
    motion, pos, rot = swing()
    camera = cam((0, 5, 20), (0, 5, 0))
    space = build_space(motion.skeleton, pos, rot, camera, 0, L_SHOULDER, 0.0)
    assert space.parent_joint == CHEST
    np.testing.assert_allclose(space.shown_joint(pos, rot, L_HAND, [0, 1, 2]),
                               [[8, 10, 0], [2, 16, 0], [2, 16, 0]], atol=EXACT)
    space = build_space(motion.skeleton, pos, rot, camera, 2, L_SHOULDER, 0.0)
    np.testing.assert_allclose(space.shown_joint(pos, rot, L_HAND, [0, 1, 2]),
                               [[0, 10, -4], [0, 16, 2], [0, 16, 2]], atol=EXACT)


def test_warp_is_zero_at_current_frame_and_spreads_a_static_joint_evenly():
    """Eq. 7-8 on a still pose (no root motion): alpha w(t) = alpha (t - t_c) x_camera, zero at
    t_c, so consecutive warped points differ by exactly alpha x_camera. Camera on +Z at height 5
    (x_camera = +X, d = 20): the hand (8,10,0) with alpha 0.5, t_c = 2 is shown at x = 7 .. 9
    and projects to x = 100 + 2.5 X = 117.5, 118.75, .., 122.5 px, y = 50 - 2.5 * 5 = 37.5."""
    motion = animate(HUMANOID, 5, {})
    pos, rot = forward_kinematics(motion.skeleton, motion.values)
    camera = cam((0, 5, 20), (0, 5, 0))
    space = build_space(motion.skeleton, pos, rot, camera, 2, None, 0.5)
    np.testing.assert_array_equal(space.warp[2], [0, 0, 0])
    np.testing.assert_allclose(space.warp, [[-1, 0, 0], [-0.5, 0, 0], [0, 0, 0], [0.5, 0, 0],
                                            [1, 0, 0]], atol=EXACT)
    shown = space.shown_joint(pos, rot, L_HAND, np.arange(5))
    np.testing.assert_allclose(np.diff(shown, axis=0), [[0.5, 0, 0]] * 4, atol=EXACT)
    px, depth = camera.project(shown)
    np.testing.assert_allclose(px, [[117.5, 37.5], [118.75, 37.5], [120, 37.5],
                                    [121.25, 37.5], [122.5, 37.5]], atol=EXACT)
    np.testing.assert_allclose(depth, [20] * 5, atol=EXACT)


def test_warp_plane_term_cancels_root_motion_along_view_direction():
    """Eq. 8, first term: -((s0(t) - s0(t_c)) . n) n with n = -Z. Root at (0,0,2), (0,0,0),
    (1,2,-5), t_c = 1. alpha = 1: w = (-1,0,-2), 0, (1,0,5) (the second part (t - t_c) X adds
    -1 / +1 in x), so the shown root (-1,0,0), (0,0,0), (2,2,0) stays at depth 20 and keeps
    its motion across the view (y = 2). alpha = 0.5 applies half of both terms."""
    motion = animate(HUMANOID, 3, {("Hips", "Xposition"): [0, 0, 1],
                                   ("Hips", "Yposition"): [0, 0, 2],
                                   ("Hips", "Zposition"): [2, 0, -5]})
    pos, rot = forward_kinematics(motion.skeleton, motion.values)
    camera = cam((0, 5, 20), (0, 5, 0))
    space = build_space(motion.skeleton, pos, rot, camera, 1, None, 1.0)
    np.testing.assert_allclose(space.warp, [[-1, 0, -2], [0, 0, 0], [1, 0, 5]], atol=EXACT)
    root = space.shown_joint(pos, rot, HIPS, [0, 1, 2])
    np.testing.assert_allclose(root, [[-1, 0, 0], [0, 0, 0], [2, 2, 0]], atol=EXACT)
    np.testing.assert_allclose(camera.depth(root), [20, 20, 20], atol=EXACT)
    hand = space.shown_joint(pos, rot, L_HAND, [0, 1, 2])  # world (8,10,2), (8,10,0), (9,12,-5)
    np.testing.assert_allclose(hand, [[7, 10, 0], [8, 10, 0], [10, 12, 0]], atol=EXACT)
    half = build_space(motion.skeleton, pos, rot, camera, 1, None, 0.5)
    np.testing.assert_allclose(half.shown_joint(pos, rot, HIPS, [0, 1, 2]),
                               [[-0.5, 0, 1], [0, 0, 0], [1.5, 2, -2.5]], atol=EXACT)


def test_warp_with_a_diagonal_camera():
    """Camera at (10,0,10) looking at the origin: n = (-1,0,-1)/sqrt2, x_camera = (1,0,-1)/sqrt2.
    The root walks 3 units per frame straight along n and rises 1 per frame; with alpha = 1 and
    t_c = 0 the plane term removes the walk exactly, leaving s0(t) = t x_camera + (0, t, 0):
    constant depth 10 sqrt2 and a step of exactly x_camera + (0,1,0) per frame."""
    t = np.arange(4.0)
    motion = animate(HUMANOID, 4, {("Hips", "Xposition"): -3 * t / SQRT2,
                                   ("Hips", "Yposition"): t,
                                   ("Hips", "Zposition"): -3 * t / SQRT2})
    pos, rot = forward_kinematics(motion.skeleton, motion.values)
    camera = cam((10, 0, 10), (0, 0, 0))
    np.testing.assert_allclose(camera.view_direction, [-1 / SQRT2, 0, -1 / SQRT2], atol=EXACT)
    np.testing.assert_allclose(camera.x_axis, [1 / SQRT2, 0, -1 / SQRT2], atol=EXACT)
    space = build_space(motion.skeleton, pos, rot, camera, 0, None, 1.0)
    root = space.shown_joint(pos, rot, HIPS, np.arange(4))
    np.testing.assert_allclose(root, np.stack([t / SQRT2, t, -t / SQRT2], axis=1), atol=EXACT)
    np.testing.assert_allclose(camera.depth(root), [10 * SQRT2] * 4, atol=EXACT)


# --------------------------------------------------------------------------------------------
# Editing range (Sec. 5.2, Eq. 9-10; Eq. 24)
# --------------------------------------------------------------------------------------------


def static_centroids(frames: int) -> np.ndarray:
    return np.zeros((frames, 3))


def test_range_grows_with_camera_distance():
    """f(d) = frames_per_height d / height and m, n < f. Still centroid at the origin (no
    travel), height 10, 5 frames per height: at D = 10, f = 5 so m = n = 4; at D = 20, f = 10
    so m = n = 9."""
    c = static_centroids(41)
    assert view_dependent_range(c, exact_camera(10), 20, 10.0, 400.0, 5.0, 120) == (16, 24)
    assert view_dependent_range(c, exact_camera(20), 20, 10.0, 400.0, 5.0, 120) == (11, 29)
    # f = 1 * 10 / 4 = 2.5: the largest whole m below it is 2.
    assert view_dependent_range(c, exact_camera(10), 20, 4.0, 400.0, 1.0, 120) == (18, 22)


def test_range_uses_the_centroid_depth_at_the_current_frame():
    """f takes the depth of s(t_c) only: a centroid receding along the optical axis (no screen
    travel) at depth 10 + 0.5 (20 - t) is 10 deep at t_c = 20 (f = 5, four frames a side),
    though 20 deep at frame 0."""
    z = 0.5 * (np.arange(41.0) - 20)
    c = np.stack([np.zeros(41), np.zeros(41), z], axis=1)
    assert view_dependent_range(c, exact_camera(10), 20, 10.0, 400.0, 5.0, 120) == (16, 24)


def test_travel_bound_cuts_the_range_each_side():
    """Eq. 10's screen budget: the screen travel from t_c to the range end stays below eta.
    The centroid moves along X by 0.5 per frame before t_c and 0.25 after; at D = 10 that is
    2.5 px and 1.25 px per frame (x = 100 + 5 X). With eta = 5: one frame back (2.5 < 5, 5.0 is
    not < 5) and three forward (3.75 < 5). At D = 20 the steps halve: three back, seven
    forward (7 * 0.625 = 4.375 < 5, 8 * 0.625 = 5)."""
    t = np.arange(21.0) - 10
    x = np.where(t < 0, 0.5 * t, 0.25 * t)
    c = np.stack([x, np.zeros(21), np.zeros(21)], axis=1)
    assert view_dependent_range(c, exact_camera(10), 10, 1.0, 5.0, 100.0, 120) == (9, 13)
    assert view_dependent_range(c, exact_camera(20), 10, 1.0, 5.0, 100.0, 120) == (7, 17)


def test_range_is_clipped_to_the_clip_ends():
    """However large f, the range stops at frame 0 and at the last frame."""
    c = static_centroids(10)
    assert view_dependent_range(c, exact_camera(10), 2, 1.0, 400.0, 100.0, 120) == (0, 9)


def test_range_behind_the_camera_is_the_current_frame_only():
    """A centroid at negative depth gives f = 0: no frame besides t_c."""
    c = static_centroids(10) + [0, 0, 20]
    assert view_dependent_range(c, exact_camera(10), 5, 1.0, 400.0, 100.0, 120) == (5, 5)


def test_range_is_clipped_to_max_frames_per_side():
    """max_frames caps the frames per side: 3 means t_c - 3 .. t_c + 3 when f (here 1000)
    and the clip allow more, the same cap speed_based_range applies."""
    c = static_centroids(41)
    assert view_dependent_range(c, exact_camera(10), 20, 1.0, 400.0, 100.0, 3) == (17, 23)
    assert speed_based_range(np.ones(41), 20, 0.5, 3) == (17, 23)


def test_range_cap_and_f_bound_agree_on_count_below_max_frames():
    """max_frames well above f leaves the f bound alone (f = 5 -> 4 frames per side)."""
    c = static_centroids(41)
    assert view_dependent_range(c, exact_camera(10), 20, 10.0, 400.0, 5.0, 6) == (16, 24)


def test_speed_based_range_ends_at_first_slow_frame():
    """Eq. 24: outwards from t_c until the speed drops below nu; that slow frame ends the range
    (or the clip ends first); max_frames caps each side."""
    speed = np.array([1, 1, 0.2, 1, 1, 1, 1, 1, 0.1])
    assert speed_based_range(speed, 5, 0.5, 10) == (2, 8)
    assert speed_based_range(speed, 5, 0.5, 2) == (3, 7)
    assert speed_based_range(np.array([0, 1, 1, 1, 0, 1, 1]), 2, 0.5, 10) == (0, 4)


def test_plan_range_grows_with_camera_distance():
    """plan_edit without an explicit range uses Eq. 9-10 on the pose centroid. The still
    humanoid's centroid is (0, 70/8, 0) = (0, 8.75, 0) and its height is 18 (x from -9 to 9
    with the end sites); with 15 frames per height a camera 18 away gives f = 15 (14 frames
    each side) and one 36 away f = 30 (29 frames each side)."""
    motion = animate(HUMANOID, 100, {})
    assert motion.skeleton.height() == 18.0
    sel = Selection("chain", ("LeftShoulder", "LeftHand"))
    for distance, expected in [(18, (36, 64)), (36, (21, 79))]:
        camera = cam((0, 8.75, distance), (0, 8.75, 0))
        plan = plan_edit(motion, edit(sel, [[0, 0], [10, 0]], 50), camera, Settings())
        assert plan.frame_range == expected
        np.testing.assert_array_equal(plan.candidates[1].frames,
                                      np.arange(expected[0], expected[1] + 1))


# --------------------------------------------------------------------------------------------
# Target choice (Eq. 11) and correspondence (Sec. 6.1)
# --------------------------------------------------------------------------------------------


def test_match_cost_by_hand_both_directions():
    """Eq. 11: norm over five arc-length samples. Target (0,0)-(40,0) samples x = 0,10,..,40.
    A stroke 3 px below costs sqrt(5 * 9) = sqrt(45) forwards; drawn right-to-left it costs
    sqrt(40^2+20^2+0+20^2+40^2 + 45) = sqrt(4045) forwards and sqrt(45) reversed."""
    target = np.array([[0, 0], [40, 0]])
    assert match_cost(target, np.array([[0, 3], [40, 3]])) == (pytest.approx(math.sqrt(45)),
                                                              False)
    cost, reverse = match_cost(target, np.array([[40, 3], [0, 3]]))
    assert reverse is True
    assert cost == pytest.approx(math.sqrt(45), abs=EXACT)


def test_match_cost_samples_by_arc_length_not_by_index():
    """A stroke along the target with unevenly spaced points still samples at x = 0,10,..,40:
    cost 0 (by point index it would not be)."""
    target = np.array([[0, 0], [40, 0]])
    cost, reverse = match_cost(target, np.array([[0, 0], [1, 0], [2, 0], [40, 0]]))
    assert (cost, reverse) == (pytest.approx(0.0, abs=EXACT), False)
    np.testing.assert_allclose(arc_parameters(np.array([[0, 0], [30, 0], [30, 10]])),
                               [0, 0.75, 1], atol=EXACT)
    np.testing.assert_allclose(sample_at(np.array([[0, 0], [30, 0], [30, 10]]),
                                         np.array([0, 0.25, 0.5, 0.75, 1])),
                               [[0, 0], [10, 0], [20, 0], [30, 0], [30, 10]], atol=EXACT)


def test_choose_target_lowest_cost_and_ties_to_the_nearer():
    """The lowest cost wins; candidates within tie_px of it go to the smallest depth; equal
    depths keep the first offered."""
    assert choose_target([3.0, 9.0], [10.0, 1.0], 1.0) == 0
    assert choose_target([5.0, 5.0], [10.0, 8.0], 1.0) == 1
    assert choose_target([3.0, 3.5, 4.5], [9.0, 5.0, 1.0], 1.0) == 1  # 4.5 is not a tie
    assert choose_target([2.0, 2.0], [7.0, 7.0], 1.0) == 0


# The chain Root-Upper-Lower standing upright while the root slides along X from -2 to 2;
# front camera at (0,0,10): every joint is at depth 10 and projects to (100 + 5x, 50 - 5y).
# Body line at t_c = 2: (100,50), (100,40), (100,30). Lower's path: (90,30), (95,30), .., (110,30).
SLIDE = {("Root", "Xposition"): [-2, -1, 0, 1, 2]}
SLIDE_PATH_PX = [[90, 30], [95, 30], [100, 30], [105, 30], [110, 30]]


def slide_plan(stroke, target=None):
    motion = animate(CHAIN, 5, SLIDE)
    sel = Selection("chain", ("Root", "Lower"))
    return plan_edit(motion, edit(sel, stroke, 2, (0, 4), target=target),
                     cam((0, 0, 10), (0, 0, 0)), Settings())


def test_stroke_along_the_path_picks_the_path():
    """Stroke (90,32) -> (110,32), 2 px off Lower's path. Path cost sqrt(5 * 4) = sqrt(20).
    Body line samples (100,50), (100,45), .., (100,30) against stroke samples (90,32), (95,32),
    .., (110,32): 100+324 + 25+169 + 0+64 + 25+9 + 100+4 = 820 either way, so sqrt(820)."""
    plan = slide_plan([[90, 32], [110, 32]])
    body, path = plan.candidates
    assert (body.kind, body.joints) == ("body_line", (0, 1, 2))
    assert (path.kind, path.joints) == ("joint_path", (2,))
    np.testing.assert_allclose(body.px, [[100, 50], [100, 40], [100, 30]], atol=EXACT)
    np.testing.assert_allclose(path.px, SLIDE_PATH_PX, atol=EXACT)
    np.testing.assert_allclose(path.depths, [10] * 5, atol=EXACT)
    np.testing.assert_array_equal(path.frames, [0, 1, 2, 3, 4])
    assert body.cost == pytest.approx(math.sqrt(820), abs=EXACT)
    assert path.cost == pytest.approx(math.sqrt(20), abs=EXACT)
    assert plan.chosen == 1 and path.reverse is False
    np.testing.assert_allclose(plan.stroke_targets,
                               [[90, 32], [95, 32], [100, 32], [105, 32], [110, 32]],
                               atol=EXACT)


def test_reversed_stroke_picks_the_same_target_reversed():
    """The same stroke drawn right-to-left: same pick, reverse = True, and each path vertex
    still gets the stroke point at its own place (frame 0 -> (90,32))."""
    plan = slide_plan([[110, 32], [90, 32]])
    assert plan.chosen == 1
    assert plan.target.reverse is True
    assert plan.target.cost == pytest.approx(math.sqrt(20), abs=EXACT)
    np.testing.assert_allclose(plan.stroke_targets,
                               [[90, 32], [95, 32], [100, 32], [105, 32], [110, 32]],
                               atol=EXACT)


def test_stroke_along_the_body_line_picks_the_body_line():
    """Stroke (101,50) -> (101,30), 1 px right of the body line: cost sqrt(5). Against the path
    (90,30) .. (110,30) the samples differ by (-11,-20), (-6,-15), (-1,-10), (4,-5), (9,0):
    sqrt(1005) (the same reversed). Drawn downwards it is the same pick, reversed. The 3 body
    vertices (params 0, 0.5, 1) get (101,50), (101,40), (101,30)."""
    for stroke, reverse in [([[101, 50], [101, 30]], False), ([[101, 30], [101, 50]], True)]:
        plan = slide_plan(stroke)
        assert plan.chosen == 0
        assert plan.target.reverse is reverse
        assert plan.candidates[0].cost == pytest.approx(math.sqrt(5), abs=EXACT)
        assert plan.candidates[1].cost == pytest.approx(math.sqrt(1005), abs=EXACT)
        np.testing.assert_allclose(plan.stroke_targets, [[101, 50], [101, 40], [101, 30]],
                                   atol=EXACT)


def test_explicit_target_overrides_the_cost():
    """target: joint_path forces the path even for a stroke drawn along the body line; an
    unoffered kind is an error naming what is offered."""
    plan = slide_plan([[101, 50], [101, 30]], TargetSpec("joint_path", "Lower"))
    assert plan.chosen == 1
    with pytest.raises(ValueError, match="body_line, joint_path"):
        slide_plan([[101, 50], [101, 30]], TargetSpec("average_path"))


def test_identical_projections_tie_to_the_nearer_target():
    """Camera on the X axis at chest height: the whole arm line lies on the view ray, so the
    body line and both hand paths all project to the single pixel (100,50) and any stroke
    costs them the same. The root slides toward the camera (x = 0, 1, 2). From +X (20,10,0):
    mean depths are left path (12+11+10)/3 = 11, body line at t_c = 1 (x = 9,6,3,1,-1,-4,-7)
    133/7 = 19, right path (28+27+26)/3 = 27 -> the left hand's path. From -X the right
    hand's path is nearer (mean depth 13 against 29 and 21)."""
    motion = animate(HUMANOID, 3, {("Hips", "Xposition"): [0, 1, 2]})
    sel = Selection("chain", ("LeftHand", "RightHand"))
    for camera_x, chosen, means in [(20, 1, [19, 11, 27]), (-20, 2, [21, 29, 13])]:
        camera = cam((camera_x, 10, 0), (0, 10, 0))
        plan = plan_edit(motion, edit(sel, [[0, 0], [50, 20]], 1, (0, 2)), camera, Settings())
        for c in plan.candidates:
            np.testing.assert_allclose(c.px, [[100, 50]] * len(c.px), atol=EXACT)
        assert len({c.cost for c in plan.candidates}) == 1
        np.testing.assert_allclose([np.mean(c.depths) for c in plan.candidates], means,
                                   atol=EXACT)
        assert plan.chosen == chosen


def test_correspondence_by_target_arc_length_unequal_edges():
    """Sec. 6.1: target (0,0), (30,0), (30,10) has edges 30 and 10, so its vertices sit at
    parameters 0, 0.75, 1; on the straight stroke (100,200) -> (180,200) those are (100,200),
    (160,200), (180,200). Reversed, the stroke is walked backwards: (180,200), (120,200),
    (100,200). Uneven stroke point spacing does not matter (arc length)."""
    target = np.array([[0, 0], [30, 0], [30, 10]])
    stroke = np.array([[100, 200], [180, 200]])
    np.testing.assert_allclose(correspond(target, stroke, False),
                               [[100, 200], [160, 200], [180, 200]], atol=EXACT)
    np.testing.assert_allclose(correspond(target, stroke, True),
                               [[180, 200], [120, 200], [100, 200]], atol=EXACT)
    uneven = np.array([[100, 200], [110, 200], [111, 200], [180, 200]])
    np.testing.assert_allclose(correspond(target, uneven, False),
                               [[100, 200], [160, 200], [180, 200]], atol=EXACT)


# --------------------------------------------------------------------------------------------
# The plan as `sketchimo space` writes it
# --------------------------------------------------------------------------------------------


def test_plan_to_dict_local_dynamic_space():
    """A local+dynamic plan names its frame joint, warp factor, range, chosen target and the
    correspondence (frame, stroke point, depth per vertex). Swing clip without its root move in
    depth (so the plane term of the warp is zero), frame joint LeftElbow, t_c = 1,
    alpha = 0.5, front camera at (0,5,20): the hand's local point is (3,16,0) every
    frame and the warp adds 0.5 (t - 1) along +X, so the path is x = 2.5, 3, 3.5 at y = 16,
    depth 20: pixels 100 + 2.5 x = 106.25, 107.5, 108.75 and y = 50 - 2.5 * 11 = 22.5."""
    motion = animate(HUMANOID, 3, {**SWING, ("Hips", "Zposition"): [0, 0, 0]})
    sel = Selection("chain", ("LeftShoulder", "LeftHand"))
    spec = edit(sel, [[106, 22], [109, 22]], 1, (0, 2), space=SpaceSpec("LeftElbow", 0.5))
    camera = cam((0, 5, 20), (0, 5, 0))
    plan = plan_edit(motion, spec, camera, Settings())
    out = plan_to_dict(plan, motion.skeleton, motion.frame_time)
    assert out["space"] == {"kind": "local+dynamic", "frame_joint": "LeftElbow", "dynamic": 0.5}
    assert out["range"] == [0, 2]
    assert out["top_joint"] == "LeftShoulder"
    assert out["chosen"] == 1
    path = out["candidates"][1]
    assert path["kind"] == "joint_path" and path["joints"] == ["LeftHand"]
    np.testing.assert_allclose(path["points_px"], [[106.25, 22.5], [107.5, 22.5],
                                                   [108.75, 22.5]], atol=EXACT)
    np.testing.assert_allclose(path["depths"], [20, 20, 20], atol=EXACT)
    assert [c["frame"] for c in out["correspondence"]] == [0, 1, 2]
    np.testing.assert_allclose([c["stroke_px"] for c in out["correspondence"]],
                               [[106, 22], [107.5, 22], [109, 22]], atol=EXACT)
    assert out["warnings"] == []


def _places_one_by_one(stroke, points, expected, window=0.1):
    """stroke_places point by point: the per-point loop the vectorised pass replaced."""
    from sketchimo_cli.sketch.matching import (
        PLACE_SPACING_PX,
        PLACE_TIE_PX,
        arc_parameters,
        densify,
    )

    dense = densify(np.asarray(stroke, dtype=float), PLACE_SPACING_PX)
    u = arc_parameters(dense)
    out = np.empty(len(points))
    for i, (p, e) in enumerate(zip(np.asarray(points, dtype=float), expected)):
        lo, hi = np.searchsorted(u, [e - window, e + window])
        lo, hi = max(int(lo) - 1, 0), min(int(hi) + 1, len(u))
        seg_a, seg_b = dense[lo:hi - 1], dense[lo + 1:hi]
        if len(seg_a) == 0:
            out[i] = float(np.clip(e, 0.0, 1.0))
            continue
        d = seg_b - seg_a
        t = np.clip(np.einsum("ij,ij->i", p - seg_a, d)
                    / np.maximum(np.einsum("ij,ij->i", d, d), 1e-24), 0.0, 1.0)
        near = np.linalg.norm(seg_a + t[:, None] * d - p, axis=1)
        at = u[lo:hi - 1] + t * (u[lo + 1:hi] - u[lo:hi - 1])
        padded = np.concatenate([[np.inf], near, [np.inf]])
        local = (near <= padded[:-2]) & (near <= padded[2:])
        tied = local & (near <= near.min() + PLACE_TIE_PX)
        out[i] = float(at[tied][np.argmin(np.abs(at[tied] - e))])
    return out


@pytest.mark.parametrize("seed", range(8))
def test_stroke_places_all_at_once_equal_one_by_one(seed):
    """The timing figure's places, all points in one pass, are the per-point search's
    exactly (loops, hairpins, windows past the stroke's ends, far points)."""
    from sketchimo_cli.sketch.matching import stroke_places

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 80))
    stroke = np.cumsum(rng.normal(size=(n, 2)) * rng.uniform(1.0, 40.0), axis=0)
    if seed % 2:
        stroke = np.concatenate([stroke, stroke[::-1] + [0.0, 4.0]])   # a hairpin
    m = int(rng.integers(1, 400))
    points = stroke[rng.integers(0, len(stroke), m)] + rng.normal(size=(m, 2)) * 3.0
    expected = rng.uniform(-0.2, 1.2, m)
    for window in (0.02, 0.1, 0.5):
        np.testing.assert_array_equal(stroke_places(stroke, points, expected, window),
                                      _places_one_by_one(stroke, points, expected, window))
