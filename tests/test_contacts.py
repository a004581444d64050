"""Foot contacts: exact intervals on built motions, plausible steps on real and sample clips."""

from __future__ import annotations

import re
from functools import cache

import numpy as np
import pytest

from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.contacts import (
    Contact,
    clean_runs,
    contact_drift,
    default_effectors,
    detect_contacts,
    estimate_up,
    hysteresis,
)
from sketchimo_cli.motion.frames import true_runs
from sketchimo_cli.motion.kinematics import joint_positions

from .conftest import SAMPLES, shared_clip

FPS = 30


def foot_bvh(root: np.ndarray, scale: float = 1.0, z_up: bool = False,
             frame_time: float = 1.0 / FPS) -> str:
    """A hips / spine / foot skeleton whose root path `root` (F x 3, Y up) drives the foot,
    which hangs 90 units below the hips (so the foot is at the root's x, z and y - 90)."""

    def vec(x, y, z):
        v = np.array([x, y, z], dtype=float) * scale
        if z_up:
            v = np.array([v[0], -v[2], v[1]])      # Y-up (x, y, z) -> Z-up (x, -z, y)
        return " ".join(f"{c:.6f}" for c in v)

    lines = ["HIERARCHY", "ROOT Hips", "{", f"\tOFFSET {vec(0, 0, 0)}",
             "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
             "\tJOINT Spine", "\t{", f"\t\tOFFSET {vec(0, 40, 0)}",
             "\t\tCHANNELS 3 Zrotation Xrotation Yrotation",
             "\t\tEnd Site", "\t\t{", f"\t\t\tOFFSET {vec(0, 40, 0)}", "\t\t}", "\t}",
             "\tJOINT LeftFoot", "\t{", f"\t\tOFFSET {vec(0, -90, 0)}",
             "\t\tCHANNELS 3 Zrotation Xrotation Yrotation",
             "\t\tEnd Site", "\t\t{", f"\t\t\tOFFSET {vec(0, 0, 10)}", "\t\t}", "\t}", "}",
             "MOTION", f"Frames: {len(root)}", f"Frame Time: {frame_time:.7f}"]
    for p in root:
        lines.append(f"{vec(*p)} 0 0 0 0 0 0 0 0 0")
    return "\n".join(lines) + "\n"


def stop_move_stop() -> np.ndarray:
    """Root path: still 0-19, lifted 30 and moving 10/frame on 20-39, still again 40-59."""
    root = np.zeros((60, 3))
    root[:, 1] = 90.0
    root[20:40, 0] = 10.0 * np.arange(1, 21)
    root[20:40, 1] = 120.0
    root[40:, 0] = 210.0
    return root


def intervals(contacts: list[Contact]) -> list[tuple[int, int]]:
    return [(c.first, c.last) for c in contacts]


def test_stop_move_stop_exact_intervals():
    motion = parse_bvh(foot_bvh(stop_move_stop()), "synthetic.bvh")
    contacts = detect_contacts(motion)
    foot = motion.skeleton.index["LeftFoot"]
    assert all(c.joint == foot for c in contacts)
    # Speeds are central differences, so frame 19 (next to the lift at 20) and frame 40 (next
    # to the last moving frame 39) are already fast: the still frames left are 0-18 and 41-59.
    assert intervals(contacts) == [(0, 18), (41, 59)]
    assert np.allclose(contacts[0].position, [0, 0, 0])
    assert np.allclose(contacts[1].position, [210, 0, 0])
    positions = joint_positions(motion.skeleton, motion.values)
    assert contact_drift(contacts, positions) == pytest.approx(0.0, abs=1e-9)


def test_units_and_up_axis_do_not_matter():
    base = intervals(detect_contacts(parse_bvh(foot_bvh(stop_move_stop()), "a.bvh")))
    metres = parse_bvh(foot_bvh(stop_move_stop(), scale=0.01), "m.bvh")
    assert intervals(detect_contacts(metres)) == base
    z_up = parse_bvh(foot_bvh(stop_move_stop(), z_up=True), "z.bvh")
    positions = joint_positions(z_up.skeleton, z_up.values)
    assert np.allclose(estimate_up(positions, default_effectors(z_up.skeleton)), [0, 0, 1])
    assert intervals(detect_contacts(z_up)) == base


def test_hysteresis_keeps_a_creeping_foot_but_does_not_start_on_it():
    size = 170.0                                   # rest extent of foot_bvh's skeleton
    creep = 0.11 * size / FPS                      # per frame: between enter and exit speed
    root = np.zeros((60, 3))
    root[:, 1] = 90.0
    root[20:, 0] = creep * np.arange(1, 41)        # still 0-19, then creeping to the end
    motion = parse_bvh(foot_bvh(root), "creep.bvh")
    assert motion.skeleton.height() == pytest.approx(size)
    assert intervals(detect_contacts(motion)) == [(0, 59)]
    creeping_only = root.copy()
    creeping_only[:, 0] = creep * np.arange(60)
    assert detect_contacts(parse_bvh(foot_bvh(creeping_only), "c.bvh")) == []


def test_jitter_gap_filled_and_pause_in_the_air_ignored():
    root = stop_move_stop()
    root[10, 0] += 5.0               # one-frame jerk while planted: frames 9 and 11 read fast
    root[28:30, 0] = root[27, 0]     # the lifted foot pauses in the air: slow but high
    motion = parse_bvh(foot_bvh(root), "jitter.bvh")
    assert intervals(detect_contacts(motion)) == [(0, 18), (41, 59)]


@pytest.mark.parametrize("down, expected", [(4, []), (5, [(31, 33)])])
def test_short_touch_dropped(down, expected):
    """The moving foot touches down, still, on frames 30..30+down-1: only the inner frames
    are slow (central differences), and fewer than 3 (0.1 s at 30 fps) are dropped."""
    root = stop_move_stop()
    root[30:30 + down, 0] = root[30, 0]
    root[30:30 + down, 1] = 90.0
    motion = parse_bvh(foot_bvh(root), "touch.bvh")
    assert intervals(detect_contacts(motion)) == [(0, 18)] + expected + [(41, 59)]


def test_run_helpers():
    mask = np.array([1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 1, 0, 1], dtype=bool)
    assert true_runs(mask) == [(0, 1), (3, 5), (9, 10), (12, 12)]
    # 1-frame gaps filled, the 3-frame gap kept; then runs shorter than the minimum dropped
    assert clean_runs(mask, max_gap=1, min_len=3) == [(0, 5), (9, 12)]
    assert clean_runs(mask, max_gap=1, min_len=5) == [(0, 5)]
    assert clean_runs(mask, max_gap=0, min_len=3) == [(3, 5)]
    assert clean_runs(mask, max_gap=3, min_len=3) == [(0, 12)]
    enter = np.array([0, 1, 0, 0, 0, 0, 1], dtype=bool)
    stay = np.array([1, 1, 1, 1, 0, 1, 1], dtype=bool)
    assert hysteresis(enter, stay).tolist() == [False, True, True, True, False, False, True]


def test_effector_names_option():
    motion = parse_bvh(foot_bvh(stop_move_stop()), "synthetic.bvh")
    assert [motion.skeleton.names[j] for j in default_effectors(motion.skeleton)] == ["LeftFoot"]
    # the spine end never comes near the floor: no contact
    assert detect_contacts(motion, effectors=["Spine"]) == []
    with pytest.raises(KeyError):
        detect_contacts(motion, effectors=["NoSuchJoint"])


def test_default_effectors_per_family():
    expected = {
        "cmu_01_01.bvh": ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"],
        "mixamo_Walk-In-Circle.bvh": ["mixamorig7:LeftFoot", "mixamorig7:LeftToe_End",
                                      "mixamorig7:RightFoot", "mixamorig7:RightToe_End"],
        "lafan1_push1_subject2.bvh": ["LeftFoot", "LeftToe", "RightFoot", "RightToe"],
        "bandai_dataset-1_kick_normal_001.bvh": ["Foot_L", "Toes_L", "Foot_R", "Toes_R"],
        "mocapbank_test_mocapbank.bvh": ["LeftAnkle", "RightAnkle"],
        "truebones_elephant_idle1.bvh": ["Bip01_R_Foot", "Bip01_R_Toe0", "Bip01_L_Foot",
                                         "Bip01_L_Toe0"],
    }
    for clip, names in expected.items():
        motion, _, _ = _shared(clip)
        assert [motion.skeleton.names[j] for j in default_effectors(motion.skeleton)] == names


# ---------------------------------------------------------------------------------------------
# real and sample clips


@cache
def _clip(path: str):
    motion = read_bvh(path)
    positions = joint_positions(motion.skeleton, motion.values)
    return motion, positions, detect_contacts(motion, positions=positions)


def _shared(name: str):
    return _clip(str(shared_clip(name)))


def _sample(name: str):
    """A sample motion; they are committed, so a missing one fails the test."""
    return _clip(str(SAMPLES / name))


def _feet(motion, contacts) -> dict[str, np.ndarray]:
    """Per side ('L'/'R'), the frames where any of that foot's effectors is in contact."""
    masks = {"L": np.zeros(motion.num_frames, bool), "R": np.zeros(motion.num_frames, bool)}
    for c in contacts:
        name = motion.skeleton.names[c.joint].rsplit(":", 1)[-1]
        side = "L" if re.search(r"(?i)^left|_l_|_l$|^l", name) else "R"
        masks[side][c.first:c.last + 1] = True
    return masks


def _gait(motion, contacts):
    """(steps per foot, alternation share, double-support share, flights of >= 0.1 s)."""
    feet = _feet(motion, contacts)
    steps = {side: len(true_runs(mask)) for side, mask in feet.items()}
    starts = sorted((a, side) for side, mask in feet.items() for a, _ in true_runs(mask))
    alternation = float(np.mean([x[1] != y[1] for x, y in zip(starts, starts[1:])]))
    double = float(np.mean(feet["L"] & feet["R"]))
    air = true_runs(~(feet["L"] | feet["R"]))
    flights = sum(1 for a, b in air if (b - a + 1) * motion.frame_time >= 0.1)
    return steps, alternation, double, flights


@pytest.mark.parametrize("clip", ["cmu_01_01.bvh", "mixamo_Walk-In-Circle.bvh",
                                  "lafan1_push1_subject2.bvh",
                                  "bandai_dataset-1_kick_normal_001.bvh",
                                  "mocapbank_test_mocapbank.bvh",
                                  "truebones_elephant_idle1.bvh"])
def test_shared_clips_are_y_up(clip):
    motion, positions, _ = _shared(clip)
    assert np.allclose(estimate_up(positions, default_effectors(motion.skeleton)), [0, 1, 0])


def test_mixamo_walk_alternates():
    motion, positions, contacts = _shared("mixamo_Walk-In-Circle.bvh")
    steps, alternation, _, flights = _gait(motion, contacts)
    assert steps == {"L": 10, "R": 11}          # 12.5 s of walking, about 0.85 steps/s/foot
    assert alternation == 1.0 and flights == 0
    assert contact_drift(contacts, positions) < 0.02 * motion.skeleton.height()


def test_lafan1_push_alternates():
    motion, positions, contacts = _shared("lafan1_push1_subject2.bvh")
    steps, alternation, _, _ = _gait(motion, contacts)
    assert all(55 <= n <= 85 for n in steps.values()), steps     # 102 s of stepping
    assert alternation >= 0.85
    assert contact_drift(contacts, positions) < 0.03 * motion.skeleton.height()


def test_cmu_01_01_jumps_land_on_both_feet():
    """CMU 01_01 is 'playground: forward jumps': both feet take off and land together."""
    motion, positions, contacts = _shared("cmu_01_01.bvh")
    steps, _, double, flights = _gait(motion, contacts)
    assert all(12 <= n <= 20 for n in steps.values()), steps
    assert double >= 0.5 and 8 <= flights <= 14
    assert contact_drift(contacts, positions) < 0.03 * motion.skeleton.height()


def test_elephant_idle_stands_still():
    motion, _, contacts = _shared("truebones_elephant_idle1.bvh")
    # Hind feet and toes by name, front feet (named hands) as leaf joints on the floor.
    names = {motion.skeleton.names[c.joint] for c in contacts}
    assert {"Bip01_L_Hand", "Bip01_R_Hand", "Bip01_L_Foot", "Bip01_R_Foot"} <= names
    assert len(contacts) == 6
    assert all((c.first, c.last) == (0, motion.num_frames - 1) for c in contacts)


def test_sample_walk_matches_planted_frames():
    motion, positions, contacts = _sample("walk.bvh")
    steps, alternation, _, flights = _gait(motion, contacts)
    assert steps == {"L": 5, "R": 5} and alternation == 1.0 and flights == 0
    assert contact_drift(contacts, positions) < 0.005 * motion.skeleton.height()
    # the generator holds each ball of the foot exactly still while planted: all those frames
    # are found (the contact may run a frame or two into the roll-off)
    for name in ("LeftToeBase", "RightToeBase"):
        j = motion.skeleton.index[name]
        speed = np.linalg.norm(np.gradient(positions[:, j], axis=0), axis=1)   # per frame
        low = positions[:, j, 1] - positions[:, j, 1].min() < 1e-3
        still = (speed < 1e-3) & low
        assert still.sum() >= 100
        found = np.zeros(motion.num_frames, bool)
        for c in contacts:
            if c.joint == j:
                found[c.first:c.last + 1] = True
        assert np.all(found[still])
        assert found.sum() <= still.sum() + 4 * steps["L"]


def test_sample_wave_both_feet_planted_throughout():
    motion, _, contacts = _sample("wave.bvh")
    assert all((c.first, c.last) == (0, motion.num_frames - 1) for c in contacts)
    assert len(contacts) == 4
