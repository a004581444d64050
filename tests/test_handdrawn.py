"""Issue 10: strokes as a hand draws them. Seeded jittered, unevenly sampled, hooked,
too-short/too-long strokes, drawn both ways, over joint paths, body lines, root paths, average
paths and relational lines (tests/handdrawn.py), on the sample motions and ../shared clips."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.motion.contacts import DEFAULT_PARAMS, detect_contacts, local_floor
from sketchimo_cli.motion.kinematics import forward_kinematics
from sketchimo_cli.motion.motion import Motion
from sketchimo_cli.sketch.conditioning import condition_stroke, estimate_jitter
from sketchimo_cli.sketch.matching import (
    TIMING_SLACK,
    arc_parameters,
    correspondence_parameters,
    curve_distances,
    sample_at,
    shape_distances,
)

from .handdrawn import CASES, available, clean_spec, figures, hand_drawn, variant_spec

VARIANTS = {
    "both_hooks": dict(seed=1, hooks="both"),
    "long_reversed": dict(seed=2, hooks="start", length_change=0.04, reverse=True),
    "short": dict(seed=3, hooks="end", length_change=-0.04),
}
SAMPLE_CASES = ["walk_hips_root", "wave_hand_dynamic", "walk_arm_path", "jump_hands_average"]
REAL_CASES = ["cmu_hand_long", "mixamo_hips", "bandai_foot", "mocapbank_wrist",
              "elephant_trunk"]


def _arc(n=200, radius=300.0):
    t = np.linspace(0.2, 2.6, n)
    return np.column_stack([960 + radius * np.cos(t), 540 - radius * np.sin(t)])


# --------------------------------------------------------------------------- conditioning


def test_conditioning_removes_jitter_and_keeps_the_shape():
    clean = _arc()
    drawn = hand_drawn(clean, seed=7, hooks="none")
    cond = condition_stroke(drawn)
    assert cond.sigma_px >= 4.0 and cond.jitter_px > 0.3
    # The conditioned stroke lies close to the clean one; the drawn one does not.
    near = curve_distances(cond.points, clean)
    assert near.max() < 1.6 and np.median(near) < 0.5, (near.max(), np.median(near))
    assert curve_distances(drawn, clean).max() > 1.5
    # Its length is the clean length (jitter no longer adds to it).
    length = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()  # noqa: E731
    assert abs(length(cond.points) / length(clean) - 1) < 0.01
    assert length(drawn) / length(clean) > 1.01


@pytest.mark.parametrize("where", ["start", "end", "both"])
def test_hooks_are_dropped_at_either_end(where):
    clean = _arc()
    drawn = hand_drawn(clean, seed=11, hooks=where)
    cond = condition_stroke(drawn)
    start, end = cond.hooks_px
    assert (start > 0) == (where in ("start", "both"))
    assert (end > 0) == (where in ("end", "both"))
    # The ends of the conditioned stroke are the clean ends (within the jitter).
    assert np.linalg.norm(cond.points[0] - clean[0]) < 4.0
    assert np.linalg.norm(cond.points[-1] - clean[-1]) < 4.0
    kept = condition_stroke(drawn, hooks=False)
    assert kept.hooks_px == (0.0, 0.0)


def test_a_reversal_keeps_its_tip():
    """Strokes that go out and come back (a swinging hand, a stumble), drawn by hand: the
    conditioning smooths each side of the turn apart, so the stroke keeps its length (within
    1.5%; rounded off, these lost 2-3% and pushed frames along the stroke) and its tip (on
    average within 2 px; rounded off, 6 px short of it)."""
    t = np.linspace(0.0, 1.0, 120)
    out_and_back = np.column_stack([600 + 240 * np.sin(np.pi * t), 400 + 60 * t])
    length = lambda p: np.linalg.norm(np.diff(p, axis=0), axis=1).sum()  # noqa: E731
    misses = []
    for seed in range(6, 14):
        cond = condition_stroke(hand_drawn(out_and_back, seed=seed, hooks="none"))
        assert cond.sigma_px > 0
        assert abs(length(cond.points) / length(out_and_back) - 1) < 0.015, seed
        misses.append(np.linalg.norm(cond.points - out_and_back[60], axis=1).min())
    assert np.mean(misses) < 2.0, misses


def test_clean_polylines_are_kept_as_drawn():
    """Exported or synthetic strokes (no jitter) keep every corner: no smoothing."""
    corner = np.array([[0, 0], [100, 0], [100, 100], [200, 100]], dtype=float)
    dense = sample_at(corner, np.linspace(0, 1, 61))
    cond = condition_stroke(dense)
    assert cond.sigma_px == 0.0 and estimate_jitter(dense) < 0.25
    np.testing.assert_allclose(cond.points, dense)
    assert condition_stroke(dense, smooth_px=0).sigma_px == 0.0


def test_timing_correspondence_keeps_frames_in_place_along_the_path():
    """A path redrawn a little lower: with `timing`, each frame's stroke point stays at its
    place along the path (within the slide's slack), even where the frames bunch up."""
    t = np.concatenate([np.linspace(0, 0.2, 40), np.linspace(0.2, 1.0, 40)[1:]])
    path = np.column_stack([100 + 600 * t, 400 + 40 * np.sin(6 * t)])
    stroke = condition_stroke(hand_drawn(path + [0, 20], seed=5, hooks="none")).points
    params = correspondence_parameters(path, stroke, False, "timing")
    assert np.all(np.diff(params) >= 0)
    assert params[0] == pytest.approx(0.0) and params[-1] == pytest.approx(1.0)
    assert np.abs(params - arc_parameters(path)).max() <= TIMING_SLACK + 1e-12
    plain = correspondence_parameters(path, stroke, False, "arc_length")
    np.testing.assert_allclose(plain, arc_parameters(path))


# --------------------------------------------------------------------------- hand-drawn edits


def _run(name: str, variant: str, tmp_path, **extra):
    text, motion = variant_spec(name, **VARIANTS[variant])
    if extra:
        doc = yaml.safe_load(text)
        doc["edits"][0].update(extra)
        text = yaml.safe_dump(doc, default_flow_style=None, width=100)
    spec = tmp_path / f"{name}_{variant}.yaml"
    spec.write_text(text)
    return api.edit_clip(CASES[name].path, spec), motion


def _check_path_edit(outcome, motion):
    f = figures(outcome, motion)
    e = outcome.report["edits"][0]
    assert f["status"] == "ok", (f, outcome.report["warnings"])
    assert e["gate"]["figure"] == "shape_px.hausdorff"
    assert f["hausdorff_px"] <= 3.0 and f["mean_px"] <= 1.0, f
    assert f["depth_mean_pct"] <= 1.0, f
    assert f["held_drift_pct"] <= 1.0, f
    assert f["new_euler_steps"] == 0 and f["outside_identical"], f
    if "timing_pct" in f:  # each frame keeps its place along the path (eased ends too)
        assert f["timing_pct"] <= 2.0 and f["timing_eased_pct"] <= 2.0, f
    raw, cond = e["stroke"]["raw_px"], e["stroke"]["conditioned_px"]
    assert len(raw) and len(cond) and e["stroke"]["smooth_sigma_px"] > 0
    return f


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("name", SAMPLE_CASES)
def test_hand_drawn_path_edits_on_sample_motions(name, variant, tmp_path):
    _check_path_edit(*_run(name, variant, tmp_path))


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("name", REAL_CASES)
def test_hand_drawn_path_edits_on_real_clips(name, variant, tmp_path):
    """Among them the elephant's trunk reaching down and back with a stroke 4% short at its
    end: its frames kept their places along the stroke within 0.7% (the chords between the
    edited frames read 2.85% when the timing figure was measured along them)."""
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    _check_path_edit(*_run(name, variant, tmp_path))


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["both_hooks", "long_reversed", "short"])
def test_a_stroke_longer_or_shorter_than_a_long_root_path(variant, tmp_path):
    """601 frames of hips path, the stroke 4% longer (drawn backwards) or shorter: the ends
    meet where the stroke and the path meet (no frame pushed 4% along the walk against its
    planted feet); frames past a short stroke follow its end and are not gated."""
    name = "lafan1_hips_long"
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    outcome, motion = _run(name, variant, tmp_path)
    f = _check_path_edit(outcome, motion)
    assert f["timing_pct"] <= 2.0, f
    plan = outcome.run.plans[0]
    covered = plan.stroke_covered
    if variant == "short":
        assert not covered[-1] and covered[:-30].all(), np.flatnonzero(~covered)
    elif variant == "long_reversed":
        assert covered.all() and plan.stroke_params[-1] < 0.99, plan.stroke_params[-1]


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("name", ["lafan1_hand_fast", "lafan1_right_hand_fast"])
def test_fast_motion_refines_where_the_stroke_is_missed(name, variant, tmp_path, monkeypatch):
    """The LaFAN1 push's hands at their fastest (about 3 heights/s), redrawn by hand: the
    damped fit misses the stroke in the middle of the range, so a refinement level is fitted
    without damping around the missed frames; the report names the level and those frames,
    and the edit meets the gate (without the refinement, the left hand's misses it:
    Hausdorff 5.1-5.7 px)."""
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    outcome, motion = _run(name, variant, tmp_path)
    f = _check_path_edit(outcome, motion)
    e = outcome.report["edits"][0]
    solver = e["solver"]
    assert solver["stroke_refinement_levels"] >= 1, solver
    level = outcome.run.plans[0].edit.brush.level
    assert solver["levels"] == level + solver["stroke_refinement_levels"], solver
    refined = solver["stroke_refined_frames"]
    first, last = e["range"]
    assert refined and all(first <= a <= b <= last for a, b in refined), refined
    lo, hi = e["shape_px"]["frames"]
    per_vertex = np.asarray(e["residual_px"]["per_vertex_after"])[lo - first:hi - first + 1]
    assert per_vertex.max() <= 3.0 and f["timing_pct"] <= 2.0, (per_vertex.max(), f)
    if name == "lafan1_hand_fast":
        from sketchimo_cli.solve import edit

        monkeypatch.setattr(edit, "STROKE_EXTRA_LEVELS", 0)
        unrefined, _ = _run(name, variant, tmp_path)
        u = unrefined.report["edits"][0]
        assert u["status"] == "residual_over_limit" and u["shape_px"]["hausdorff"] > 4.0, u
        assert "stroke_refined_frames" not in u["solver"]


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_fast_hairpin_gets_a_frame_on_its_tip(variant, tmp_path):
    """The LaFAN1 push's left hand reaching out and back within 3 frames (seen from the
    front): the stroke's tip falls between two frames 25 px apart; the correspondence puts
    the nearer frame on the tip itself (the tip of the hairpin, not where the wide turn test
    peaks), so the path does not cut it (the backwards stroke was 7.3 px off, exit 3). Its
    shoulder sits at gimbal lock there: no new Euler step either (motion.set_rotations)."""
    name = "lafan1_hand_hairpin"
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    _check_path_edit(*_run(name, variant, tmp_path))


def test_hand_drawn_root_path_keeps_timing_and_feet(tmp_path):
    """A hips path redrawn lower on the walk: frames keep their place along the path in the
    frames the stroke asks for in full, the feet stay planted, depth is held."""
    outcome, motion = _run("walk_hips_root", "both_hooks", tmp_path)
    e = outcome.report["edits"][0]
    f = _check_path_edit(outcome, motion)
    held = [c for c in e["contacts"] if c["held"]]
    assert held and e["contact_drift"]["of_height"] <= 0.01
    plan = outcome.run.plans[0]
    lo, hi = e["shape_px"]["frames"]
    k = slice(lo - plan.frame_range[0], hi - plan.frame_range[0] + 1)
    after = np.asarray(e["edited_px"])[k]
    drift = np.abs(arc_parameters(after) - arc_parameters(plan.target.px[k])).max()
    assert drift <= 0.02, drift
    assert f["timing_pct"] <= 2.0 and f["timing_eased_pct"] <= 2.0, f


def test_body_line_through_the_root_keeps_the_other_leg_planted(tmp_path):
    """Head-to-foot on the walk: the top joint (the hips) keeps its world pose, so the other
    leg and its planted foot stay; the report lists every contact overlapping the range."""
    outcome, motion = _run("walk_head_foot_line", "both_hooks", tmp_path)
    e = outcome.report["edits"][0]
    assert e["target"]["kind"] == "body_line"
    assert "Hips" not in e["moving_joints"]
    sk = motion.skeleton
    pos0 = forward_kinematics(sk, motion.values)[0]
    pos1 = forward_kinematics(sk, outcome.run.motion.values)[0]
    height = sk.height()
    for name in ("Hips", "RightUpLeg", "RightFoot", "RightToeBase"):
        j = sk.index[name]
        assert np.abs(pos1[:, j] - pos0[:, j]).max() <= 0.01 * height, name
    overlapping = {c["joint"]: c for c in e["contacts"]}
    assert overlapping, "contacts overlapping the range are listed"
    for c in e["contacts"]:
        if c["joint"] == "LeftFoot":  # on the chain: the stroke moves it, not held
            assert not c["held"], c
        else:  # off the chain (the toe below the drawn end foot too): stays planted
            assert c["drift_of_height"] <= 0.01, c
    assert overlapping["LeftToeBase"]["held"], "the drawn foot's own turn holds its toe"
    assert e["contact_drift"]["of_height"] >= max(c["drift_of_height"] for c in e["contacts"])


def test_arc_length_correspondence_is_still_available(tmp_path):
    outcome, _ = _run("walk_arm_path", "both_hooks", tmp_path, correspondence="arc_length")
    e = outcome.report["edits"][0]
    assert e["stroke"]["correspondence"] == "arc_length"
    plan = outcome.run.plans[0]
    np.testing.assert_allclose(plan.stroke_params, arc_parameters(plan.target.px))


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("name", ["walk_hand_short", "bandai_hips_short", "lafan1_hand_short"])
def test_a_short_range_is_gated_on_its_full_weight_frames(name, variant, tmp_path):
    """A path of fewer than 8 full-weight frames shows too little of the stroke's shape for
    the Hausdorff figure: the gate takes its largest per-frame residual over those frames,
    and the eased range ends (held near the input) are reported apart, not a failure."""
    if not available(name):
        pytest.skip(f"{CASES[name].path} not found (../shared/mocap is not here)")
    outcome, motion = _run(name, variant, tmp_path)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    first, last = e["shape_px"]["frames"]
    assert last - first + 1 < 8
    full = [r for fr, r in zip(e["per_frame"]["frames"], e["per_frame"]["residual_px"])
            if first <= fr <= last]
    assert e["gate"] == {"figure": "per_frame.residual_px", "value": max(full), "limit": 3.0}
    # The stroke's coverage (its farthest point from the edited path) is reported too.
    assert e["shape_px"]["coverage"] <= 3.0
    assert not [w for w in outcome.report["warnings"] if "the stroke passes" in w]
    assert f["status"] == "ok", (e["gate"], e["shape_px"]["eased_ends"], outcome.report["warnings"])
    assert f["new_euler_steps"] == 0 and f["outside_identical"], f
    # Timing: the frames the stroke asks for in full keep their places along it (the fast
    # LaFAN1 hand's had 3.4-5.4%: a frame moved onto the stroke's tip, then dragged along
    # by a fit that also chased the eased ends; the hips' read 2.2% along the chords).
    assert f["timing_pct"] <= 2.0, f
    timing_notes = [w for w in outcome.report["warnings"] if "timing:" in w]
    if name == "lafan1_hand_short":
        # The stroke reaches 22 px from the path one frame before the range end: a map that
        # vanishes there with two derivatives cannot blend back in time, and the report
        # says so rather than pass it silently.
        assert f["timing_eased_pct"] > 2.0 and len(timing_notes) == 1, (f, timing_notes)
        assert "eased range ends" in timing_notes[0], timing_notes
    else:
        assert f["timing_eased_pct"] <= 2.0 and not timing_notes, (f, timing_notes)


def test_relational_line_from_a_hand_drawn_stroke(tmp_path):
    outcome, motion = _run("wave_hands_relational", "both_hooks", tmp_path)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    assert e["gate"]["figure"] == "residual_px.after.max"
    assert f["status"] == "ok", e["residual_px"]["after"]
    assert e["residual_px"]["after"]["mean"] <= 1.0
    assert f["depth_mean_pct"] <= 1.0 and f["outside_identical"], f


IN_PLANE_LINES = {"jump_spine_line", "lafan1_spine_line", "walk_head_foot_line",
                  "walk_hand_foot_line"}
"""Body lines whose bones lie about in the view plane: a stroke 4% longer or shorter than
them is more than they can show with their joints' depths held, so its free end is read
trimmed or continued (the elephant's neck bone, turned out of the plane, can look 14% longer
for a small turn: its strokes are met by the bones)."""


@pytest.mark.parametrize("variant", sorted(VARIANTS))
@pytest.mark.parametrize("name", [
    "jump_spine_line", "walk_head_foot_line", "walk_hand_foot_line",
    pytest.param("lafan1_spine_line", marks=pytest.mark.slow),
    pytest.param("elephant_neck_line", marks=pytest.mark.slow)])
def test_body_lines_from_hand_drawn_strokes(name, variant, tmp_path):
    """Strokes 4% longer (drawn backwards) or shorter than the line, hooked, jittered: the
    bones keep their lengths and the line takes the stroke's shape, fitted with its own
    length about its top joint, its free ends on the stroke's ends as far as the bones can
    look longer or shorter with their depths held; what the stroke is longer or shorter
    than that is read trimmed or continued at its free end (stroke.line_ends, a warning).
    The gated shape figure is the line's against the whole conditioned stroke so read. On
    main these 15 edits gave 11 exits 3 at 3.7-22.5 px (means up to 3.6 px): the stroke's
    free end 4% past or short of an in-plane line, and the walk's head-to-foot and
    hand-to-foot lines, whose designs shorten them on screen 2.6% by turning bones in depth,
    left 5.2 and 6.5 px past the drawn ends at the lines' current on-screen lengths."""
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    outcome, motion = _run(name, variant, tmp_path)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    assert {k: e["gate"][k] for k in ("figure", "value", "limit")} == \
        {"figure": "shape_px.hausdorff", "value": f["hausdorff_px"], "limit": 3.0}
    read = np.asarray(e["stroke"]["conditioned_px"])
    drawn = shape_distances([np.asarray(e["edited_px"])], read)
    assert f["hausdorff_px"] == pytest.approx(drawn["hausdorff"], abs=1e-9), (f, drawn)
    assert f["status"] == "ok", (e["residual_px"], outcome.report["warnings"])
    assert f["hausdorff_px"] <= 3.0 and f["mean_px"] <= 1.0, f
    assert e["residual_px"]["after"]["mean"] <= 1.5, e["residual_px"]
    assert f["depth_mean_pct"] <= 1.0, f
    assert f["held_drift_pct"] <= 1.0, f
    assert f["new_euler_steps"] == 0 and f["outside_identical"], f
    plan = outcome.run.plans[0]
    top = motion.skeleton.names[plan.top_joint]
    assert top in e["residual_px"]["fixed"]["joints"]
    # The reading of the stroke's ends: signed pixels and their share of the line.
    ends = e["stroke"]["line_ends"]
    line_px = np.linalg.norm(np.diff(plan.target.px, axis=0), axis=1).sum()
    for end in ("start", "end"):
        assert ends[f"{end}_of_line"] == pytest.approx(ends[f"{end}_px"] / line_px)
    notes = [w for w in outcome.report["warnings"] if "can show (bones keep their lengths" in w]
    assert len(notes) == (1 if any(abs(ends[k]) >= 1.0 for k in ("start_px", "end_px"))
                          else 0), outcome.report["warnings"]
    free = {"long_reversed": "start_px", "short": "end_px"}.get(variant)
    if free is None:
        return
    if name in IN_PLANE_LINES:
        # long_reversed: extended at its drawn start, trimmed there; short: continued.
        sign = -1.0 if variant == "long_reversed" else 1.0
        assert sign * ends[free] >= 0.01 * line_px, ends
        assert f"{abs(ends[free]):.1f} px" in notes[0], notes
        # The stroke as read ends on the line's free end joint.
        at_start = free == "start_px"   # the drawn start is the line's last joint if reversed
        joint_end = np.asarray(e["edited_px"])[-1 if plan.target.reverse == at_start else 0]
        assert np.linalg.norm(read[0 if at_start else -1] - joint_end) <= 3.0
    else:
        assert abs(ends[free]) <= 0.05, ends


def test_a_body_lines_ends_read_under_a_pixel_are_not_warned_about():
    """An end read under 1 px (ENDS_WARN_PX, the jitter left after smoothing) is no warning
    and is not named in one: the tester's LaFAN1 arm drawn 6% short at the hand, read
    -0.7 px at the shoulder and +11.5 px at the hand, warned "longer at one end and shorter
    at the other" naming both; a stroke read 0.3 px at one end only warned on every edit."""
    from types import SimpleNamespace

    from sketchimo_cli.sketch import plan as plan_mod

    sk = SimpleNamespace(names=["RightShoulder", "RightArm", "RightForeArm", "RightHand"])
    for reverse in (False, True):
        target = SimpleNamespace(joints=(0, 1, 2, 3), reverse=reverse)
        note = plan_mod._ends_note(SimpleNamespace(ends=(-0.7, 11.5), line_px=212.0),
                                   target, sk)
        assert note.startswith("stroke shorter than the body line RightShoulder-RightHand"), \
            note
        assert "RightShoulder end" not in note and "0.7 px" not in note, note
        assert "its RightHand end read 11.5 px (5.4%) longer" in note, note
    assert plan_mod.ENDS_WARN_PX == 1.0
    assert not any(abs(x) >= plan_mod.ENDS_WARN_PX for x in (0.3, -0.96))


def test_a_body_line_stroke_as_drawn_is_gated_whole(tmp_path):
    """settings.stroke.line_length: as_drawn keeps the stroke's ends as drawn: a stroke 4%
    shorter than the jump's in-plane spine is gated whole, so its drawn end that no joint
    reaches fails the edit (exit 3), with no ends read and no warning about them."""
    text, _ = variant_spec("jump_spine_line", **VARIANTS["short"])
    doc = yaml.safe_load(text)
    doc["settings"] = {"stroke": {"line_length": "as_drawn"}}
    spec = tmp_path / "as_drawn.yaml"
    spec.write_text(yaml.safe_dump(doc, default_flow_style=None, width=100))
    out = api.edit_clip(CASES["jump_spine_line"].path, spec)
    e = out.report["edits"][0]
    assert e["status"] == "residual_over_limit" and e["gate"]["value"] > 3.0, e["gate"]
    assert e["stroke"]["line_ends"] == {"start_px": 0.0, "end_px": 0.0, "start_of_line": 0.0,
                                        "end_of_line": 0.0}
    assert not any("can show (bones keep" in w for w in out.report["warnings"])
    doc["settings"] = {"stroke": {"line_length": "stretch"}}
    from sketchimo_cli.errors import SpecError
    from sketchimo_cli.spec.schema import parse_spec

    with pytest.raises(SpecError) as err:
        parse_spec(yaml.safe_dump(doc), "spec.yaml")
    assert "settings.stroke.line_length" in err.value.one_line()


def test_a_body_lines_free_end_goes_onto_the_drawn_end_as_far_as_its_bones_reach():
    """A two-bone line, top joint at its start, and a stroke 3% shorter: bones that can look
    4% shorter (turned a little in depth) put the end joint on the drawn end and nothing is
    read; in-plane bones cannot, so the stroke's end is read continued by the 6 px they
    cannot shorten (and one 3% longer trimmed by 6 px); with `reconcile=False` the end joint
    stays at the bones' own length past the drawn end (not covered), the stroke as drawn;
    12% off is past the slack."""
    from sketchimo_cli.targets.body_line import fit_own_length

    line = np.array([[0, 0], [0, 100], [10, 199.5]], float)
    bones = np.linalg.norm(np.diff(line, axis=0), axis=1)
    length = bones.sum()
    shorter = sample_at(line, np.union1d(np.linspace(0, 0.97, 60), arc_parameters(line)[:2]))
    turned = np.column_stack([0.96 * bones, bones])
    fit = fit_own_length(line, shorter, 0, reach=turned)
    goals = sample_at(fit.points, fit.params)
    np.testing.assert_allclose(goals[-1], shorter[-1], atol=1e-6)
    assert fit.ends == pytest.approx((0.0, 0.0), abs=1e-9) and fit.covered.all()
    in_plane = np.column_stack([bones, bones])
    fit = fit_own_length(line, shorter, 0, reach=in_plane)
    assert fit.ends[0] == pytest.approx(0.0, abs=1e-9)
    assert fit.ends[1] == pytest.approx(0.03 * length, abs=1e-6)
    read = fit.read_stroke()
    assert np.linalg.norm(np.diff(read, axis=0), axis=1).sum() == pytest.approx(length)
    goals = sample_at(fit.points, fit.params)
    np.testing.assert_allclose(goals[-1], read[-1], atol=1e-6)
    assert fit.covered.all()
    tangent = (line[-1] - line[-2]) / bones[-1]
    longer = np.vstack([line, line[-1] + np.outer(np.linspace(1, 0.03 * length, 10), tangent)])
    fit = fit_own_length(line, longer, 0, reach=in_plane)
    assert fit.ends[1] == pytest.approx(-0.03 * length, abs=1e-6)
    np.testing.assert_allclose(sample_at(fit.points, fit.params), line, atol=1e-6)
    kept = fit_own_length(line, shorter, 0, reach=in_plane, reconcile=False)
    assert kept.ends == (0.0, 0.0) and not kept.covered[-1]
    np.testing.assert_allclose(kept.read_stroke()[-1], shorter[-1], atol=1e-6)
    np.testing.assert_allclose(sample_at(kept.points, kept.params)[-1], line[-1], atol=1e-6)
    assert fit_own_length(line, sample_at(line, np.linspace(0, 0.88, 60)), 0,
                          reach=in_plane) is None


def test_what_a_bone_can_look_on_screen_with_its_depth_held():
    """bone_reach: an in-plane bone looks hardly shorter for its far end 1% of the height
    out of its depth; one seen nearly end-on looks several times longer; held_bones keeps a
    bone no turned joint moves (the hip bone under the hips) at its own length."""
    from types import SimpleNamespace

    from sketchimo_cli.targets.body_line import bone_reach, held_bones

    camera = SimpleNamespace(pixels_per_unit=lambda depth: 1000.0 / depth)
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.4, 0.0], [0.05, 0.4, 0.12]])
    depths = np.array([5.0, 5.0, 5.12])
    reach = bone_reach(points, depths, camera, 1.7)
    in_plane = 0.4 * 1000.0 / 5.0
    assert in_plane * 0.99 < reach[0, 0] < in_plane < reach[0, 1] < in_plane * 1.01
    end_on = 0.05 * 1000.0 / 5.06
    assert reach[1, 0] < end_on and reach[1, 1] > 1.4 * end_on
    sk = SimpleNamespace(parents=[-1, 0, 1], descends=lambda j, m: j >= m)
    px = points[:, :2] * 200.0
    kept = held_bones(reach, px, sk, [0, 1, 2], rotating=[1])
    np.testing.assert_allclose(kept[0], [80.0, 80.0])
    np.testing.assert_allclose(kept[1], reach[1])


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_a_cmu_hand_to_foot_line_keeps_its_elbow(variant, tmp_path, monkeypatch):
    """LeftHand -> RightFoot on a CMU walk (joints at the same place: LowerBack, Hips and
    RHipJoint): the hand's sparse points cut the elbow's and the shoulder's corners, so the
    upper arm between them reads 4% short of what it can look; within 5% of one bone's
    length the elbow still goes onto its corner (it fell back to its own-length place, 3 px
    inside it: 3.2-5.4 px, exit 3 on some variants). A joint the profile locks (RHipJoint)
    turns no bone: the fit neither reaches a free end with it nor shares a stroke's extra
    length with it (it asked RightUpLeg 4.3 px off its place: 4.1 px, exit 3)."""
    from .handdrawn import Case

    case = Case("cmu_01_01.bvh", {"frame": 700, "select": ["LeftHand", "RightFoot"],
                                  "target": "body_line", "range": [690, 710]}, "side",
                (("RightUpLeg", (0, 0, 1), -5.0),))
    if not case.path.is_file():
        pytest.skip(f"real clip not available: {case.path} is absent")
    monkeypatch.setitem(CASES, "cmu_hand_foot_line", case)
    outcome, motion = _run("cmu_hand_foot_line", variant, tmp_path)
    f = figures(outcome, motion)
    e = outcome.report["edits"][0]
    plan = outcome.run.plans[0]
    elbow = [motion.skeleton.names[j] for j in plan.target.joints].index("LeftForeArm")
    # The elbow lies on the conditioned stroke (within 1.5-2.9 px); the line as a whole is
    # gated against all of it, its free ends read to what the line can show: the leg cannot
    # look shorter (the hip joint under the hips is locked in the CMU profile), so the foot's
    # end reads 4.8 px longer (both hooks; on main it ended 4.9 px past it and a stroke 4%
    # long or short left 18-29 px, all three exit 3); every variant exits 0 at 2.5-2.9 px.
    near = curve_distances(np.asarray(e["edited_px"])[elbow:elbow + 1],
                           np.asarray(e["stroke"]["conditioned_px"]))
    assert near[0] <= 3.0, (near, f)
    assert f["status"] == "ok" and f["hausdorff_px"] <= 3.0, f
    assert f["depth_mean_pct"] <= 1.0, f
    assert f["new_euler_steps"] == 0 and f["outside_identical"], f


def test_a_body_line_stroke_beside_the_line_is_not_reached(tmp_path):
    """A stroke drawn 25 px beside the spine cannot be met with the top joint in place: the
    gate fails and a warning says how far the stroke passes from the top joint."""
    draft, _ = clean_spec("jump_spine_line")
    stroke = np.asarray(draft["edits"][0]["stroke"]) + [25.0, 0.0]
    draft["edits"][0]["stroke"] = hand_drawn(stroke, 5).tolist()
    spec = tmp_path / "beside.yaml"
    spec.write_text(yaml.safe_dump(draft))
    out = api.edit_clip(CASES["jump_spine_line"].path, spec)
    e = out.report["edits"][0]
    assert e["status"] == "residual_over_limit", e["residual_px"]
    assert e["gate"]["figure"] == "shape_px.hausdorff" and e["gate"]["value"] > 20, e["gate"]
    assert e["residual_px"]["fixed"]["max"] > 20
    assert any("which the edit keeps in place" in w for w in out.report["warnings"])


def test_a_bone_drawn_bent_fails_the_shape_gate(tmp_path):
    """A head-to-foot stroke through the walk's joints whose thigh bows 15 px out between
    hip and knee: the joints come near their stroke points, but no straight bone can take
    the bow, so the gated shape figure (Hausdorff, not the per-joint residual) fails."""
    draft, _ = clean_spec("walk_head_foot_line")
    stroke = np.asarray(draft["edits"][0]["stroke"])
    stroke = sample_at(stroke, np.union1d(np.linspace(0, 1, 200), arc_parameters(stroke)))
    # The thigh runs from 44% to 71% of the line's length: bow it between 46% and 70%.
    t = np.clip((arc_parameters(stroke) - 0.46) / 0.24, 0.0, 1.0)
    stroke[:, 0] += 15.0 * np.sin(np.pi * t)
    draft["edits"][0]["stroke"] = hand_drawn(stroke, 7).tolist()
    spec = tmp_path / "bent.yaml"
    spec.write_text(yaml.safe_dump(draft))
    e = api.edit_clip(CASES["walk_head_foot_line"].path, spec).report["edits"][0]
    # The joints come near their stroke points (the bow's arc puts the knee's 4.4 px nearer
    # the hip than the thigh is long, and the foot follows the knee: 3.5 and 4.0 px) ...
    assert e["residual_px"]["after"]["max"] <= 4.5, e["residual_px"]
    assert e["residual_px"]["after"]["mean"] <= 1.5, e["residual_px"]
    assert e["gate"]["figure"] == "shape_px.hausdorff" and e["gate"]["value"] > 10, e["gate"]
    assert e["status"] == "residual_over_limit"  # ... the shape is not


def test_a_stroke_much_longer_than_a_body_line_is_not_read_as_a_slip(tmp_path):
    """30% longer is not a hand's slip: the stroke is met at arc-length fractions as the
    paper does, a warning says so, and the bones cannot stretch to it."""
    draft, _ = clean_spec("jump_spine_line")
    stroke = np.asarray(draft["edits"][0]["stroke"])
    start = stroke[0]
    draft["edits"][0]["stroke"] = (start + 1.3 * (stroke - start)).tolist()
    spec = tmp_path / "long.yaml"
    spec.write_text(yaml.safe_dump(draft))
    out = api.edit_clip(CASES["jump_spine_line"].path, spec)
    e = out.report["edits"][0]
    assert any("30% longer than the body line" in w for w in out.report["warnings"])
    assert e["status"] == "residual_over_limit"
    assert e["gate"]["figure"] == "shape_px.hausdorff" and e["gate"]["value"] > 3.0, e["gate"]


def test_a_body_line_stroke_drawn_away_from_its_top_joint_says_so():
    """A stroke of the line's own length drawn 200 px beside it cannot be read about the top
    joint, which keeps its place: the warning says that, not that the stroke is '0% shorter
    than the body line (more than 10% off what it can show)'."""
    from sketchimo_cli.pipeline import run_spec
    from sketchimo_cli.spec.schema import parse_spec

    draft, motion = clean_spec("jump_spine_line")
    stroke = np.asarray(draft["edits"][0]["stroke"]) + [200.0, 0.0]
    draft["edits"][0]["stroke"] = stroke.tolist()
    plan = run_spec(motion, parse_spec(yaml.safe_dump(draft), "away"), solve=False).plans[0]
    notes = [w for w in plan.warnings if "arc-length fractions" in w]
    assert len(notes) == 1 and "about its top joint Spine, which keeps its place" in notes[0]
    assert "% shorter" not in notes[0] and "% longer" not in notes[0], notes


def test_own_length_fit_of_a_body_line():
    """The line's own stroke, 4% longer or shorter at an end, about a top joint at the end or
    inside: every joint the stroke reaches gets its own position back; past a short
    stroke's end, a joint sits on the end tangent at its own distance."""
    from sketchimo_cli.targets.body_line import fit_own_length

    line = np.array([[0, 0], [0, 40], [10, 80], [30, 110], [60, 130], [100, 140]], float)
    length = np.linalg.norm(np.diff(line, axis=0), axis=1).sum()
    tangent = (line[-1] - line[-2]) / np.linalg.norm(line[-1] - line[-2])
    longer = np.vstack([line, line[-1] + np.outer(np.linspace(1, 0.04 * length, 10), tangent)])
    shorter = np.vstack([line[:-1], sample_at(line, np.array([0.96]))])
    for anchor in (0, 2):
        fit = fit_own_length(line, longer, anchor)
        assert fit.covered.all()
        np.testing.assert_allclose(sample_at(fit.points, fit.params), line, atol=1e-6)
        fit = fit_own_length(line, shorter, anchor)
        assert fit.covered[:-1].all() and not fit.covered[-1]
        goals = sample_at(fit.points, fit.params)
        np.testing.assert_allclose(goals[:-1], line[:-1], atol=1e-6)
        np.testing.assert_allclose(goals[-1], line[-1], atol=1e-6)  # a straight last bone
        assert fit_own_length(line, sample_at(line, np.linspace(0, 0.85, 40)), anchor) is None


def test_a_joint_finds_its_corner_past_a_short_bone():
    """A hairpin at a joint next to a 3 px bone (a shoulder over a clavicle seen end-on):
    the stroke is 4% longer between the top joint and the turn, so the joint's own-length
    place lies 5 px past the tip, beyond the 3 px bone; the corner is still found (within 5%
    of its distance from the top joint) and the joint goes onto the tip."""
    from sketchimo_cli.targets.body_line import fit_own_length

    line = np.array([[0, 0], [0, 120], [3, 122], [20, 40]], float)   # top joint at 0
    stretched = line.copy()
    stretched[1:] = line[1:] + [0.0, 5.0]       # the tip drawn 5 px further down
    stroke = np.vstack([sample_at(stretched[:2], np.linspace(0, 1, 120)),
                        sample_at(stretched[1:], np.linspace(0, 1, 90))[1:]])
    fit = fit_own_length(line, stroke, 0)
    goals = sample_at(fit.points, fit.params)
    assert np.linalg.norm(goals[1] - stretched[1]) < 0.6, goals[1]


def test_joints_go_onto_the_lines_their_bones_draw():
    """Jitter where a joint's stroke point lies (2 px) moves the joint; the line fitted to
    the bone's whole stretch does not: each joint goes onto its bones' lines, by at most
    STRAIGHTEN_PX."""
    from sketchimo_cli.targets.body_line import STRAIGHTEN_PX, straight_goals

    line = np.array([[0, 0], [0, 100], [60, 180]], float)
    stroke = np.vstack([sample_at(line[:2], np.linspace(0, 1, 101)),
                        sample_at(line[1:], np.linspace(0, 1, 101))[1:]])
    params = arc_parameters(line)
    bumped = stroke.copy()
    bumped[98:103, 0] += 1.8                    # the hand wobbled at the elbow
    goals = straight_goals(bumped, params, np.ones(3, dtype=bool))
    assert np.linalg.norm(sample_at(bumped, params)[1] - line[1]) > 1.0
    np.testing.assert_allclose(goals, line, atol=0.3)
    far = stroke.copy()
    far[:, 0] += 10.0                           # no jitter to remove: the line itself
    moved = straight_goals(far, params, np.ones(3, dtype=bool)) - sample_at(far, params)
    assert np.linalg.norm(moved, axis=1).max() <= STRAIGHTEN_PX + 1e-9


def test_a_body_line_stroke_is_smoothed_along_its_bones_not_across_its_joints():
    """The smoothing scale along a body line's stroke: small at a joint that turns or sits
    next to a short bone (a third of it, at least 2 px), the stroke's own scale along long
    straight bones, away from their joints."""
    from sketchimo_cli.sketch.conditioning import LINE_SIGMA_MIN_PX, line_sigma_caps

    line = np.array([[0, 0], [0, 150], [4, 154], [4, 300]], float)
    stroke = np.vstack([sample_at(line[:2], np.linspace(0, 1, 151)),
                        sample_at(line[1:], np.linspace(0, 1, 160))[1:]])
    cap = line_sigma_caps(line)(stroke, np.array([0.25, 0.5, 0.51, 0.75]))
    assert cap[0] > 15 and cap[3] > 15, cap          # mid-bone
    assert cap[1] == pytest.approx(LINE_SIGMA_MIN_PX) and cap[2] < 3, cap


def test_gate_names_its_figure_and_fails_a_far_stroke(tmp_path):
    draft, _ = clean_spec("walk_arm_path")
    stroke = np.asarray(draft["edits"][0]["stroke"])
    mid = len(stroke) // 2
    stroke[mid - 5:mid + 5] += [0.0, 120.0]          # a bump the arm cannot make
    draft["edits"][0]["stroke"] = stroke.tolist()
    spec = tmp_path / "far.yaml"
    spec.write_text(yaml.safe_dump(draft))
    out = api.edit_clip(CASES["walk_arm_path"].path, spec)
    e = out.report["edits"][0]
    gate = dict(e["gate"])
    worst = gate.pop("worst")  # where the miss is worst: a frame of the path
    assert gate == {"figure": "shape_px.hausdorff", "value": e["shape_px"]["hausdorff"],
                    "limit": 3.0}
    assert worst["joint"] is None and e["range"][0] <= worst["frame"] <= e["range"][1]
    assert e["status"] == "residual_over_limit"
    assert any("Hausdorff" in w for w in out.report["warnings"])


# --------------------------------------------------------------------------- contacts


def test_local_floor_follows_a_rising_floor():
    """Feet on a floor that rises 6 cm over 20 s: a local floor keeps every stance phase."""
    rng = np.random.default_rng(0)
    frames, dt = 2400, 1 / 120
    t = np.arange(frames) * dt
    rise = 0.06 * t / t[-1]
    heights = np.column_stack([rise + 0.1 * np.clip(np.sin(2 * np.pi * t + p), 0, None)
                               for p in (0.0, np.pi)]) + rng.normal(0, 1e-4, (frames, 2))
    floor = local_floor(heights, dt, DEFAULT_PARAMS)
    assert np.abs(floor - rise).max() < 0.01
    whole = local_floor(heights, dt, type(DEFAULT_PARAMS)(floor_window=0.0))
    assert np.ptp(whole) == 0.0


def _legged_motion(legs: int, fps: float = 60.0, seconds: float = 3.0) -> Motion:
    """A body with `legs` legs (unhelpful names), each foot stepping in turn."""
    from sketchimo_cli.motion.bvh import parse_bvh

    lines = ["HIERARCHY", "ROOT body", "{", "OFFSET 0 0 0",
             "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for k in range(legs):
        angle = 2 * np.pi * k / legs
        x, z = 20 * np.cos(angle), 20 * np.sin(angle)
        lines += [f"JOINT seg{k}a", "{", f"OFFSET {x:.3f} 0 {z:.3f}",
                  "CHANNELS 3 Zrotation Xrotation Yrotation",
                  f"JOINT seg{k}b", "{", "OFFSET 0 -15 0",
                  "CHANNELS 3 Zrotation Xrotation Yrotation",
                  "End Site", "{", "OFFSET 0 -15 0", "}", "}", "}"]
    lines += ["JOINT top", "{", "OFFSET 0 10 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
              "End Site", "{", "OFFSET 0 10 0", "}", "}", "}"]
    frames = int(seconds * fps)
    rows = []
    for f in range(frames):
        t = f / fps
        row = [0.0, 30.0, 0.0, 0.0, 0.0, 0.0]
        for k in range(legs):
            lift = max(0.0, np.sin(2 * np.pi * (t - k / legs)))
            row += [0.0, 40.0 * lift, 0.0, 0.0, -60.0 * lift, 0.0]
        row += [0.0, 0.0, 0.0]
        rows.append(" ".join(f"{v:.4f}" for v in row))
    text = "\n".join(lines + ["MOTION", f"Frames: {frames}", f"Frame Time: {1 / fps:.6f}"]
                     + rows) + "\n"
    return parse_bvh(text.encode())


@pytest.mark.parametrize("legs", [2, 4, 6])
def test_feet_are_found_for_any_number_of_legs(legs):
    motion = _legged_motion(legs)
    contacts = detect_contacts(motion)
    feet = {motion.skeleton.names[c.joint] for c in contacts}
    assert {f"seg{k}b" for k in range(legs)} <= feet, feet
    assert "top" not in feet


def test_contact_thresholds_come_from_settings(tmp_path):
    draft, _ = clean_spec("walk_hips_root")
    draft["settings"] = {"contacts": {"min_duration": 100.0}}
    spec = tmp_path / "no_contacts.yaml"
    spec.write_text(yaml.safe_dump(draft))
    out = api.edit_clip(CASES["walk_hips_root"].path, spec)
    assert out.report["contacts"] == [] and out.report["edits"][0]["contacts"] == []


# --------------------------------------------------------------------------- Euler wraps


def test_an_input_wrap_inside_the_range_stays_where_it_is():
    """The left arm's channels wrap by a whole turn at frame 150, inside the edit's range
    (the same pose, written 360 degrees lower from there on, as exporters do): the edit keeps
    the wrap on its frame and adds no other step over 180 degrees."""
    from sketchimo_cli.motion.bvh import format_bvh, parse_bvh
    from sketchimo_cli.spec.schema import parse_spec

    motion = api.load_motion(CASES["walk_arm_path"].path)
    sk = motion.skeleton
    j = sk.index["LeftArm"]
    col = sk.rotation_columns(j)[-1]
    values = motion.values.copy()
    values[150:, col] -= 360.0
    wrapped = parse_bvh(format_bvh(Motion(sk, values, motion.frame_time)).encode())
    had = np.abs(np.diff(wrapped.values, axis=0)) > 180.0
    assert had[149, col] and had.sum() == 1
    draft, _ = clean_spec("walk_arm_path")
    draft["edits"][0]["stroke"] = hand_drawn(np.asarray(draft["edits"][0]["stroke"]), 4,
                                             hooks="none").tolist()
    run = api.run_spec(wrapped, parse_spec(yaml.safe_dump(draft)))
    steps = np.abs(np.diff(run.motion.values, axis=0)) > 180.0
    assert not np.any(steps & ~had)
    assert steps[149, col]
    assert not np.array_equal(run.motion.values[:, col], wrapped.values[:, col])


# --------------------------------------------------------------------------- brushes


def _without_range(example: str, tmp_path):
    from .conftest import ROOT

    text = (ROOT / "stroke_specs" / "examples" / example).read_text()
    doc = yaml.safe_load(text)
    doc["edits"][0].pop("range")
    spec = tmp_path / example
    spec.write_text(yaml.safe_dump(doc))
    return spec


@pytest.mark.parametrize("example,clip,collapses", [("walk_hand_retime.yaml", "walk.bvh", True),
                                                    ("wave_hand_linearize.yaml", "wave.bvh",
                                                     True),
                                                    ("wave_hand_smooth.yaml", "wave.bvh",
                                                     False)])
def test_collapsed_speed_range_falls_back_with_a_warning(example, clip, collapses, tmp_path):
    """The joint is slow at t_c, so Eq. 24's range collapses: a warning names the fallback
    (the view-dependent range), `--dry-run` says the same, the edit runs (exit 0). The
    smoothing brush takes the view-dependent range anyway."""
    from click.testing import CliRunner

    from sketchimo_cli.cli import main

    from .conftest import SAMPLES

    spec = _without_range(example, tmp_path)
    runner = CliRunner()
    dry = runner.invoke(main, ["edit", str(SAMPLES / clip), str(spec), "-o",
                               str(tmp_path / "o.bvh"), "--dry-run"])
    run = runner.invoke(main, ["edit", str(SAMPLES / clip), str(spec), "-o",
                               str(tmp_path / "o.bvh")])
    for result in (dry, run):
        assert result.exit_code == 0, result.output
        assert "Traceback" not in result.output
        assert ("speed-based range (Eq. 24) collapses" in result.output) == collapses
    assert (tmp_path / "o.bvh").is_file()


def test_retime_eases_speed_at_the_brushed_run_edges():
    """walk_hand_retime: the moving joints' peak acceleration over the range stays within 1.5x
    the input's (1.20x measured; 11x with Eq. 23's in-place steps, whose brushed run holds a
    turn of the swing), and the edit says how much of the weight it could apply."""
    from .conftest import ROOT, SAMPLES
    from .test_brushes import peak_acceleration

    out = api.edit_clip(SAMPLES / "walk.bvh",
                        ROOT / "stroke_specs" / "examples" / "walk_hand_retime.yaml")
    e = out.report["edits"][0]
    motion = api.load_motion(SAMPLES / "walk.bvh")
    first, last = e["range"]
    assert peak_acceleration(motion, out.run.motion, first, last) <= 1.5
    assert 1.0 < e["brush"]["speed_ratio"] < 2.0
    assert any("re-timing weight 2 reached" in w for w in out.report["warnings"])


@pytest.mark.parametrize("weight,warns", [(2.0, True), (1.0000001, False), (1.01, False)])
def test_retime_warns_only_when_the_speed_change_falls_short(weight, warns):
    from sketchimo_cli.brushes import brush
    from sketchimo_cli.pipeline import run_spec
    from sketchimo_cli.spec.schema import parse_spec

    from .conftest import ROOT, SAMPLES

    text = (ROOT / "stroke_specs" / "examples" / "walk_hand_retime.yaml").read_text()
    motion = api.load_motion(SAMPLES / "walk.bvh")
    spec = parse_spec(text.replace("weight: 2.0", f"weight: {weight}"))
    plan = run_spec(motion, spec, solve=False).plans[0]
    assert bool(brush("retime").goals(plan, motion.fps).warnings) == warns


def test_smoothing_keeps_the_roughness_away_from_the_brush():
    from .conftest import ROOT, SAMPLES

    out = api.edit_clip(SAMPLES / "wave.bvh",
                        ROOT / "stroke_specs" / "examples" / "wave_hand_smooth.yaml")
    energy = out.report["edits"][0]["brush"]["energy"]
    assert abs(energy["outside_after"] / energy["outside_before"] - 1) <= 0.10
    # A clean arc: smoothing flattens it (x0.49) but keeps its tangent where it joins the
    # held frames (Eq. 25 with the soft hold flattened it to x0.13 and kinked the join).
    assert energy["brushed_after"] <= 0.6 * energy["brushed_before"]
    assert {"edge_before", "edge_after"} <= set(energy)


# --------------------------------------------------------------------------- unselected parts


@pytest.mark.parametrize("name", ["jump_spine_line",
                                  pytest.param("lafan1_spine_line", marks=pytest.mark.slow)])
def test_arms_hanging_from_a_bent_spine_keep_their_world_orientation(name, tmp_path):
    """A spine line bends the chest: the arms (outside the selection) keep their world
    orientation on every frame, carried along rigidly where the clavicles attach; with
    `unselected: follow` they swing with the chest as plain FK does."""
    if not available(name):
        pytest.skip(f"real clip not available: {CASES[name].path} is absent")
    sk = api.load_motion(CASES[name].path).skeleton
    turned = {}
    for mode in ("keep_world", "follow"):
        text, motion = variant_spec(name, **VARIANTS["both_hooks"])
        doc = yaml.safe_load(text)
        doc["settings"] = {**doc.get("settings", {}), "unselected": mode}
        spec = tmp_path / f"{mode}.yaml"
        spec.write_text(yaml.safe_dump(doc, default_flow_style=None, width=100))
        out = api.edit_clip(CASES[name].path, spec)
        e = out.report["edits"][0]
        assert e["status"] == "ok"
        pos0, rot0 = forward_kinematics(sk, motion.values)
        pos1, rot1 = forward_kinematics(sk, out.run.motion.values)
        chain = set(out.run.plans[0].target.joints)
        arms = [j for j in range(len(sk)) if sk.parents[j] in chain and j not in chain
                and sk.children[j]]
        assert len(arms) >= 2, [sk.names[j] for j in arms]
        below = {r: [j for j in range(len(sk)) if sk.descends(j, r)] for r in arms}
        cos = (np.einsum("fjab,fjab->fj", rot0, rot1) - 1) / 2
        angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        turned[mode] = max(angle[:, below[r]].max() for r in arms)
        if mode == "keep_world":
            assert {sk.names[r] for r in arms} <= set(e["moving_joints"])
            for r in arms:   # rigidly carried: every joint moves as the limb's root does
                shift = pos1[:, below[r]] - pos0[:, below[r]]
                np.testing.assert_allclose(shift, np.repeat(shift[:, :1], len(below[r]), 1),
                                           atol=1e-6 * sk.height())
    assert turned["keep_world"] <= 1e-4, turned   # degrees (arccos round-off)
    assert turned["follow"] > 5.0, turned


def test_unselected_setting_is_checked(tmp_path):
    from sketchimo_cli.errors import SpecError
    from sketchimo_cli.spec.schema import parse_spec

    draft, _ = clean_spec("jump_spine_line")
    assert parse_spec(yaml.safe_dump(draft)).settings.unselected == "keep_world"
    draft["settings"] = {"unselected": "sideways"}
    with pytest.raises(SpecError) as err:
        parse_spec(yaml.safe_dump(draft), "spec.yaml")
    assert "settings.unselected" in err.value.one_line()


def test_a_joint_near_a_corner_of_the_stroke_goes_onto_it():
    """An arm drawn with its upper arm shorter on screen (swung out of the view plane): the
    stroke's corner marks the elbow, which goes onto it; the forearm keeps its own length
    from there, and a pinned hand takes the stroke point nearest where it is (here on the
    stroke's end tangent, continued)."""
    from sketchimo_cli.targets.body_line import fit_own_length

    line = np.array([[0, 0], [0, 100], [80, 160]], float)
    corner, hand = np.array([0.0, 85.0]), np.array([70.0, 150.0])
    stroke = np.vstack([sample_at(np.array([[0, 0], corner]), np.linspace(0, 1, 30)),
                        sample_at(np.array([corner, hand]), np.linspace(0, 1, 40))[1:]])
    fit = fit_own_length(line, stroke, 0)
    goals = sample_at(fit.points, fit.params)
    np.testing.assert_allclose(goals[1], corner, atol=0.6)
    assert np.linalg.norm(goals[2] - goals[1]) == pytest.approx(100.0, abs=0.6)
    assert not fit.covered[2]   # past the stroke's end, on its end tangent
    pinned = fit_own_length(line, stroke, 0, held=(2,))
    goals = sample_at(pinned.points, pinned.params)
    assert np.linalg.norm(goals[2] - line[2]) < 1.0   # 0.52 px off the tangent
    np.testing.assert_allclose(goals[1], corner, atol=0.6)


def test_a_corner_the_bones_cannot_span_is_not_asked_for():
    """An arm drawn with its upper arm 10% longer on screen: in the view plane (at its full
    length already) the upper arm cannot look longer, so the elbow keeps its own length
    along the stroke; turned out of the plane (117 long, 100 on screen) it can, and the
    elbow goes onto the corner."""
    from types import SimpleNamespace

    from sketchimo_cli.targets.body_line import bone_screen_range, fit_own_length

    camera = SimpleNamespace(pixels_per_unit=lambda depth: 1.0)
    line = np.array([[0, 0], [0, 100], [80, 160]], float)
    corner, hand = np.array([0.0, 110.0]), np.array([70.0, 175.0])
    stroke = np.vstack([sample_at(np.array([[0, 0], corner]), np.linspace(0, 1, 30)),
                        sample_at(np.array([corner, hand]), np.linspace(0, 1, 40))[1:]])
    flat = np.column_stack([line, np.zeros(3)])
    in_plane = bone_screen_range(flat, np.full(3, 500.0), camera, 170.0)
    goals = sample_at(*(lambda f: (f.points, f.params))(
        fit_own_length(line, stroke, 0, bone_range=in_plane)))
    assert np.linalg.norm(goals[1] - corner) > 9   # at its own 100 px, short of the corner
    tilted = np.column_stack([line, [0.0, 60.0, 60.0]])
    out_of_plane = bone_screen_range(tilted, np.array([500.0, 560.0, 560.0]), camera, 170.0)
    assert out_of_plane[0, 1] == pytest.approx(np.hypot(100, 60))
    goals = sample_at(*(lambda f: (f.points, f.params))(
        fit_own_length(line, stroke, 0, bone_range=out_of_plane)))
    np.testing.assert_allclose(goals[1], corner, atol=0.6)
