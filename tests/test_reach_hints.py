"""What the missed-stroke warning tells a TD about the selection: a one-joint selection `[J]`
keeps J's parent in place (documented), so a stroke that needs the parent to move is out of
reach, and the exit-3 warning says so in the same line, with the selection that lets it
move."""

from __future__ import annotations

from .test_short_paths import _edit, _spec


def test_a_one_joint_selection_names_its_held_parent_when_the_stroke_is_missed(tmp_path):
    """The walk's hand redrawn with the shoulder turned 14 degrees: `[LeftHand]` turns only
    the forearm about the elbow, which stays, and misses the stroke (main at 76f072a said
    only `stroke not reached: Hausdorff distance ...`)."""
    edit = {"frame": 150, "select": ["LeftHand"], "range": [120, 180]}
    text, _, _ = _spec(edit, (("LeftArm", (0, 0, 1), 14.0),), "exact", view="side")
    outcome = _edit(tmp_path, text)
    e = outcome.report["edits"][0]
    assert e["status"] == "residual_over_limit", e["gate"]
    missed = [w for w in outcome.report["warnings"] if "stroke not reached" in w]
    assert len(missed) == 1, outcome.report["warnings"]
    assert missed[0].endswith("; LeftHand's parent LeftForeArm is held (a one-joint selection "
                              "keeps its parent in place): select [LeftArm, LeftHand] to let "
                              "it move"), missed[0]


def test_the_chain_the_hint_names_reaches_the_stroke(tmp_path):
    edit = {"frame": 150, "select": ["LeftArm", "LeftHand"],
            "target": {"joint_path": "LeftHand"}, "range": [120, 180]}
    text, _, _ = _spec(edit, (("LeftArm", (0, 0, 1), 14.0),), "exact", view="side")
    outcome = _edit(tmp_path, text)
    e = outcome.report["edits"][0]
    assert e["status"] == "ok", (e["gate"], outcome.report["warnings"])
    assert not [w for w in outcome.report["warnings"] if "is held" in w]
