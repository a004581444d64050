"""Skeleton profiles: detection per family, data-derived hinge axes and limits, bad YAML."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sketchimo_cli.errors import InputError
from sketchimo_cli.motion.bvh import parse_bvh, read_bvh
from sketchimo_cli.motion.kinematics import local_rotations
from sketchimo_cli.motion.profiles import (
    axis_share,
    bone_direction,
    builtin_profiles,
    detect_profile,
    displacement_axes,
    fit_hinge_axis,
    limit_violation_deg,
    load_profile,
    swing_twist,
)

from .conftest import SAMPLES, shared_clip

# clip -> (expected profile, knee and elbow joints)
HUMANOIDS = {
    "cmu_01_01.bvh": ("cmu", ["LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"]),
    "mixamo_Walk-In-Circle.bvh": ("mixamo", ["mixamorig7:LeftLeg", "mixamorig7:RightLeg",
                                             "mixamorig7:LeftForeArm",
                                             "mixamorig7:RightForeArm"]),
    "lafan1_push1_subject2.bvh": ("lafan1", ["LeftLeg", "RightLeg", "LeftForeArm",
                                             "RightForeArm"]),
    "bandai_dataset-1_kick_normal_001.bvh": ("bandai", ["LowerLeg_L", "LowerLeg_R",
                                                        "LowerArm_L", "LowerArm_R"]),
    "mocapbank_test_mocapbank.bvh": ("mocapbank", ["LeftKnee", "RightKnee", "LeftElbow",
                                                   "RightElbow"]),
}
SAMPLE_LIMBS = ["LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm"]
# Mixamo knees and forearms carry 10-40 deg of captured twist about the bone (the forearm's is
# pronation, larger than the elbow flexion in this walk): the hinge explains the bending, not
# the twist, which the solver keeps from the original motion.
TWISTED = {"mixamo_Walk-In-Circle.bvh"}


@cache
def _clip(path: str):
    motion = read_bvh(path)
    return motion, local_rotations(motion.skeleton, motion.values)


def _shared(name: str):
    return _clip(str(shared_clip(name)))


def _sample(name: str):
    """A sample motion; they are committed, so a missing one fails the test."""
    return _clip(str(SAMPLES / name))


def test_builtins_listed():
    names = builtin_profiles()
    for name in ("generic", "sketchimo_sample", "cmu", "mixamo", "lafan1", "bandai",
                 "mocapbank"):
        assert name in names


def test_every_builtin_profile_is_valid(arm):
    """detect_profile reads the built-ins' detect rules without the schema check (only the
    chosen one is validated): each must be valid as a whole."""
    from sketchimo_cli.motion.profiles import _builtin_files, read_profile_yaml

    for name, path in _builtin_files().items():
        assert read_profile_yaml(path).data["name"] == name
        assert load_profile(name, arm.skeleton).name == name


@pytest.mark.parametrize("clip", sorted(HUMANOIDS))
def test_detect_shared_humanoids(clip):
    motion, _ = _shared(clip)
    assert detect_profile(motion.skeleton).name == HUMANOIDS[clip][0]


def test_detect_elephant_is_generic():
    motion, _ = _shared("truebones_elephant_idle1.bvh")
    profile = detect_profile(motion.skeleton)
    assert profile.name == "generic"
    dof = profile.dof(0)
    assert dof.kind == "ball" and dof.num_dof == 3 and not dof.limits_deg
    assert dof.rigidity == 1.0


@pytest.mark.parametrize("clip", ["walk.bvh", "wave.bvh", "jump.bvh"])
def test_detect_samples(clip):
    motion, _ = _sample(clip)
    assert detect_profile(motion.skeleton).name == "sketchimo_sample"


def _hinge_shares(motion, rotations, names):
    """(name, swing share, total share) of each joint's observed rotation along its hinge."""
    skeleton = motion.skeleton
    profile = detect_profile(skeleton)
    out = []
    for name in names:
        j = skeleton.index[name]
        dof = profile.dof(j)
        assert dof.kind == "hinge", name
        swing, _ = swing_twist(rotations[:, j], bone_direction(skeleton, j))
        full = Rotation.from_matrix(rotations[:, j]).as_rotvec()
        out.append((name, axis_share(swing, dof.axes[0]), axis_share(full, dof.axes[0])))
    return out


@pytest.mark.parametrize("clip", sorted(HUMANOIDS))
def test_hinge_axes_explain_knee_and_elbow_rotation(clip):
    motion, rotations = _shared(clip)
    for name, swing, total in _hinge_shares(motion, rotations, HUMANOIDS[clip][1]):
        assert swing >= 0.9, (name, swing)
        if clip not in TWISTED:
            assert total >= 0.9, (name, total)


def test_sample_hinges_are_exact():
    motions = [_sample(c) for c in ("walk.bvh", "wave.bvh", "jump.bvh")]
    for motion, rotations in motions:
        for name, swing, total in _hinge_shares(motion, rotations, SAMPLE_LIMBS):
            assert swing >= 0.999 and total >= 0.999, (name, swing, total)


@pytest.mark.parametrize("clip", sorted(HUMANOIDS))
def test_profile_axis_matches_a_fresh_fit(clip):
    """The axis in the YAML is what fit_hinge_axis finds on the clip (within 2 degrees)."""
    motion, rotations = _shared(clip)
    skeleton = motion.skeleton
    profile = detect_profile(skeleton)
    for name in HUMANOIDS[clip][1]:
        j = skeleton.index[name]
        fit = fit_hinge_axis(rotations[:, j], bone_direction(skeleton, j))
        cos = float(np.clip(fit.axis @ profile.dof(j).axes[0], -1, 1))
        assert np.degrees(np.arccos(cos)) < 2.0, (name, fit.axis, profile.dof(j).axes[0])


def _assert_limits_contain(motion, rotations):
    profile = detect_profile(motion.skeleton)
    viol = limit_violation_deg(profile, motion.skeleton, rotations)
    assert viol.shape == (motion.num_frames, len(motion.skeleton))
    limited = [j for j in range(len(motion.skeleton)) if profile.dof(j).limits_deg]
    assert limited
    inside = np.mean(viol[:, limited] <= 1e-6, axis=0)
    bad = {motion.skeleton.names[j]: float(s) for j, s in zip(limited, inside) if s < 0.99}
    assert not bad


@pytest.mark.parametrize("clip", sorted(HUMANOIDS))
def test_limits_contain_observed_frames(clip):
    _assert_limits_contain(*_shared(clip))


@pytest.mark.parametrize("clip", ["walk.bvh", "wave.bvh", "jump.bvh"])
def test_limits_contain_sample_frames(clip):
    _assert_limits_contain(*_sample(clip))


def test_dof_kinds_per_family():
    motion, _ = _shared("mixamo_Walk-In-Circle.bvh")
    profile = detect_profile(motion.skeleton)
    kind = {n: profile.dof(j).kind for j, n in enumerate(motion.skeleton.names)}
    assert kind["mixamorig7:LeftLeg"] == "hinge"
    assert kind["mixamorig7:Neck"] == "two_dof"
    assert kind["mixamorig7:LeftShoulder"] == "two_dof"
    assert kind["mixamorig7:LeftHandIndex2"] == "hinge"
    assert kind["mixamorig7:LeftToe_End"] == "fixed"
    assert kind["mixamorig7:LeftArm"] == "ball"
    neck = profile.dof(motion.skeleton.index["mixamorig7:Neck"])
    bone = bone_direction(motion.skeleton, motion.skeleton.index["mixamorig7:Neck"])
    assert neck.axes.shape == (2, 3)
    assert np.allclose(neck.axes @ neck.axes.T, np.eye(2), atol=1e-9)
    assert np.all(np.abs(neck.axes @ bone) < 0.01)      # twist about the bone is the locked axis
    fixed = profile.dof(motion.skeleton.index["mixamorig7:LeftToe_End"])
    assert fixed.num_dof == 0


# ---------------------------------------------------------------------------------------------
# synthetic skeleton: loader, matching, limits, errors

ARM = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT ns1:LeftArm
\t{
\t\tOFFSET 10 0 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT ns1:LeftForeArm
\t\t{
\t\t\tOFFSET 30 0 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 25 0 0
\t\t\t}
\t\t}
\t}
\tJOINT RightForeArm
\t{
\t\tOFFSET -30 0 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET -25 0 0
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 0 0 0 0 0 0 0 0 0 0 -40 0 0 0
0 0 0 0 0 0 0 0 0 0 0 -170 0 0 0
0 0 0 0 0 0 0 0 0 0 0 20 0 0 0
"""

GOOD = """profile: 1
name: test-arm
joints:
  - match: '(?i)^(left|right)forearm$'
    dof: hinge
    axis: [0, -2, 0]
    limits: {y: [-150, 10]}
    rigidity: 0.5
  - name: ns1:LeftArm
    dof: two_dof
    axes: [[0, 1, 0], [0, 1, 1]]
"""


@pytest.fixture
def arm():
    return parse_bvh(ARM, "arm.bvh")


def _write(tmp_path, text):
    path = tmp_path / "profile.yaml"
    path.write_text(text)
    return path


def test_load_yaml_regex_namespace_and_defaults(tmp_path, arm):
    profile = load_profile(str(_write(tmp_path, GOOD)), arm.skeleton)
    sk = arm.skeleton
    fore = profile.dof(sk.index["ns1:LeftForeArm"])           # regex after namespace strip
    assert fore.kind == "hinge" and np.allclose(fore.axes, [[0, -1, 0]])
    assert fore.limits_deg == {1: (-150.0, 10.0)} and fore.rigidity == 0.5
    assert profile.dof(sk.index["RightForeArm"]).kind == "hinge"
    upper = profile.dof(sk.index["ns1:LeftArm"])              # exact full name
    assert upper.kind == "two_dof"
    assert np.allclose(upper.axes, [[0, 1, 0], [0, 0, 1]])    # orthonormalised
    root = profile.dof(sk.index["Hips"])
    assert root.kind == "ball" and np.allclose(root.axes, np.eye(3)) and root.rigidity == 1.0


def test_limit_violation_degrees(tmp_path, arm):
    profile = load_profile(str(_write(tmp_path, GOOD)), arm.skeleton)
    rots = local_rotations(arm.skeleton, arm.values)
    viol = limit_violation_deg(profile, arm.skeleton, rots)
    j = arm.skeleton.index["ns1:LeftForeArm"]
    # y rotation -40 (inside), -170 (20 beyond -150), +20 (10 beyond +10)
    assert np.allclose(viol[:, j], [0.0, 20.0, 10.0], atol=1e-6)
    assert np.all(viol[:, arm.skeleton.index["Hips"]] == 0)


def test_builtin_by_name_and_unknown(arm):
    assert load_profile("generic", arm.skeleton).joints == {}
    assert load_profile("mixamo", arm.skeleton).name == "mixamo"
    with pytest.raises(InputError, match="no such profile file"):
        load_profile("no-such-profile.yaml", arm.skeleton)


@pytest.mark.parametrize("text, where, line", [
    (GOOD + "    wobble: 3\n", "joints[1].wobble: unknown key", 12),
    (GOOD.replace("dof: hinge", "dof: hinged"), "joints[0].dof: unknown value 'hinged'", 5),
    (GOOD.replace("axis: [0, -2, 0]", "axis: [0, 1]"), "joints[0].axis: needs exactly 3", 6),
    (GOOD.replace("axis: [0, -2, 0]", "axis: [0, a, 1]"),
     "joints[0].axis[1]: expected a number", 6),
    (GOOD.replace("[-150, 10]", "[10, -150]"), "joints[0].limits.y: lo > hi", 7),
    (GOOD.replace("rigidity: 0.5", "rigidity: -1"), "joints[0].rigidity: -1 is out of range", 8),
    (GOOD.replace("'(?i)^(left|right)forearm$'", "'(unclosed'"), "joints[0].match: bad regular",
     4),
    (GOOD.replace("profile: 1", "profile: 2"), "profile: must be 1", 1),
    (GOOD.replace("name: test-arm", "name: test-arm\ncolour: red"), "colour: unknown key", 3),
    (GOOD.replace("[[0, 1, 0], [0, 1, 1]]", "[[0, 1, 0], [0, 2, 0]]"),
     "joints[1].axes: the two axes are parallel", 11),
    (GOOD.replace("  - name: ns1:LeftArm\n", "  - dof: ball\n"), "joints[1]: duplicate key 'dof'",
     10),
    (GOOD.replace("  - name: ns1:LeftArm\n", "  - note: no name\n"),
     "joints[1]: needs exactly one", 9),
    ("profile: 1\nname: x\njoints:\n  - name: [unclosed\n", "invalid YAML", None),
])
def test_bad_yaml_names_field_and_line(tmp_path, arm, text, where, line):
    path = _write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_profile(str(path), arm.skeleton)
    err = info.value
    assert err.source == str(path)
    assert where in err.message
    if line is not None:
        assert err.line == line


def test_displacement_axes_bend_about_the_profile_axis():
    """R @ exp(t * displacement axis) == exp(t * profile axis) @ R for a twisted hinge."""
    motion, _ = _shared("mixamo_Walk-In-Circle.bvh")
    skeleton = motion.skeleton
    j = skeleton.index["mixamorig7:LeftLeg"]
    dof = detect_profile(skeleton).dof(j)
    bone = bone_direction(skeleton, j)
    axis = dof.axes[0]
    assert abs(axis @ bone) < 1e-3
    original = (Rotation.from_rotvec(np.radians(40) * axis)
                * Rotation.from_rotvec(np.radians(25) * bone)).as_matrix()
    moved = displacement_axes(dof, original, bone)
    assert moved.shape == (1, 1, 3)
    bend = Rotation.from_rotvec(np.radians(15) * moved[0, 0]).as_matrix()
    expected = Rotation.from_rotvec(np.radians(15) * axis).as_matrix() @ original
    # exact for an axis normal to the bone; this one is 0.014 deg off normal
    assert np.allclose(original @ bend, expected, atol=1e-4)
    assert not np.allclose(original @ Rotation.from_rotvec(np.radians(15) * axis).as_matrix(),
                           expected, atol=1e-2)        # the untwisted axis would bend wrongly
    ball = detect_profile(skeleton).dof(skeleton.index["mixamorig7:LeftArm"])
    assert np.allclose(displacement_axes(ball, original, bone)[0], np.eye(3))


# ------------------------------------------------- settings.profile: a path beside the spec

def _profile_edit(tmp_path, monkeypatch, profile_at: str, reference: str, stdin: bool = False):
    """Edit wave.bvh with a spec in specs/ whose settings.profile is `reference`, the profile
    file written at `profile_at` (under tmp_path), from the working folder tmp_path/work."""
    import json

    from click.testing import CliRunner

    from sketchimo_cli.cli import main

    from .conftest import ROOT

    specs, work = tmp_path / "specs", tmp_path / "work"
    specs.mkdir()
    work.mkdir()
    text = (ROOT / "stroke_specs" / "examples" / "wave_hand_path.yaml").read_text()
    assert "\nsettings:" not in text
    text += f"settings:\n  profile: {reference}\n"
    (specs / "s.yaml").write_text(text)
    (tmp_path / profile_at).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / profile_at).write_text(GOOD)
    monkeypatch.chdir(work)
    args = ["edit", str(SAMPLES / "wave.bvh"), "-" if stdin else str(specs / "s.yaml"),
            "-o", "e.bvh", "--report", "r.json", "-q"]
    run = CliRunner().invoke(main, args, input=text if stdin else None)
    report = json.loads((work / "r.json").read_text()) if run.exit_code == 0 else None
    return run, report


def test_a_relative_profile_path_is_read_beside_the_spec(tmp_path, monkeypatch):
    """`settings.profile: p.yaml` names the file next to the spec, as a manifest's paths
    start at the manifest's folder; it was read from the working folder ('no such profile
    file' unless the edit ran from the spec's folder)."""
    run, report = _profile_edit(tmp_path, monkeypatch, "specs/limits/p.yaml", "limits/p.yaml")
    assert run.exit_code == 0, run.output
    assert report["profile"] == "test-arm"


@pytest.mark.parametrize("stdin", [False, True])
def test_a_profile_only_in_the_working_folder_is_still_read(tmp_path, monkeypatch, stdin):
    """Where no file of that name lies beside the spec (or the spec comes from stdin), the
    path is read from the working folder, as before."""
    run, report = _profile_edit(tmp_path, monkeypatch, "work/p.yaml", "p.yaml", stdin)
    assert run.exit_code == 0, run.output
    assert report["profile"] == "test-arm"


def test_a_profile_in_neither_place_is_named_beside_the_spec(tmp_path, monkeypatch):
    run, _ = _profile_edit(tmp_path, monkeypatch, "other/p.yaml", "p.yaml")
    assert run.exit_code == 2
    spec = tmp_path / "specs" / "s.yaml"
    assert f"{spec}:" in run.output and "settings.profile: " in run.output
    assert f"'{tmp_path / 'specs' / 'p.yaml'}': no such profile file" in run.output
