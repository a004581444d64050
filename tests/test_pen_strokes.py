"""Strokes as a pen records them (tests/handdrawn.pen_drawn): points crowd where the pen is
slow (landing, lifting, bends) and spread where it is fast, a slow wobble, and a hook of the
pen's own size (5-15 px) whatever the stroke's length. The 3% hook window alone saw such a
hook only on strokes over 300-500 px."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sketchimo_cli import api
from sketchimo_cli.sketch.conditioning import condition_stroke
from sketchimo_cli.sketch.matching import (
    WOBBLE_JITTER_PX,
    curve_distances,
    register_ends,
    sample_at,
    shape_distances,
)
from sketchimo_cli.sketch.plan import _registration_notes

from .handdrawn import CASES, available, clean_spec, figures, pen_drawn


def _arc(length_px: float) -> np.ndarray:
    t = np.linspace(0.3, 1.6, 200)
    radius = length_px / 1.3
    return np.column_stack([900 + radius * np.cos(t), 500 - radius * np.sin(t)])


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
@pytest.mark.parametrize("length", [130.0, 300.0])
def test_pen_sized_hooks_are_dropped_on_short_strokes(seed, length):
    """A 9 px hook where the pen lands and a 12 px one where it lifts, on strokes of 130 and
    300 px (3% of them: 3.9 and 9 px): both are dropped and the stroke's ends are the clean
    ends within 3 px, its wobble (before: kept, the ends 9-13 px off on the 130 px stroke)."""
    clean = _arc(length)
    cond = condition_stroke(pen_drawn(clean, seed, hooks_px=(9.0, 12.0)))
    start, end = cond.hooks_px
    assert 6.0 < start < 16.0 and 9.0 < end < 16.5, cond.hooks_px
    assert np.linalg.norm(cond.points[0] - clean[0]) < 3.0
    assert np.linalg.norm(cond.points[-1] - clean[-1]) < 3.0


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 7, 8])
@pytest.mark.parametrize("reverse", [False, True])
def test_a_short_strokes_own_reversal_near_its_end_is_not_a_hook(seed, reverse):
    """A 65 px stroke out and back (a LaFAN1 hand's 7-frame path redrawn): the straight leg
    before the reversal turns the long chord after it, but the stroke does not turn where
    that leg ends, so no hook of a pen's size is cut off it (before the check: 12.6 px, a
    fifth of the stroke; what is cut is at most the noise of its first or last points)."""
    out = np.column_stack([np.linspace(916, 942, 14), np.linspace(562, 560, 14)])
    back = np.column_stack([np.linspace(942, 913, 16), np.linspace(560, 565.4, 16)])
    drawn = pen_drawn(np.vstack([out, back[1:]]), seed, top_speed=300.0, hooks_px=(0.0, 0.0),
                      reverse=reverse)
    cond = condition_stroke(drawn)
    assert max(cond.hooks_px) < 4.0, cond.hooks_px


FAST_PEN = dict(rate_hz=60.0, top_speed=1500.0, jitter_px=1.2, wobble_px=2.5,
                hooks_px=(0.0, 7.0), quantise=False)  # a fast pen: sparse, wobbly, a lift hook


def _frames(length_px: float) -> np.ndarray:
    """A path of 60 frames along a 75-degree arc `length_px` long (pixels)."""
    return sample_at(_arc(length_px), np.linspace(0.0, 1.0, 60))


@pytest.mark.parametrize("length,seed", [(250.0, 2), (250.0, 9), (250.0, 16), (120.0, 0),
                                         (120.0, 10), (120.0, 23)])
def test_a_wobbly_stroke_that_stops_short_says_so(length, seed):
    """A fast pen stopping 4% short of a 250 or 120 px path, 2.5 px of wobble at its end,
    its lift hook dropped: it reads as stopping 2.4-6.6% short and says so in one line
    (before: its end, 1.5-2.5 px off the path, did not 'meet' it within 20% of the ends'
    distance, about 2 px, so nothing was said: 6 of 30 such strokes at 250 px and 18 of 30
    at 120 px went unwarned; now none and 8)."""
    path = _frames(length)
    cond = condition_stroke(pen_drawn(sample_at(path, np.linspace(0.0, 0.96, 400)), seed,
                                      **FAST_PEN))
    u_b, u_e, s_b, s_e = register_ends(path, cond.points)
    assert (u_b, s_b, s_e) == (0.0, 0.0, 1.0) and 0.024 <= 1.0 - u_e <= 0.066, (u_e, s_e)
    notes = _registration_notes(path, cond.points)
    assert len(notes) == 1 and "short of its end" in notes[0], notes


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
@pytest.mark.parametrize("pen", ["clean", "tablet", "fast"])
def test_a_stroke_drawn_to_the_paths_ends_reads_no_gap(pen, seed):
    """The same 250 px path drawn to both ends: exactly, by a tablet (hooks, 1 px
    quantisation) and by the fast pen: no end reads short or past, nothing is said."""
    path = _frames(250.0)
    whole = sample_at(path, np.linspace(0.0, 1.0, 400))
    drawn = whole if pen == "clean" else pen_drawn(whole, seed) if pen == "tablet" \
        else pen_drawn(whole, seed, **FAST_PEN)
    cond = condition_stroke(drawn)
    assert register_ends(path, cond.points) == (0.0, 1.0, 0.0, 1.0)
    assert _registration_notes(path, cond.points) == []


@pytest.mark.parametrize("seed", [2, 9, 16])
def test_only_a_stroke_with_a_hands_jitter_is_read_as_wobbling_at_its_end(seed):
    """The wobbling-end meeting is for a hand's stroke: pen strokes read their jitter at
    0.6 px or more, over WOBBLE_JITTER_PX; a stroke read smoother (an SVG's cubic path
    flattened, 0.05-0.23 px on the strokes probe) keeps the strict meeting, its end as
    drawn (a MocapBank wrist SVG whose curve ends 5.6 px before the path's start read
    'stops 6.9% short' with it: that end is the curve's own)."""
    path = _frames(250.0)
    cond = condition_stroke(pen_drawn(sample_at(path, np.linspace(0.0, 0.96, 400)), seed,
                                      **FAST_PEN))
    assert cond.jitter_px >= WOBBLE_JITTER_PX
    assert register_ends(path, cond.points)[1] < 0.98
    assert register_ends(path, cond.points, wobble=False) == (0.0, 1.0, 0.0, 1.0)


@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("share", [0.96, 1.0])
def test_a_wave_drawn_fast_says_when_it_stops_short(share, seed, tmp_path):
    """The wave's hand path (dynamic space) redrawn by the fast pen: stopping 4% short, the
    edit says so in one line ('stops 4.5-5.4% short'; before: nothing, the end wobbled 2 px
    off the path); drawn to the end, nothing is said. Both exit ok."""
    draft, _ = clean_spec("wave_hand_dynamic")
    clean = np.asarray(draft["edits"][0]["stroke"], dtype=float)
    drawn = pen_drawn(sample_at(clean, np.linspace(0.0, share, 400)), seed, **FAST_PEN)
    draft["edits"][0]["stroke"] = drawn.tolist()
    spec = tmp_path / "wave.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    outcome = api.edit_clip(CASES["wave_hand_dynamic"].path, spec)
    assert outcome.report["edits"][0]["status"] == "ok"
    said = [w for w in outcome.report["warnings"] if "short of" in w or "past the path" in w]
    if share < 1.0:
        assert len(said) == 1 and "short of its end" in said[0], said
    else:
        assert said == [], said


PEN_CASES = ["jump_spine_line", "walk_hand_short", "elephant_neck_line", "mocapbank_wrist"]


@pytest.mark.parametrize("name", PEN_CASES)
def test_edits_from_pen_strokes_go_where_the_stroke_meant(name, tmp_path):
    """The team's reachable cases redrawn by a pen (a 9 px hook where it lands, 12 px where
    it lifts): both hooks are dropped, the edit exits ok with no warning and its target lies
    within 3 px of the exact stroke it was drawn over (1.0-2.2 px). Before, the hooks were
    kept: the elephant's neck line read 47% longer than the line and exited 3 at 8.6 px, the
    Mocapbank wrist path followed a hook 5.2 px off the stroke at exit 0, the jump's spine
    line and the walk's short hand path warned of a longer stroke and of timing."""
    if not available(name):
        pytest.skip(f"{CASES[name].path} not found")
    draft, motion = clean_spec(name)
    clean = np.asarray(draft["edits"][0]["stroke"], dtype=float)
    draft["edits"][0]["stroke"] = pen_drawn(clean, seed=11).tolist()
    spec = tmp_path / f"{name}_pen.yaml"
    spec.write_text(yaml.safe_dump(draft, default_flow_style=None, width=100))
    outcome = api.edit_clip(CASES[name].path, spec)
    e = outcome.report["edits"][0]
    f = figures(outcome, motion)
    assert f["status"] == "ok" and not outcome.report["warnings"], outcome.report["warnings"]
    assert min(e["stroke"]["hook_removed_px"].values()) > 6.0, e["stroke"]["hook_removed_px"]
    edited = np.asarray(e["edited_px"], dtype=float)
    if e["target"]["kind"] == "joint_path":
        first, last = e["shape_px"]["frames"]
        edited = edited[first - e["range"][0]:last - e["range"][0] + 1]
        meant = curve_distances(edited, clean).max()
    else:
        meant = shape_distances([edited], clean)["hausdorff"]
    assert meant < 3.0, meant
    assert f["new_euler_steps"] == 0 and f["outside_identical"], f
