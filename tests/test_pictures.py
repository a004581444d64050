"""Pictures (report/: svg, figure, space_picture, edit_picture, plots, player, html_page).

Hand-written dicts in the shapes `sketchimo space` and the edit report produce check the
structure (parsed with ElementTree): one group per candidate, the chosen one strong, speed
widths, t_c, escaping, fixed precision, determinism. Real edits of the sample motions check
the character: both poses, labels, ground, contacts, frame ticks, plots and the player's data.
"""

from __future__ import annotations

import base64
import copy
import dataclasses
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sketchimo_cli import api
from sketchimo_cli.brushes.line import LineFigures
from sketchimo_cli.brushes.retime import RetimeFigures
from sketchimo_cli.report.edit_picture import EditPicture
from sketchimo_cli.report.html_page import _contacts_table
from sketchimo_cli.report.labels import LabelPlacer
from sketchimo_cli.report.pictures import (
    edit_svg,
    html_report,
    index_page,
    space_svg,
    thumbnail_svg,
)
from sketchimo_cli.report.player import player_html, quantise
from sketchimo_cli.report.report import (
    EditReport,
    Gate,
    RunReport,
    _slid_warnings,
    edit_status,
    gate_worst,
    gated_residual,
)
from sketchimo_cli.report.svg import Style, nice_step, tick_text
from sketchimo_cli.solve import result as figs

ROOT = Path(__file__).resolve().parents[1]
NS = "{http://www.w3.org/2000/svg}"
ODD_NAME = 'Left<&>"Hand'


def _space(width: int = 1920, height: int = 1080) -> dict:
    """Four candidates, the joint path chosen. Its speed grows with the frame, so its segment
    widths must grow along the path; its vertex at frame 120 (index 4) is at (500, 300)."""
    s = height / 1080
    frames = list(range(116, 125))  # 9 vertices
    path = [[(300 + 50 * i) * s, (400 - 25 * i if i <= 4 else 300 + 25 * (i - 4)) * s]
            for i in range(9)]
    return {
        "edit": 0, "frame": 120, "camera": "side", "resolution": [width, height],
        "space": {"kind": "local", "frame_joint": "LeftShoulder", "dynamic": 0.0},
        "range": [116, 124],
        "candidates": [
            {"kind": "body_line", "joints": ["LeftArm", "LeftForeArm", ODD_NAME],
             "points_px": [[800 * s, 200 * s], [850 * s, 300 * s], [900 * s, 400 * s]],
             "depths": [3.0, 3.0, 3.0], "cost": 250.0, "reversed": False,
             "frames": [120, 120, 120]},
            {"kind": "joint_path", "joints": [ODD_NAME], "points_px": path,
             "depths": [3.0] * 9, "cost": 12.3, "reversed": False, "frames": frames,
             "speed": [10.0 * (i + 1) for i in range(9)]},
            {"kind": "average_path", "joints": ["Hips", "Spine"],
             "points_px": [[x, y + 200 * s] for x, y in path], "depths": [3.0] * 9,
             "cost": 99.5, "reversed": True, "frames": frames, "speed": [5.0] * 9},
            {"kind": "relational_line", "joints": [ODD_NAME, "RightHand"],
             "points_px": [[200 * s, 900 * s], [1400 * s, 950 * s]], "depths": [3.0, 3.0],
             "cost": 400.0, "reversed": False, "frames": [120, 120]},
        ],
        "chosen": 1,
        "stroke_px": [[x, y - 40 * s] for x, y in path],
        "correspondence": [{"vertex": i, "frame": f, "stroke_px": [x, y - 40 * s], "depth": 3.0}
                           for i, (f, (x, y)) in enumerate(zip(frames, path))],
    }


def _figures(i: int, after_max: float, kind: str = "joint_path", joints=(ODD_NAME,),
             frames: tuple[int, int] = (116, 124),
             held: list[figs.ContactRun] | None = None) -> figs.EditFigures:
    """Typed figures of an edit with the given residual (the rest zero or empty)."""
    zero = figs.OfHeight(0.0, 0.0)
    return figs.EditFigures(
        target=figs.TargetFigure(kind, list(joints)), candidates=[], chosen=0,
        range=list(frames),
        residual_px=figs.Residuals(figs.MeanMax(40.0, 41.25),
                                   figs.MeanMax(after_max / 2, after_max), [after_max] * 9),
        depth_change=figs.DepthChange(0.0, 0.0), max_joint_displacement=zero,
        moving_joints=["LeftArm", "LeftForeArm"], translated_joint=None,
        held_contacts=held or [], contact_drift=zero, limit_violations=figs.LimitFigures(0, 0.0),
        edited_px=[], per_frame=figs.PerFrame([], [], []),
        solver=figs.SolverFigures(f"converged-{i}", True, 3, 1))


def _entry(i: int, figures: figs.EditFigures, threshold: float = 3.0) -> EditReport:
    return EditReport(i, 120, "side", {"frame_joint": None, "dynamic": 0.0},
                      edit_status(figures, threshold), LineFigures(kind="line", level=3),
                      figures, Gate(*gated_residual(figures), threshold))


def _typed_report(figures: list[figs.EditFigures], threshold: float = 3.0,
                  inputs: dict | None = None) -> RunReport:
    edits = [_entry(i, f, threshold) for i, f in enumerate(figures)]
    inputs = {"clip": "walk.bvh", "clip_sha256": "a" * 64, "spec": "edits.yaml",
              "spec_sha256": "b" * 64} if inputs is None else inputs
    return RunReport(inputs, None, "default", [], threshold, "ok", "ok", edits, [], None, {})


def _edit(width: int = 1920, height: int = 1080) -> EditPicture:
    """The space of `_space` with the chosen path edited 39 px up, its figures typed."""
    space = _space(width, height)
    path = space["candidates"][1]["points_px"]
    figures = _figures(0, 2.6)
    figures.edited_px = [[x, y - 39.0 * height / 1080] for x, y in path]
    figures.per_frame = figs.PerFrame(list(range(116, 125)),
                                      [0.5, 0.7, 1.2, 2.0, 2.6, 1.9, 1.1, 0.8, 0.4],
                                      [0.0, 1.0, 3.0, 6.0, 8.0, 6.0, 3.0, 1.0, 0.0])
    figures.residual_px = figs.Residuals(figs.MeanMax(40.0, 41.25), figs.MeanMax(1.23, 2.6),
                                         figures.per_frame.residual_px)
    return EditPicture(space, _entry(0, figures))


def _report(after_max: tuple[float, ...] = (2.6, 5.5), threshold: float = 3.0) -> RunReport:
    return _typed_report([_figures(i, mx) for i, mx in enumerate(after_max)], threshold)


def _root(svg: str) -> ET.Element:
    return ET.fromstring(svg)


def _groups(root: ET.Element, cls: str) -> list[ET.Element]:
    return [g for g in root.iter(NS + "g") if cls in (g.get("class") or "").split()]


def _texts(el: ET.Element) -> list[str]:
    return ["".join(t.itertext()) for t in el.iter(NS + "text")]


def _scale(el: ET.Element, parents: dict) -> float:
    """The product of the scale() transforms above an element."""
    s = 1.0
    while el is not None:
        m = re.search(r"scale\(([\d.]+)\)", el.get("transform") or "")
        if m:
            s *= float(m.group(1))
        el = parents.get(el)
    return s


def _font_sizes_on_page(root: ET.Element) -> list[float]:
    """Every text's font size as shown on the page (its own or inherited size times the
    scale of the views it sits in)."""
    parents = {c: p for p in root.iter() for c in p}
    sizes = []
    for t in root.iter(NS + "text"):
        el, size = t, None
        while el is not None and size is None:
            size = el.get("font-size")
            el = parents.get(el)
        sizes.append(float(size or 16) * _scale(t, parents))
    return sizes


# --------------------------------------------------------------------------------------------
# hand-written dicts


def test_one_group_per_candidate_and_the_chosen_one_stands_out():
    root = _root(space_svg(_space()))
    cands = _groups(root, "candidate")
    assert [c.get("data-kind") for c in cands][-1] == "joint_path"  # the chosen one last
    assert len(cands) == 4
    chosen = [c for c in cands if c.get("data-chosen") == "true"]
    assert len(chosen) == 1 and chosen[0].get("stroke") == "#1450a8"
    assert chosen[0].find(NS + "polyline").get("class") == "halo"


def test_path_segments_are_wider_where_the_joint_is_faster():
    root = _root(space_svg(_space()))
    chosen = next(c for c in _groups(root, "candidate") if c.get("data-chosen") == "true")
    widths = [float(s.get("stroke-width")) for s in chosen.iter(NS + "line")]
    assert len(widths) == 8 and widths == sorted(widths) and widths[-1] > 3 * widths[0]


def test_a_dot_marks_every_frame_of_the_chosen_path():
    root = _root(edit_svg(_edit()))
    marks = {"original": NS + "line", "edited": NS + "circle"}  # input: bars beside the path
    for cls, tag in marks.items():
        ticks = next(g for g in _groups(root, "frame-ticks") if cls in g.get("class"))
        assert len(ticks.findall(tag)) == 9


def test_t_c_is_ringed_and_labelled_once():
    root = _root(edit_svg(_edit()))
    rings = _groups(root, "tc")
    assert len(rings) == 2 and all(r.get("data-frame") == "120" for r in rings)
    labels = [t for r in rings for t in _texts(r)]
    assert labels == ["t_c = 120"]  # the input's ring is not labelled again


def test_header_names_the_space_and_the_legend_every_candidate():
    texts = " ".join(_texts(_root(space_svg(_space()))))
    assert "local to LeftShoulder space" in texts
    for kind in ("body_line", "joint_path", "average_path", "relational_line"):
        assert kind in texts
    dyn = _space()
    dyn["space"] = {"kind": "global+dynamic", "frame_joint": None, "dynamic": 1.5}
    texts = " ".join(_texts(_root(space_svg(dyn))))
    assert "global + dynamic alpha 1.50 space" in texts and "root's motion" in texts


def test_joint_names_are_escaped_and_numbers_fixed():
    svg = space_svg(_space())
    _root(svg)  # parses
    assert "Left&lt;&amp;&gt;&quot;Hand" in svg or "Left&lt;&amp;&gt;\"Hand" in svg
    assert not re.search(r"\d[eE][+-]?\d", re.sub(r"#[0-9a-fA-F]{6}", "", svg))
    assert "-0.00" not in svg


def test_same_input_gives_identical_text():
    assert space_svg(_space()) == space_svg(copy.deepcopy(_space()))
    assert edit_svg(_edit()) == edit_svg(copy.deepcopy(_edit()))


def test_missing_optional_fields_still_draw():
    for broken in ({}, {"candidates": "x", "stroke_px": [[1, "a"], None]},
                   {"candidates": [{"kind": "joint_path", "points_px": [[float("nan"), 1]]}],
                    "chosen": 7, "resolution": [0, -1]}):
        _root(space_svg(broken))
        _root(edit_svg(EditPicture(broken, _entry(0, _figures(0, float("nan"))))))


def test_text_is_at_least_12_px_on_the_page():
    for svg in (space_svg(_space()), edit_svg(_edit())):
        sizes = _font_sizes_on_page(_root(svg))
        assert sizes and min(sizes) >= 12.0 - 1e-6


def test_axis_ticks_of_a_small_range_differ():
    for span in (0.004, 0.03, 0.7, 12.0, 900.0):
        step = nice_step(span, 4)
        labels = [tick_text(k * step, step) for k in range(5)]
        assert len(set(labels)) == 5, labels
    edit = _edit()
    per = edit.edit.figures.per_frame
    per.residual_px = [0.001 * v for v in per.residual_px]
    root = _root(edit_svg(edit))
    plot = _groups(root, "stroke-residual")[0]
    ticks = [t.text for t in plot.iter(NS + "text") if t.get("class") == "y-tick"]
    assert len(ticks) >= 3 and len(set(ticks)) == len(ticks)


def test_labels_do_not_overlap():
    placer = LabelPlacer(Style())
    placed = [placer.place(100.0, 100.0, "RightForeArm", 12.5) for _ in range(8)]
    boxes = placer.taken
    assert sum(p is not None for p in placed) == len(boxes) >= 6
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not (a[0] < b[0] + b[2] and b[0] < a[0] + a[2]
                        and a[1] < b[1] + b[3] and b[1] < a[1] + a[3])


def test_pin_and_twist_marks_escape_the_joint_name():
    figures = _edit().edit.figures
    figures.pins = [figs.PinFigure(joint=ODD_NAME, frames=[118, 122], at=None,
                                   orientation=False, weight=10.0,
                                   error=figs.PinError(0.5, 0.004, 120), met=False,
                                   px=[520.0, 310.0])]
    figures.twist = figs.TwistFigures(ODD_NAME, 30.0, False, 29.5, 0, 0.0,
                                      figs.OfHeight(0.0, 0.0), [[500.0, 300.0], [560.0, 320.0]])
    picture = EditPicture(_space(), _entry(0, figures))
    root = _root(edit_svg(picture))
    assert [g.get("data-joint") for g in _groups(root, "pin")] == [ODD_NAME]
    assert [g.get("data-joint") for g in _groups(root, "twist")] == [ODD_NAME]


def test_timing_brushes_get_a_speed_plot_with_brushed_frames_shaded():
    edit = _edit()
    edit.edit.brush = RetimeFigures(
        kind="retime", weight=2.0, radius_px=8.0, brushed_frames=[118, 119, 120, 121],
        speed_before=[10.0] * 9, speed_after=[10.0, 10, 10, 20, 20, 20, 20, 10, 10],
        mean_brushed_step_before=1.0, mean_brushed_step_after=2.0, max_distance_from_path=0.0)
    root = _root(edit_svg(edit))
    speed = [g for g in _groups(root, "plot") if "speed" in (g.get("class") or "")]
    assert len(speed) == 1
    shaded = _groups(speed[0], "shaded")[0].findall(NS + "rect")
    assert len(shaded) == 1  # one run of brushed frames
    assert {s.get("data-series") for s in _groups(speed[0], "series")} == {"before", "after"}
    assert not [g for g in _groups(_root(edit_svg(_edit())), "plot")
                if "speed" in (g.get("class") or "")]


def test_brushed_part_of_the_chosen_path_is_banded():
    space = _space()
    space["brushed"] = [False, False, True, True, True, False, True, True, False]
    bands = _groups(_root(space_svg(space)), "brushed")
    assert len(bands) == 1 and len(bands[0].findall(NS + "line")) == 3


def test_html_report_is_self_contained():
    from sketchimo_cli import __version__

    page = html_report(_report(), [_edit(), _edit()])
    links = re.findall(r"https?://[^\s\"'<>]*", page)
    assert set(links) == {"http://www.w3.org/2000/svg"}
    assert "<link" not in page and "src=" not in page
    assert f"<dd>{__version__}</dd>" in page and "walk.bvh" in page and "a" * 64 in page
    assert ODD_NAME not in page
    root = ET.fromstring(page.split("\n", 1)[1])
    assert root.tag == "html"


def _summary_rows(page: str) -> list[ET.Element]:
    root = ET.fromstring(page.split("\n", 1)[1])
    table = next(t for t in root.iter("table") if t.get("class") == "summary")
    return list(table.find("tbody"))


def test_html_summary_marks_fails_and_says_what_each_edit_was_solved_on():
    rows = _summary_rows(html_report(_report(), []))
    assert [r.get("class") for r in rows] == ["pass", "fail"]  # default threshold 3 px
    cells = ["".join(c.itertext()) for c in rows[1]]
    assert cells[0] == "1" and cells[-1] == "FAIL" and cells[-3] == "converged-1"
    assert cells[-2] == "residual over limit"
    assert cells[9:12] == ["max residual (residual_px.after.max)", "5.50", "3.00"]
    assert cells[4] == "the result of edit 0"
    assert cells[5:9] == ["40.00", "41.25", "2.75", "5.50"]
    rows = _summary_rows(html_report(_report(threshold=6.0), []))
    assert [r.get("class") for r in rows] == ["pass", "pass"]


def _shaped(after_max: float, hausdorff: float) -> figs.EditFigures:
    """A line-brush path of 9 full-weight frames: gated on its Hausdorff distance, whatever
    its largest per-vertex residual (the eased range ends)."""
    figures = _figures(0, after_max)
    figures.shape_px = figs.ShapeMatch(hausdorff, hausdorff / 3, [116, 124],
                                       figs.EasedEnds(0, 0.0, 0.0))
    return figures


def _page_text(page: str) -> str:
    return " ".join("".join(ET.fromstring(page.split("\n", 1)[1]).itertext()).split())


def test_html_verdict_is_the_gate_the_exit_code_judges_not_the_residual():
    """Bug 3 of the hand-drawn judge: an edit at exit 0 (Hausdorff 1.31 px against 3 px)
    whose eased ends leave a per-vertex residual of 18.55 px was shown FAIL ("1 failing
    (after max residual above 3.00 px)"); the page never said Hausdorff."""
    report = _typed_report([_shaped(18.55, 1.31)])
    assert report.edits[0].status == "ok"
    page = html_report(report, [])
    rows = _summary_rows(page)
    assert [r.get("class") for r in rows] == ["pass"]
    text = _page_text(page)
    assert "1 edit, 0 failing" in text and "FAIL" not in text
    assert "Hausdorff distance 1.31 px <= 3 px" in text and "exit 0" in text
    assert "Hausdorff distance (shape_px.hausdorff)" in text
    # and the other way: residuals under the limit, the shape missed
    report = _typed_report([_shaped(2.0, 4.9)])
    assert report.edits[0].status == "residual_over_limit"
    page = html_report(report, [])
    assert [r.get("class") for r in _summary_rows(page)] == ["fail"]
    text = _page_text(page)
    assert "1 edit, 1 failing" in text and "Hausdorff distance 4.90 px > 3 px" in text
    svg = edit_svg(EditPicture(_space(), _entry(0, _shaped(2.0, 4.9))))
    head = " ".join(_texts(_root(svg)))
    assert "gate: Hausdorff distance 4.90 px > 3 px" in head and "FAIL" in head
    thumb = _root(thumbnail_svg(EditPicture(_space(), _entry(0, _shaped(18.55, 1.31)))))
    assert thumb.find(NS + "title").text == ("edit 0: gate: Hausdorff distance 1.31 px <= 3 px;"
                                             " status ok: pass")


def test_a_nan_gated_figure_fails():
    assert edit_status(_figures(0, float("nan")), 3.0) == "residual_over_limit"


def test_gate_worst_names_the_frames_where_the_stroke_is_missed():
    figures = _shaped(7.0, 6.0)
    frames = list(range(116, 125))
    figures.per_frame = figs.PerFrame(frames, [0.0] * 9, [0.0] * 9)
    lifted = {119: 4.0, 120: 6.0, 121: 3.5}
    figures.edited_px = [[10.0 * k, lifted.get(f, 0.0)] for k, f in enumerate(frames)]
    figures.stroke = figs.StrokeFigures([], [[0.0, 0.0], [80.0, 0.0]], 0.0, 0.0,
                                        figs.HookLengths(0.0, 0.0), "timing")
    worst = gate_worst(figures, "shape_px.hausdorff", 3.0, 120)
    assert (worst.frame, worst.frames, worst.joint) == (120, [119, 121], None)
    assert str(worst) == "at frame 120, frames 119-121 over the limit"
    line = _figures(0, 9.0, "relational_line", ["LeftHand", "RightHand"])
    line.residual_px.per_vertex_after = [2.0, 9.0]
    worst = gate_worst(line, "residual_px.after.max", 3.0, 120)
    assert (worst.frame, worst.joint, str(worst)) == (120, "RightHand",
                                                      "near RightHand (frame 120)")


class _Centimetres:
    def units_guess(self) -> str:
        return "centimetres"


def test_a_held_contact_that_slid_is_told_not_called_held():
    """Bug 12: toe contacts `held: true` slid 4.4-7.3% of the height at exit 0. Each listed
    contact says whether it was held and whether it stayed; a held one that slid warns."""
    figures = _figures(0, 1.0)
    figures.contacts = [figs.ContactFigure("LeftToeBase", 654, 774, True, 12.7, 0.0728),
                        figs.ContactFigure("RightToeBase", 652, 772, True, 0.1, 0.0006),
                        figs.ContactFigure("LeftFoot", 654, 769, False, 16.6, 0.095)]
    assert [c.stayed for c in figures.contacts] == [False, True, False]
    assert _slid_warnings("edits[0]", figures, _Centimetres(), []) == [
        "edits[0]: contact LeftToeBase 654-774 is held but slid 12.7 cm (7.3% of height, "
        "over the 1% a contact may move and stay): the stroke pulls the held foot"]
    told = ["edits[0]: LeftToeBase's contact (frames 654-774) below the drawn end of the "
            "line slides 7.3% of the height: ..."]
    assert _slid_warnings("edits[0]", figures, _Centimetres(), told) == []
    rows = _contacts_table({"contacts": [
        {"joint": "LeftToeBase", "first": 654, "last": 774, "held": True, "state": "held",
         "drift": 12.7, "drift_of_height": 0.0728, "stayed": False, "drift_text": "12.7 cm"},
        {"joint": "RightToeBase", "first": 652, "last": 772, "held": True, "state": "held",
         "drift": 0.1, "drift_of_height": 0.0006, "stayed": True, "drift_text": "0.1 cm"}]})
    table = ET.fromstring("".join(rows))
    cells = [["".join(td.itertext()) for td in tr] for tr in table.find("tbody")]
    assert cells[0][2:] == ["held (constrained) by the solve, but it did not stay",
                            "12.7 cm (7.28% of height)",
                            "no: slid over 1% of height while held"]
    assert cells[1][2:] == ["held in place by the solve", "0.1 cm (0.06% of height)", "yes"]


def test_edit_svg_legend_names_the_stroke_as_drawn_and_as_conditioned():
    picture = _edit()
    legend = " ".join(_texts(_root(edit_svg(picture))))
    assert "stroke as drawn" in legend and "conditioned stroke" not in legend
    picture.space["conditioned_stroke_px"] = [[x, y + 2.0] for x, y in
                                              picture.space["stroke_px"]]
    root = _root(edit_svg(picture))
    legend = " ".join(_texts(root))
    assert "stroke as drawn" in legend and "conditioned stroke" in legend
    assert _groups(root, "conditioned-stroke")
    assert "conditioned stroke" in " ".join(_texts(_root(space_svg(picture.space))))


def test_html_report_without_inputs_or_figures():
    page = html_report(_typed_report([_figures(0, float("nan"), "body_line", ["A"], (1, 2))],
                                     inputs={}), [])
    assert "no figure" in page and "sha256" not in page
    assert _summary_rows(page)[0].get("class") == "fail"


def test_quantised_poses_decode_within_a_step():
    frames = [[[10.0, 20.0], None, [1000.123, 5.5]], [[12.5, 7.25], [3.0, 4.0], None]]
    step = 0.05
    raw = base64.b64decode(quantise(frames, (0.0, 0.0), step))
    vals = [int.from_bytes(raw[i:i + 2], "little") for i in range(0, len(raw), 2)]
    assert len(vals) == 12 and vals[2:4] == [65535, 65535]
    assert abs(vals[4] * step - 1000.123) <= step / 2 and abs(vals[9] * step - 4.0) < 1e-9


def _synthetic_figure(frames: int, joints: int) -> dict:
    import math

    parents = [-1] + [j - 1 for j in range(1, joints)]

    def pose(f: int, dx: float) -> list:
        return [[500 + dx + 30 * math.sin(0.1 * f + j), 200 + 12 * j] for j in range(joints)]

    return {"joints": [f"J{j}" for j in range(joints)], "parents": parents,
            "frames": [0, frames - 1], "t_c": frames // 2, "range": [5, frames - 6],
            "fps": 60.0, "height": 170.0,
            "camera": {"name": "c", "input": [pose(f, 0) for f in range(frames)],
                       "edited": [pose(f, 7) for f in range(frames)]},
            "side": {"input": [pose(f, 0) for f in range(frames)],
                     "edited": [pose(f, 3) for f in range(frames)], "ground": 900.0}}


def test_player_of_a_600_frame_60_joint_clip_stays_under_a_megabyte_and_a_half():
    html = player_html(_synthetic_figure(600, 60), "big")
    assert len(html.encode()) < 1_500_000
    assert html == player_html(_synthetic_figure(600, 60), "big")


def test_batch_index_has_a_row_per_job_with_its_link():
    page = index_page([{"name": "a", "status": "ok", "report": "a/report.html",
                        "thumbnail": "<svg xmlns=\"http://www.w3.org/2000/svg\"></svg>",
                        "residual_before": 30.0, "residual_after": 0.5, "seconds": 1.25},
                       {"name": "b<", "status": "failed", "error": "bad spec", "report": None}])
    root = ET.fromstring(page.split("\n", 1)[1])
    rows = list(next(t for t in root.iter("table")).find("tbody"))
    assert len(rows) == 2
    assert [a.get("href") for a in rows[0].iter("a")] == ["a/report.html"]
    assert "b<" in "".join(rows[1].itertext()) and "bad spec" in "".join(rows[1].itertext())


def test_batch_index_shows_each_edits_gate():
    page = index_page([{"name": "a", "status": "ok", "report": None, "residual_before": 30.0,
                        "residual_after": 1.31,
                        "gate": "edit 0: Hausdorff distance 1.31 px <= 3 px, ok"}])
    root = ET.fromstring(page.split("\n", 1)[1])
    heads = ["".join(th.itertext()) for th in root.iter("th")]
    assert "largest gated figure after px" in heads and "gate per edit" in heads
    assert "Hausdorff distance 1.31 px <= 3 px" in _page_text(page)


# --------------------------------------------------------------------------------------------
# real edits of the sample motions


@pytest.fixture(scope="module")
def raised(tmp_path_factory):
    """The demo edit (the waving hand raised): its outcome and pictures."""
    out = tmp_path_factory.mktemp("raise")
    outcome = api.edit_clip(ROOT / "sample_motions" / "wave.bvh",
                            ROOT / "stroke_specs" / "examples" / "wave_hand_raise.yaml",
                            out / "e.bvh")
    return outcome, api.edit_pictures(outcome)


def test_the_demo_edit_is_visibly_an_edit(raised):
    outcome, _ = raised
    before = outcome.report["edits"][0]["residual_px"]["before"]
    assert before["max"] > 20.0 and before["mean"] > 10.0  # tens of px, not a nudge
    assert outcome.report["edits"][0]["residual_px"]["after"]["max"] < 3.0


def test_the_whole_skeleton_is_drawn_before_and_after(raised):
    outcome, pictures = raised
    root = _root(edit_svg(pictures[0]))
    n = len(outcome.run.motion.skeleton)
    cam = _groups(root, "camera-view")[0]
    for which in ("input", "edited"):
        pose = [g for g in _groups(cam, "pose") if which in g.get("class").split()][0]
        assert len(pose.findall(NS + "circle")) == n
        assert len(pose.findall(NS + "line")) == n - 1
    assert len(_groups(cam, "onion")[0].findall(NS + "g")) >= 4
    assert _groups(cam, "ground")
    labels = _texts(_groups(cam, "joint-labels")[0])
    assert "RightHand" in labels and "RightShoulder" in labels and "RightArm" in labels
    assert _groups(root, "side-view")


def test_the_picture_is_framed_on_the_character(raised):
    _, pictures = raised
    root = _root(edit_svg(pictures[0]))
    content = _groups(_groups(root, "camera-view")[0], "view-content")[0]
    x, y, w, h = (float(v) for v in content.get("data-box").split())
    assert w < 0.8 * 1920 and h < 1080  # not the whole image
    box = (x, y, x + w, y + h)
    for px, py in pictures[0].space["stroke_px"]:
        assert box[0] <= px <= box[2] and box[1] <= py <= box[3]


def test_contacts_are_listed_only_where_they_touch_the_range(raised):
    outcome, pictures = raised
    fig = pictures[0].figure
    first, last = pictures[0].space["range"]
    assert all(c["first"] <= last and c["last"] >= first for c in fig["contacts"])
    assert {c["state"] for c in fig["contacts"]} <= {"held", "free", "untouched"}


def test_report_html_is_deterministic_and_single_file(raised, tmp_path):
    outcome, _ = raised
    page = api.html_page(outcome)
    assert page == api.html_page(outcome)
    assert page.count('<div class="player"') == 1 and page.count("<script>") == 1
    assert "<noscript>" in page


@pytest.mark.parametrize("spec", sorted(p.name for p in (ROOT / "stroke_specs" / "examples")
                                        .glob("*.yaml")))
def test_every_example_gets_a_report_with_its_character(spec):
    text = (ROOT / "stroke_specs" / "examples" / spec).read_text()
    clip = re.search(r"Clip: sample_motions/(\w+\.bvh)", text)
    if clip is None:
        pytest.skip(f"{spec} names no sample clip")
    outcome = api.edit_clip(ROOT / "sample_motions" / clip.group(1),
                            ROOT / "stroke_specs" / "examples" / spec)
    page = api.html_page(outcome)
    root = ET.fromstring(page.split("\n", 1)[1])
    assert root.tag == "html"
    n_edits = len(outcome.report["edits"])
    assert page.count('<div class="player"') == n_edits + (1 if n_edits > 1 else 0)
    assert page.count('class="pose edited"') >= 2 * n_edits


def test_a_small_target_gets_a_detail_panel_marked_on_the_view(raised):
    _, pictures = raised
    root = _root(edit_svg(pictures[0]))
    details = _groups(root, "detail-view")
    assert len(details) == 1
    mark = next(r for r in root.iter(NS + "rect") if r.get("class") == "detail-mark")
    box = [float(mark.get(k)) for k in ("x", "y", "width", "height")]
    for px, py in pictures[0].space["stroke_px"]:
        assert box[0] <= px <= box[0] + box[2] and box[1] <= py <= box[1] + box[3]
    kinds = [g.get("data-kind") for g in _groups(details[0], "edited")]
    assert "joint_path" in kinds


def test_held_contacts_row_lists_only_those_overlapping_the_range():
    held = [figs.ContactRun("LeftFoot", f, f + 10) for f in range(0, 400, 20)]
    page = html_report(_typed_report([_figures(0, 2.6, held=held)]), [])
    row = re.search(r"<td>held_contacts</td><td>([^<]*)</td>", page).group(1)
    assert row.startswith("1 overlap the range (of 20 held over the clip): LeftFoot 120-130")


def test_space_svg_draws_the_character_and_its_json_leaves_it_out(tmp_path):
    from click.testing import CliRunner

    from sketchimo_cli.cli import main

    spec = ROOT / "stroke_specs" / "examples" / "wave_local_arc.yaml"
    result = CliRunner().invoke(main, ["space", str(ROOT / "sample_motions" / "wave.bvh"),
                                       str(spec), "-o", str(tmp_path / "s.json"), "--svg",
                                       str(tmp_path / "s.svg")])
    assert result.exit_code == 0, result.output
    assert "figure" not in (tmp_path / "s.json").read_text()
    root = _root((tmp_path / "s.svg").read_text())
    poses = [g for g in _groups(root, "pose") if "onion" not in g.get("class")]
    # the one pose the edit receives (nothing is solved yet), in the camera and side views
    assert [g.get("class") for g in poses] == ["pose input", "pose input"]
    texts = " ".join(_texts(root))
    assert "local to RightShoulder space" in texts and "in the world" in texts
    assert root.findall(f".//{NS}polyline[@class='world-path world_input']")


def _broken_figures() -> list[dict]:
    good = _synthetic_figure(12, 4)
    variants = [{}, {"joints": [], "parents": [], "frames": [0, -1], "t_c": 0},
                {**good, "camera": {"input": [[None] * 4] * 12, "edited": [[None] * 4] * 12}},
                {**good, "parents": [5, "x", None, -7]},
                {**good, "frames": "0-11"}, {**good, "t_c": 99}, {**good, "range": None},
                {**good, "side": {"input": [], "edited": [], "ground": "low"}},
                {**good, "contacts": [{"joint": "J1", "first": "a"}, None, 3]},
                {**good, "camera": {**good["camera"], "ground": [[float("nan"), 1.0]]}}]
    one = _synthetic_figure(3, 1)  # a single joint: no bones at all
    variants.append(one)
    return variants


@pytest.mark.parametrize("index", range(11))
def test_malformed_figures_still_draw(index):
    fig = _broken_figures()[index]
    edit = dataclasses.replace(_edit(), figure=fig)
    _root(edit_svg(edit))
    _root(space_svg({**_space(), "figure": fig}))
    html = player_html(fig, "p")
    assert html == "" or html.count('class="player"') == 1
    page = html_report(_report(), [edit, edit], fig)
    ET.fromstring(page.split("\n", 1)[1])


def test_a_body_lines_ends_read_to_its_length_are_drawn_and_named():
    """A body line's stroke read continued at one end (+12.4 px) and trimmed at the other
    (-8.0 px) to the line's length (sketch.plan's line_ends): the legend names each end read
    by 1 px or more and how the picture shows it, the continuation is dashed; an end read
    under 1 px is not named. Before, the legend said only 'smoothed, its hooks cut' and the
    continuation was drawn like the rest. No reading: the same picture as without the key."""
    def space(ends=None) -> dict:
        out = _space()
        out["chosen"] = 0
        out["stroke_px"] = [[800.0, 210.0], [850.0, 300.0], [896.0, 392.0]]
        out["conditioned_stroke_px"] = [[804.0, 218.0], [850.0, 300.0], [901.5, 403.0]]
        if ends is not None:
            out["line_ends"] = {"start_px": ends[0], "end_px": ends[1],
                                "start_joint": "LeftArm", "end_joint": "LeftHand",
                                "warn_px": 1.0}
        return out

    for draw in (space_svg, lambda s: edit_svg(EditPicture(s, _edit().edit))):
        plain = draw(space())
        assert draw(space((0.0, 0.0))) == plain
        assert 'class="continued"' not in plain
        for ends, named, absent in (((-8.0, 12.4), ["its LeftArm end read 8.0 px shorter",
                                                     "its LeftHand end read 12.4 px longer",
                                                     "dashed: continued", "red alone"], []),
                                    ((0.7, 12.4), ["its LeftHand end read 12.4 px longer",
                                                   "dashed: continued"],
                                     ["LeftArm end", "0.7 px", "red alone"])):
            svg = draw(space(ends))
            root = _root(svg)
            texts = re.sub(r"\s+", " ", " ".join(_texts(root)))
            assert "smoothed, its hooks cut, " in texts, texts
            for words in named:
                assert words in texts, (words, texts)
            for words in absent:
                assert words not in texts, (words, texts)
            cond = _groups(root, "conditioned-stroke")
            dashed = [p for g in cond for p in g.iter(NS + "polyline")
                      if p.get("class") == "continued"]
            assert len(dashed) == (2 if ends[0] >= 1.0 else 1), svg
            assert dashed[-1].get("stroke-dasharray"), svg
            assert draw(space(ends)) == svg
        # Sub-pixel readings only: jitter, the picture as if nothing was read.
        assert draw(space((0.7, -0.4))) == plain
