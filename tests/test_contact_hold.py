"""Which contacts an edit holds, and how (issue 10 point 5): those overlapping the edit's
range, fully on their frames, the hold easing out of and into each contact, a foot in flight
free to move with the body. Seeded reachable root paths on the sample jump (a higher jump:
the hips raised by a bump over the flight, or over take-off, flight and landing). And what
held feet do to depth (point 4): a sparse root stroke drawn from above, whose chords the
planted feet cannot follow at the hips' height, is never a silent pass."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.bvh import read_bvh
from sketchimo_cli.motion.contacts import Contact
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.solve.problem import SWING_BLEND_S, hold_weights, overlapping
from sketchimo_cli.spec.camera import Camera

from .conftest import shared_clip
from .handdrawn import CASES, Case, clean_spec, figures, hand_drawn

JUMP_FLIGHT = Case("jump.bvh", {"frame": 94, "select": ["Hips"], "range": [80, 107]},
                   shift_of_height=0.04)      # the sample jump's toes leave at 76, land at 109
JUMP_WHOLE = Case("jump.bvh", {"frame": 94, "select": ["Hips"], "range": [56, 130]},
                  shift_of_height=0.04)
LEGS = {"LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
        "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"}


def _run(monkeypatch, tmp_path, name: str, case: Case, drawn: bool):
    monkeypatch.setitem(CASES, name, case)
    draft, motion = clean_spec(name)
    if drawn:
        clean = np.asarray(draft["edits"][0]["stroke"])
        draft["edits"][0]["stroke"] = hand_drawn(clean, seed=21, hooks="both").tolist()
    spec = tmp_path / f"{name}.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    return api.edit_clip(case.path, spec), motion


def _lift(motion, edited, joint: str, frames) -> np.ndarray:
    j = motion.skeleton.index[joint]
    before = forward_kinematics(motion.skeleton, motion.values[frames])[0][:, j]
    after = forward_kinematics(motion.skeleton, edited.values[frames])[0][:, j]
    return (after - before)[:, 1]     # the sample motions are y-up


@pytest.mark.parametrize("drawn", [False, True], ids=["exact", "hand"])
def test_a_higher_jump_lifts_the_feet_in_flight(monkeypatch, tmp_path, drawn):
    """No contact overlaps the flight: nothing is held, the legs do not join the moving
    joints and the feet rise with the hips (held in the air, the hips stopped 2.4 cm short of
    the 7.1 cm asked for, once the legs were straight: exit 3 at 6-7 px)."""
    outcome, motion = _run(monkeypatch, tmp_path, "jump_higher_flight", JUMP_FLIGHT, drawn)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    assert f["status"] == "ok", (f, outcome.report["warnings"])
    assert f["hausdorff_px"] <= 3.0 and f["mean_px"] <= 1.0, f
    assert f["depth_mean_pct"] <= 1.0 and f["outside_identical"], f
    assert e["contacts"] == [] and e["held_contacts"] == []
    assert not LEGS & set(e["moving_joints"]), e["moving_joints"]
    flight = np.arange(81, 107)
    hips = _lift(motion, outcome.run.motion, "Hips", flight)
    toes = _lift(motion, outcome.run.motion, "LeftToeBase", flight)
    assert hips.max() > (0.035 if not drawn else 0.025) * motion.skeleton.height(), hips
    np.testing.assert_allclose(toes, hips, atol=1e-6)   # the legs keep their pose


def test_a_higher_jump_over_take_off_and_landing_holds_the_stance_feet(monkeypatch, tmp_path):
    """A range from the crouch before take-off to after landing: the toes' contacts on either
    side overlap it and are held (they stay put), the feet in flight go up with the body."""
    outcome, motion = _run(monkeypatch, tmp_path, "jump_higher_whole", JUMP_WHOLE, True)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    assert f["status"] == "ok", (f, outcome.report["warnings"])
    assert f["hausdorff_px"] <= 3.0 and f["depth_mean_pct"] <= 1.0, f
    held = {(c["joint"], c["first"]) for c in e["contacts"] if c["held"]}
    assert {("LeftToeBase", 0), ("LeftToeBase", 109), ("RightToeBase", 0),
            ("RightToeBase", 109)} <= held, e["contacts"]
    assert f["held_drift_pct"] <= 0.43, f
    mid = np.arange(86, 101)
    hips = _lift(motion, outcome.run.motion, "Hips", mid)
    toes = _lift(motion, outcome.run.motion, "RightToeBase", mid)
    assert hips.max() > 0.035 * motion.skeleton.height(), hips
    assert np.all(toes > 0.8 * hips) and hips.min() > 0, (toes, hips)


def test_only_contacts_overlapping_the_range_are_held():
    runs = [Contact(3, 0, 20, np.zeros(3)), Contact(3, 40, 60, np.zeros(3)),
            Contact(4, 61, 90, np.zeros(3))]
    assert overlapping(runs, 21, 39) == []
    assert overlapping(runs, 20, 40) == runs[:2]
    assert overlapping(runs, 55, 70) == runs[1:]


def test_hold_weights_ease_out_of_and_into_a_contact():
    fps = 60.0
    frames = np.arange(0, 100)
    runs = [Contact(3, 10, 30, np.zeros(3)), Contact(3, 70, 90, np.zeros(3))]
    w = hold_weights(frames, runs, fps)
    assert np.all(w[10:31] == 1.0) and np.all(w[70:91] == 1.0)
    reach = int(np.ceil(SWING_BLEND_S * fps)) + 1
    assert np.all(w[31 + reach:70 - reach] == 0.0)       # free in flight
    assert np.all(np.diff(w[30:50]) <= 0) and np.all(np.diff(w[50:71]) >= 0)
    ramp = w[31:31 + reach]
    assert np.sum((ramp > 0) & (ramp < 1)) >= 2, ramp     # no step at a contact's edge
    assert np.abs(np.diff(w)).max() < 0.5
    assert hold_weights(frames, [], fps).sum() == 0.0


@pytest.mark.slow
def test_a_sparse_root_stroke_from_above_never_sinks_the_hips_silently(tmp_path):
    """Mixamo's walk in a circle seen from above, the hips path over 500 frames drawn as 4
    clicks (1.5 px of seeded jitter): the chords cut the circle by tens of pixels, the planted
    feet cannot follow them at the hips' height. On 76f072a the hips sank (depth 2.3% of the
    height on average, 18 cm at worst) and the edit passed with no warning; the depth change
    over 1% of the height is now told (or held)."""
    clip = shared_clip("mixamo_Walk-In-Circle.bvh")
    motion = read_bvh(clip)
    sk = motion.skeleton
    first, last = 60, 560
    hips = sk.index["mixamorig7:Hips"]
    path = forward_kinematics(sk, motion.values[first:last + 1])[0][:, hips]
    centre = path.mean(axis=0)
    eye = centre + np.array([0.0, 6 * sk.height(), 0.0])
    camera = {"position": eye.tolist(), "look_at": centre.tolist(), "up": [0.0, 0.0, 1.0],
              "fov_y": 40.0, "resolution": [1920, 1080]}
    px = Camera.look_at("top", eye, centre, (0, 0, 1), 40.0, (1920, 1080)).project(path)[0]
    clicks = px[np.linspace(0, len(px) - 1, 4).round().astype(int)]
    clicks += np.random.default_rng(5).uniform(-1.5, 1.5, clicks.shape)
    spec = {"sketchimo": 1, "cameras": {"top": camera},
            "edits": [{"camera": "top", "frame": 310, "range": [first, last],
                       "select": ["mixamorig7:Hips"], "stroke": np.round(clicks, 2).tolist()}]}
    path_yaml = tmp_path / "sparse_top.yaml"
    path_yaml.write_text(yaml.safe_dump(spec, default_flow_style=None))
    outcome = api.edit_clip(clip, path_yaml)
    e = outcome.report["edits"][0]
    assert e["held_contacts"], e["contacts"]
    depth = e["depth_change"]["mean_of_height"]
    told = [w for w in outcome.report["warnings"] if "depth" in w]
    assert depth <= 0.01 or (told and f"{depth:.1%}" in told[0]), (depth,
                                                                   outcome.report["warnings"])
