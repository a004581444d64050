"""Pictures (report/pictures.py): SVG sketch spaces and edits, and the HTML report.

The inputs are small dicts written by hand, in the shapes `sketchimo space` and the edit report
produce. The checks are structural (parsed with ElementTree): sizes, one group per candidate,
which is highlighted, drawing order, speed-dependent widths, the t_c mark, escaping,
self-containedness and byte-identical output for the same input.
"""

from __future__ import annotations

import copy
import re
import xml.etree.ElementTree as ET

import pytest

from sketchimo_cli.report.pictures import edit_svg, html_report, space_svg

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


def _edit(width: int = 1920, height: int = 1080) -> dict:
    edit = _space(width, height)
    path = edit["candidates"][1]["points_px"]
    edit["edited_px"] = [[x, y - 39.0 * height / 1080] for x, y in path]
    edit["edited_speed"] = [3.0 * (i + 1) for i in range(9)]
    frames = list(range(116, 125))
    edit["per_frame"] = {"frames": frames,
                         "residual_px": [0.5, 0.7, 1.2, 2.0, 2.6, 1.9, 1.1, 0.8, 0.4],
                         "displacement": [0.0, 1.0, 3.0, 6.0, 8.0, 6.0, 3.0, 1.0, 0.0]}
    edit["residual_px"] = {"before": {"mean": 40.0, "max": 41.25},
                           "after": {"mean": 1.23, "max": 2.6}}
    return edit


def _report(after_max: tuple[float, ...] = (2.6, 5.5), threshold: float | None = None) -> dict:
    edits = []
    for i, mx in enumerate(after_max):
        edits.append({"target": {"kind": "joint_path", "joints": [ODD_NAME]},
                      "range": [116, 124],
                      "residual_px": {"before": {"mean": 40.0, "max": 41.25},
                                      "after": {"mean": mx / 2, "max": mx},
                                      "per_vertex_after": [mx] * 9},
                      "solver": {"status": f"converged-{i}"},
                      "moving_joints": ["LeftArm", "LeftForeArm"]})
    report = {"tool": {"version": "9.8.7"},
              "inputs": {"clip": "walk.bvh", "clip_sha256": "a" * 64,
                         "spec": "edits.yaml", "spec_sha256": "b" * 64},
              "edits": edits}
    if threshold is not None:
        report["max_residual_px"] = threshold
    return report


def _root(svg: str) -> ET.Element:
    return ET.fromstring(svg)


def _drawn(root: ET.Element) -> list[ET.Element]:
    """Top-level drawn elements (the title is not drawn)."""
    return [el for el in root if el.tag != NS + "title"]


def _groups(root: ET.Element, cls: str) -> list[ET.Element]:
    return [g for g in root.iter(NS + "g") if g.get("class") == cls]


def _texts(el: ET.Element) -> list[str]:
    return ["".join(t.itertext()) for t in el.iter(NS + "text")]


@pytest.mark.parametrize("size", [(1920, 1080), (640, 360)])
def test_space_svg_has_the_camera_image_size(size):
    root = _root(space_svg(_space(*size)))
    assert root.tag == NS + "svg"
    assert root.get("width") == str(size[0]) and root.get("height") == str(size[1])
    assert root.get("viewBox") == f"0 0 {size[0]} {size[1]}"
    frame = [r for r in root.iter(NS + "rect") if r.get("class") == "image-frame"]
    assert len(frame) == 1


def test_one_group_per_candidate_and_the_chosen_one_stands_out():
    space = _space()
    root = _root(space_svg(space))
    groups = _groups(root, "candidate")
    assert sorted(int(g.get("data-index")) for g in groups) == [0, 1, 2, 3]
    assert [g.get("data-kind") for g in sorted(groups, key=lambda g: int(g.get("data-index")))] \
        == [c["kind"] for c in space["candidates"]]
    chosen = [g for g in groups if g.get("data-chosen") == "true"]
    assert len(chosen) == 1 and chosen[0].get("data-index") == "1"
    others = {g.get("stroke") for g in groups if g.get("data-chosen") == "false"}
    assert len(others) == 1 and chosen[0].get("stroke") not in others
    assert groups[-1] is chosen[0]  # the chosen one is drawn over the muted ones


def test_candidate_styles_follow_their_kind():
    root = _root(space_svg(_space()))
    by_kind = {g.get("data-kind"): g for g in _groups(root, "candidate")}
    body = by_kind["body_line"]
    assert len([c for c in body.iter(NS + "circle") if c.get("class") == "joint"]) == 3
    rel = by_kind["relational_line"]
    assert any(p.get("stroke-dasharray") for p in rel.iter(NS + "polyline"))
    path = by_kind["joint_path"]
    assert len([ln for ln in path.iter(NS + "line") if ln.get("class") == "seg"]) == 8


def test_stroke_is_drawn_last_with_a_start_dot():
    root = _root(space_svg(_space()))
    last = _drawn(root)[-1]
    assert last.tag == NS + "g" and last.get("class") == "stroke"
    start = [c for c in last.iter(NS + "circle") if c.get("class") == "start"]
    assert len(start) == 1
    assert (float(start[0].get("cx")), float(start[0].get("cy"))) == (300.0, 360.0)
    assert any(p.get("class") == "arrow" for p in last.iter(NS + "polygon"))


@pytest.mark.parametrize("size", [(1920, 1080), (640, 360)])
def test_path_segments_are_wider_where_the_joint_is_faster(size):
    root = _root(space_svg(_space(*size)))
    path = next(g for g in _groups(root, "candidate") if g.get("data-kind") == "joint_path")
    widths = [float(ln.get("stroke-width")) for ln in path.iter(NS + "line")
              if ln.get("class") == "seg"]
    assert len(widths) == 8
    assert all(a < b for a, b in zip(widths, widths[1:]))
    if size == (1920, 1080):  # 1.5..8 px over the path's own speed range at 1080 px
        assert widths[0] > 1.5 and widths[-1] < 8.0
        assert widths[-1] - widths[0] == pytest.approx(6.5 * 7 / 8, abs=0.02)
    # equal speeds (the average path) give one width
    avg = next(g for g in _groups(root, "candidate") if g.get("data-kind") == "average_path")
    assert len({ln.get("stroke-width") for ln in avg.iter(NS + "line")
                if ln.get("class") == "seg"}) == 1


def test_t_c_is_ringed_and_labelled_on_path_candidates():
    root = _root(space_svg(_space()))
    marks = _groups(root, "tc")
    assert len(marks) == 2  # joint path and average path, not body or relational lines
    chosen_mark = marks[-1]
    assert chosen_mark.get("data-vertex") == "4"
    ring = next(chosen_mark.iter(NS + "circle"))
    assert (float(ring.get("cx")), float(ring.get("cy"))) == (500.0, 300.0)
    assert _texts(chosen_mark) == ["t_c = 120"]


def test_t_c_falls_back_to_the_range_when_frames_are_absent():
    space = _space()
    for cand in space["candidates"]:
        cand.pop("frames")
    root = _root(space_svg(space))
    assert [g.get("data-vertex") for g in _groups(root, "tc")] == ["4", "4"]


def test_legend_names_every_candidate_and_the_space():
    root = _root(space_svg(_space()))
    legend = " ".join(_texts(_groups(root, "legend")[0]))
    for text in ("edit 0", "camera side", "t_c = 120", "space local", "LeftShoulder",
                 "116-124", "body_line cost 250.00", "joint_path cost 12.30 (chosen)",
                 "average_path cost 99.50 reversed", "relational_line cost 400.00"):
        assert text in legend


def test_joint_names_are_escaped():
    svg = space_svg(_space())
    assert "Left&lt;&amp;&gt;&quot;Hand" in svg or "Left&lt;&amp;&gt;\"Hand" in svg
    assert ODD_NAME not in svg
    root = _root(svg)
    legend = " ".join(_texts(_groups(root, "legend")[0]))
    assert ODD_NAME in legend
    assert any(g.get("data-joints") == ODD_NAME for g in _groups(root, "candidate"))


def test_numbers_have_fixed_precision_and_no_exponents():
    space = _space()
    space["candidates"][1]["points_px"][0] = [1e-9, 123456789.123456]
    svg = space_svg(space)
    numbers = re.findall(r'="(-?[0-9][0-9.eE+-]*)"', svg)
    assert numbers and not any("e" in n.lower() for n in numbers)
    assert 'x1="0.00" y1="123456789.12"' in svg
    assert "-0.00" not in svg


def test_same_input_gives_identical_text():
    assert space_svg(_space()) == space_svg(copy.deepcopy(_space()))
    assert edit_svg(_edit()) == edit_svg(copy.deepcopy(_edit()))
    report = _report()
    svgs = [edit_svg(_edit()), edit_svg(_edit())]
    assert html_report(report, svgs) == html_report(copy.deepcopy(report), list(svgs))


def test_missing_optional_fields_still_draw():
    space = _space(640, 360)
    for cand in space["candidates"]:
        cand.pop("speed", None)
        cand.pop("frames", None)
    space.pop("correspondence")
    space["chosen"] = None
    space["candidates"][0]["points_px"][1] = [float("nan"), 3.0]
    root = _root(space_svg(space))
    assert len(_groups(root, "candidate")) == 4
    assert all(g.get("data-chosen") == "false" for g in _groups(root, "candidate"))
    assert _drawn(root)[-1].get("class") == "stroke"
    bare = _root(space_svg({"edit": 3, "candidates": [], "stroke_px": [[10, 10], [50, 60]]}))
    assert bare.get("viewBox").startswith("0 0 ")


@pytest.mark.parametrize("size", [(1920, 1080), (640, 360)])
def test_text_scales_with_the_image_but_stays_legible(size):
    root = _root(space_svg(_space(*size)))
    legend = _groups(root, "legend")[0]
    font = float(legend.get("font-size"))
    assert font >= 9.0
    assert font == pytest.approx(max(9.0, 15.0 * size[1] / 1080))


def test_edit_svg_layout():
    edit = _edit()
    root = _root(edit_svg(edit))
    assert root.get("width") == "1920"
    view = root.get("viewBox").split()
    assert view[:3] == ["0", "0", "1920"] and float(view[3]) > 1080
    assert root.get("height") == view[3]
    classes = [el.get("class") for el in _drawn(root)]
    assert classes.index("original") < classes.index("edited") < classes.index("plot")
    edited = _groups(root, "edited")[0]
    original = _groups(root, "original")[0]
    assert edited.get("stroke") != original.get("stroke")
    widths = [float(ln.get("stroke-width")) for ln in edited.iter(NS + "line")
              if ln.get("class") == "seg"]
    assert len(widths) == 8 and all(a < b for a, b in zip(widths, widths[1:]))
    # one speed scale for both: the original is faster here, so drawn wider at its end
    orig_widths = [float(ln.get("stroke-width")) for ln in original.iter(NS + "line")
                   if ln.get("class") == "seg"]
    assert orig_widths[-1] > widths[-1]
    assert any("t_c = 120" in t for t in _texts(root))
    assert ODD_NAME not in edit_svg(edit)


def test_edit_svg_plot_and_caption():
    root = _root(edit_svg(_edit()))
    plot = _groups(root, "plot")[0]
    texts = " ".join(_texts(plot))
    assert "before: mean 40.00 / max 41.25 px" in texts
    assert "after: mean 1.23 / max 2.60 px" in texts
    assert "frame" in texts and "stroke residual (px)" in texts
    assert "max joint displacement (file units)" in texts
    assert "max 2.60 px @ frame 120" in texts and "min 0.40 px @ frame 124" in texts
    assert "max 8.00 @ frame 120" in texts and "min 0.00 @ frame 116" in texts
    series = {g.get("data-series") for g in _groups(plot, "series")}
    assert series == {"residual", "displacement"}
    # the plot lies below the image
    area = next(r for r in plot.iter(NS + "rect") if r.get("class") == "plot-area")
    assert float(area.get("y")) > 1080


def test_edit_svg_without_per_frame_figures():
    edit = _edit(640, 360)
    edit.pop("per_frame")
    edit.pop("edited_speed")
    root = _root(edit_svg(edit))
    assert "no per-frame figures" in " ".join(_texts(root))
    assert _groups(root, "edited")


def test_html_report_is_self_contained_and_holds_every_svg():
    svgs = [edit_svg(_edit()), space_svg(_space())]
    page = html_report(_report(), svgs)
    for svg in svgs:
        assert svg.strip() in page
    links = re.findall(r"https?://[^\s\"'<>]*", page)
    assert set(links) == {"http://www.w3.org/2000/svg"}
    assert "<script" not in page and "<link" not in page and "src=" not in page
    assert "9.8.7" in page and "walk.bvh" in page and "a" * 64 in page and "b" * 64 in page
    assert ODD_NAME not in page
    # well-formed apart from the doctype, so structure can be checked
    root = ET.fromstring(page.split("\n", 1)[1])
    assert root.tag == "html"


def _summary_rows(page: str) -> list[ET.Element]:
    root = ET.fromstring(page.split("\n", 1)[1])
    table = next(t for t in root.iter("table") if t.get("class") == "summary")
    return list(table.find("tbody"))


def test_html_summary_marks_fails_against_the_threshold():
    rows = _summary_rows(html_report(_report(), []))
    assert [r.get("class") for r in rows] == ["pass", "fail"]  # default threshold 3 px
    cells = ["".join(c.itertext()) for c in rows[1]]
    assert cells[0] == "1" and cells[-1] == "FAIL" and cells[-2] == "converged-1"
    assert ODD_NAME in cells[1] and cells[2] == "116-124"
    assert cells[3:7] == ["40.00", "41.25", "2.75", "5.50"]
    rows = _summary_rows(html_report(_report(threshold=6.0), []))
    assert [r.get("class") for r in rows] == ["pass", "pass"]
    rows = _summary_rows(html_report(_report(threshold=1.0), []))
    assert [r.get("class") for r in rows] == ["fail", "fail"]


def test_html_report_without_inputs_or_figures():
    page = html_report({"edits": [{"target": {"kind": "body_line", "joints": ["A"]},
                                   "range": [1, 2], "residual_px": {}, "solver": {}}]}, [])
    assert "no figure" in page
    rows = _summary_rows(page)
    assert rows[0].get("class") == "fail"  # no after-residual cannot pass
