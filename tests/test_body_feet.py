"""Planted feet under body lines (issue 10, point 5): a limb hanging from a line's inside keeps
its planted foot (the elephant's front legs under a neck line), the toe below a line's drawn
end foot is held by the foot's own turn, and the parts outside the selection keep their world
pose; the report says which contacts were held and how far each drifted."""

from __future__ import annotations

import numpy as np
import pytest

from sketchimo_cli import api
from sketchimo_cli.motion.kinematics import forward_kinematics

from .handdrawn import CASES, available, variant_spec


def _edit(name: str, seed: int, tmp_path):
    text, motion = variant_spec(name, seed=seed, hooks="both")
    spec = tmp_path / f"{name}_{seed}.yaml"
    spec.write_text(text)
    out = api.edit_clip(CASES[name].path, spec)
    sk = motion.skeleton
    before = forward_kinematics(sk, motion.values)
    after = forward_kinematics(sk, out.run.motion.values)
    return out, motion, before, after


def _untouched(sk, plan) -> list[int]:
    """Joints no turned joint of the edit is above (nor the line's joints but its top)."""
    turned = set(plan.moving) | set(plan.target.joints) - {plan.top_joint}
    return [j for j in range(len(sk)) if not any(sk.descends(j, m) for m in turned)]


def _check_contacts(e: dict) -> dict:
    contacts = {c["joint"]: c for c in e["contacts"]}
    assert e["contact_drift"]["of_height"] >= max(c["drift_of_height"] for c in e["contacts"])
    held = {c["joint"] for c in e["contacts"] if c["held"]}
    assert held == {c["joint"] for c in e["held_contacts"]}
    return contacts


@pytest.mark.parametrize("seed", [1, 2])
def test_elephant_neck_line_keeps_the_front_feet_planted(seed, tmp_path):
    """Spine1 -> Head on the elephant: the clavicles hang from the neck, an interior joint of
    the line; the front feet stay planted (held, drift 0.1% of the height where they slid
    1.6% before), the hind legs, pelvis and tail do not move at all."""
    name = "elephant_neck_line"
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    out, motion, before, after = _edit(name, seed, tmp_path)
    e = out.report["edits"][0]
    assert e["status"] == "ok", e["residual_px"]
    contacts = _check_contacts(e)
    for foot in ("Bip01_R_Hand", "Bip01_L_Hand"):
        assert contacts[foot]["held"], contacts[foot]
        assert contacts[foot]["drift_of_height"] <= 0.002, contacts[foot]
    sk = motion.skeleton
    height = sk.height()
    for j in (sk.index["Bip01_R_Hand"], sk.index["Bip01_L_Hand"]):
        assert np.abs(after[0][:, j] - before[0][:, j]).max() <= 0.002 * height
    plan = out.run.plans[0]
    still = _untouched(sk, plan)
    assert {"Bip01_Pelvis", "Bip01_R_Foot", "Bip01_L_Toe0"} <= {sk.names[j] for j in still}
    np.testing.assert_array_equal(after[0][:, still], before[0][:, still])


@pytest.mark.parametrize("seed", [1, 2])
def test_hand_to_foot_line_holds_the_toe_below_its_end_foot(seed, tmp_path):
    """LeftHand -> RightFoot through the hips on the walk: the right toe's contact overlaps
    t_c; the drawn foot turns to keep it planted (held, within 1% of the height: it slid
    4% before); the foot itself is on the line and goes where the stroke puts it. The other
    leg stays put, and the limbs hanging from the spine (head, right arm) keep their world
    orientation, carried within 1% of the height."""
    out, motion, before, after = _edit("walk_hand_foot_line", seed, tmp_path)
    e = out.report["edits"][0]
    # Its design shortened the line on screen by turning the spine in depth, which would
    # carry the head 2% of the height: the hand's end is read longer where the arm alone
    # cannot shorten (test_handdrawn gates its shape), and the head stays within 1% here.
    assert e["status"] in ("ok", "residual_over_limit"), e["residual_px"]
    contacts = _check_contacts(e)
    assert not contacts["RightFoot"]["held"]
    assert contacts["RightToeBase"]["held"]
    assert contacts["RightToeBase"]["drift_of_height"] <= 0.01, contacts["RightToeBase"]
    assert not any("slides" in w for w in out.report["warnings"])
    assert "RightFoot" in e["moving_joints"], "the foot's own turn is reported as a move"
    sk = motion.skeleton
    height = sk.height()
    plan = out.run.plans[0]
    still = _untouched(sk, plan)
    assert {"LeftUpLeg", "LeftFoot", "LeftToeBase"} <= {sk.names[j] for j in still}
    np.testing.assert_array_equal(after[0][:, still], before[0][:, still])
    for name in ("Neck", "Head", "RightArm", "RightHand"):
        j = sk.index[name]
        assert np.abs(after[1][:, j] - before[1][:, j]).max() <= 1e-9, name
        assert np.abs(after[0][:, j] - before[0][:, j]).max() <= 0.01 * height, name
