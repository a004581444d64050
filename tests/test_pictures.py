"""Pictures (report/pictures.py): SVG sketch spaces and edits, and the HTML report.

The inputs are small dicts written by hand, in the shapes `sketchimo space` and the edit report
produce. The checks are structural (parsed with ElementTree): sizes, one group per candidate,
which is highlighted, drawing order, speed-dependent widths, the t_c mark, escaping,
self-containedness and byte-identical output for the same input.
"""

from __future__ import annotations

import copy
import math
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


def _wide_space(width: int = 1920, height: int = 1080) -> dict:
    """`_space` with the chosen path and the stroke spread over most of the image width, so
    no zoom inset is needed."""
    space = _space(width, height)
    sx = width / 1920
    path = space["candidates"][1]["points_px"]
    for i, p in enumerate(path):
        p[0] = (100 + 200 * i) * sx  # 100..1700 of 1920
    space["stroke_px"] = [[x, y - 40 * height / 1080] for x, y in path]
    for item in space["correspondence"]:
        item["stroke_px"] = space["stroke_px"][item["vertex"]]
    return space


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


def _full(root: ET.Element) -> ET.Element:
    """The full view: the one top-level group drawing the camera image."""
    views = [el for el in _drawn(root) if el.get("class") == "full-view"]
    assert len(views) == 1
    return views[0]


def _zooms(root: ET.Element) -> list[ET.Element]:
    """The zoom insets (top-level groups after the full view)."""
    return [el for el in _drawn(root) if el.get("class") == "zoom"]


def _groups(root: ET.Element, cls: str) -> list[ET.Element]:
    """Groups of a class, outside any zoom inset (the inset repeats the full view's drawing;
    the tests of the inset look into it explicitly)."""
    inside = {id(el) for z in _zooms(root) for el in z.iter()} if root.tag == NS + "svg" \
        else set()
    return [g for g in root.iter(NS + "g") if g.get("class") == cls and id(g) not in inside]


def _texts(el: ET.Element) -> list[str]:
    return ["".join(t.itertext()) for t in el.iter(NS + "text")]


@pytest.mark.parametrize("size", [(1920, 1080), (640, 360)])
def test_space_svg_has_the_camera_image_size(size):
    # content filling the image: the canvas is the image
    root = _root(space_svg(_wide_space(*size)))
    assert root.tag == NS + "svg"
    assert root.get("width") == str(size[0]) and root.get("height") == str(size[1])
    assert root.get("viewBox") == f"0 0 {size[0]} {size[1]}"
    frame = [r for r in root.iter(NS + "rect") if r.get("class") == "image-frame"]
    assert len(frame) == 1
    # small content: the canvas grows by the zoom inset below, the full view keeps 0..w x 0..h
    root = _root(space_svg(_space(*size)))
    assert root.get("width") == str(size[0]) and float(root.get("height")) > size[1]
    assert root.get("viewBox") == f"0 0 {size[0]} {root.get('height')}"
    background = next(r for r in _full(root) if r.get("class") == "background")
    assert (background.get("x"), background.get("y")) == ("0", "0")
    assert (background.get("width"), background.get("height")) == (str(size[0]), str(size[1]))
    assert len([r for r in _full(root).iter(NS + "rect") if r.get("class") == "image-frame"]) \
        == 1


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
    last = list(_full(root))[-1]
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
    assert list(_full(root))[-1].get("class") == "stroke"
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
    classes = [el.get("class") for el in _full(root)]
    assert classes.index("original") < classes.index("edited")
    top = [el.get("class") for el in _drawn(root)]
    assert top.index("full-view") < top.index("plot")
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


def _focus_box(data: dict, keys: tuple[str, ...]) -> tuple[float, float, float, float]:
    """The expected zoomed region: the box of the chosen target and `keys` polylines, padded
    by 15% of its longer side on every side (x0, y0, width, height)."""
    pts = list(data["candidates"][data["chosen"]]["points_px"])
    for key in keys:
        pts += data[key]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    pad = 0.15 * max(max(xs) - min(xs), max(ys) - min(ys))
    return (min(xs) - pad, min(ys) - pad, max(xs) - min(xs) + 2 * pad,
            max(ys) - min(ys) + 2 * pad)


def _rect(el: ET.Element) -> tuple[float, ...]:
    return tuple(float(el.get(k)) for k in ("x", "y", "width", "height"))


def _transform(el: ET.Element) -> tuple[float, float, float]:
    m = re.fullmatch(r"translate\((\S+) (\S+)\) scale\((\S+)\)", el.get("transform"))
    assert m, el.get("transform")
    return float(m.group(1)), float(m.group(2)), float(m.group(3))


def _zoom_parts(zoom: ET.Element) -> tuple[ET.Element, ET.Element, ET.Element]:
    """The inset's clip rectangle, its clipped view group and the transformed content."""
    clip = next(zoom.iter(NS + "clipPath"))
    view = next(g for g in zoom.iter(NS + "g") if g.get("class") == "zoom-view")
    content = next(g for g in view.iter(NS + "g") if g.get("class") == "zoom-content")
    assert view.get("clip-path") == f"url(#{clip.get('id')})"
    return next(clip.iter(NS + "rect")), view, content


@pytest.mark.parametrize("which", ["space", "edit"])
def test_zoom_inset_when_the_content_is_small(which):
    data = _space() if which == "space" else _edit()
    root = _root(space_svg(data) if which == "space" else edit_svg(data))
    zooms = _zooms(root)
    assert len(zooms) == 1
    zoom = zooms[0]
    top = [el.get("class") for el in _drawn(root)]
    assert top.index("full-view") < top.index("zoom")
    if which == "edit":
        assert top.index("zoom") < top.index("plot")
    # box 520 x 260 px: the panel is at most 0.6 of the image width (1152) and height (648)
    assert zoom.get("data-placement") == "below" and zoom.get("data-scale") == "2.2"
    texts = _texts(zoom)
    assert texts[0] == "zoom x2.2: frames 116-124"
    assert texts[1] == "image x 240-760, y 200-460 px"
    clip, _, content = _zoom_parts(zoom)
    px, py, pw, ph = _rect(clip)
    assert py >= 1080 and px >= 0 and px + pw <= 1920
    assert (pw, ph) == (pytest.approx(520 * 2.2, abs=0.01), pytest.approx(260 * 2.2, abs=0.01))
    frame = next(r for r in zoom.iter(NS + "rect") if r.get("class") == "zoom-frame")
    assert _rect(frame) == _rect(clip)
    # the same drawing: stroke, edited and original targets, t_c rings
    inner = [g.get("class") for g in content]
    if which == "space":
        assert sorted(int(g.get("data-index")) for g in content.iter(NS + "g")
                      if g.get("class") == "candidate") == [0, 1, 2, 3]
        assert list(content)[-1].get("class") == "stroke"
    else:
        assert inner.index("original") < inner.index("edited") < inner.index("stroke")
        assert float(root.get("height")) == pytest.approx(
            1080 + float(next(r for r in zoom if r.get("class") == "zoom-block").get("height"))
            + math.ceil(max(0.4 * 1080, 18 * 19.0)), abs=0.01)
    rings = [g for g in content.iter(NS + "g") if g.get("class") == "tc"]
    assert rings and rings[-1].get("data-vertex") == "4"
    assert _texts(rings[-1]) == ["t_c = 120"]


@pytest.mark.parametrize("which", ["space", "edit"])
def test_zoom_mark_matches_the_box_and_the_panel_shows_it(which):
    data = _space() if which == "space" else _edit()
    root = _root(space_svg(data) if which == "space" else edit_svg(data))
    box = _focus_box(data, ("stroke_px",) if which == "space" else ("stroke_px", "edited_px"))
    assert box == pytest.approx((240.0, 200.0, 520.0, 260.0))
    marks = [r for r in _full(root).iter(NS + "rect") if r.get("class") == "zoom-mark"]
    assert len(marks) == 1
    assert _rect(marks[0]) == pytest.approx(box, abs=0.006)
    assert marks[0].get("fill") == "none"
    zoom = _zooms(root)[0]
    assert zoom.get("data-box") == " ".join(f"{v:.2f}" for v in box)
    clip, _, content = _zoom_parts(zoom)
    tx, ty, s = _transform(content)
    px, py, pw, ph = _rect(clip)
    # the box's corners land on the panel's corners
    assert tx + s * box[0] == pytest.approx(px, abs=0.01)
    assert ty + s * box[1] == pytest.approx(py, abs=0.01)
    assert tx + s * (box[0] + box[2]) == pytest.approx(px + pw, abs=0.01)
    assert ty + s * (box[1] + box[3]) == pytest.approx(py + ph, abs=0.01)
    # the mark lies under the drawing of the full view, the image frame under it
    classes = [el.get("class") for el in _full(root)]
    assert classes.index("image-frame") < classes.index("zoom-mark") < min(
        i for i, c in enumerate(classes) if c in ("candidate", "original"))


def test_zoom_inset_keeps_widths_and_marks_at_their_full_view_size():
    root = _root(space_svg(_space()))
    _, _, content = _zoom_parts(_zooms(root)[0])
    s = _transform(content)[2]

    def chosen_parts(el):
        path = next(g for g in el.iter(NS + "g")
                    if g.get("class") == "candidate" and g.get("data-chosen") == "true")
        stroke = next(g for g in el.iter(NS + "g") if g.get("class") == "stroke")
        tc = [g for g in el.iter(NS + "g") if g.get("class") == "tc"][-1]
        seg = [float(ln.get("stroke-width")) for ln in path.iter(NS + "line")]
        line = float(next(stroke.iter(NS + "polyline")).get("stroke-width"))
        dot = float(next(c for c in stroke.iter(NS + "circle")
                         if c.get("class") == "start").get("r"))
        ring = float(next(tc.iter(NS + "circle")).get("r"))
        font = float(next(tc.iter(NS + "text")).get("font-size"))
        return seg + [line, dot, ring, font]

    full, inset = chosen_parts(_full(root)), chosen_parts(content)
    assert len(full) == len(inset) == 12
    for a, b in zip(full, inset):
        assert b * s == pytest.approx(a, rel=0.05, abs=0.02)
    # the drawn positions are the image's: the inset's t_c ring is where the full view's is
    ring = next([g for g in content.iter(NS + "g") if g.get("class") == "tc"][-1]
                .iter(NS + "circle"))
    assert (float(ring.get("cx")), float(ring.get("cy"))) == (500.0, 300.0)


@pytest.mark.parametrize("size", [(1920, 1080), (640, 360)])
def test_no_zoom_when_the_content_fills_the_image(size):
    space = _wide_space(*size)
    root = _root(space_svg(space))
    assert not _zooms(root) and not list(root.iter(NS + "clipPath"))
    assert not [r for r in root.iter(NS + "rect") if r.get("class") == "zoom-mark"]
    edit = _edit(*size)
    edit.update({k: space[k] for k in ("candidates", "stroke_px")})
    edit["edited_px"] = [[x, y - 39.0 * size[1] / 1080]
                         for x, y in space["candidates"][1]["points_px"]]
    root = _root(edit_svg(edit))
    assert not _zooms(root)
    plot = _groups(root, "plot")[0]
    assert float(next(plot.iter(NS + "rect")).get("y")) == size[1]  # the plot right below


def test_tall_content_gets_its_inset_beside_the_image():
    space = _space()
    space["chosen"] = 0
    space["candidates"][0]["points_px"] = [[900, 300], [930, 420], [910, 560]]
    space["stroke_px"] = [[905, 305], [940, 430], [918, 555]]
    root = _root(space_svg(space))
    zoom = _zooms(root)[0]
    assert zoom.get("data-placement") == "beside"
    assert float(root.get("width")) > 1920 and root.get("height") == "1080"
    clip, _, content = _zoom_parts(zoom)
    px, py, pw, ph = _rect(clip)
    assert px > 1920 and py + ph <= 1080
    box = _focus_box(space, ("stroke_px",))
    mark = next(r for r in _full(root).iter(NS + "rect") if r.get("class") == "zoom-mark")
    assert _rect(mark) == pytest.approx(box, abs=0.006)
    tx, ty, s = _transform(content)
    assert s > 2.0 and s * box[3] == pytest.approx(ph, abs=0.01)
    background = next(r for r in _full(root) if r.get("class") == "background")
    assert (background.get("width"), background.get("height")) == ("1920", "1080")


def test_a_tiny_target_is_zoomed_on_at_least_forty_pixels():
    space = _space()
    space["candidates"][1]["points_px"] = [[1000 + i, 500 + (i % 2)] for i in range(9)]
    space["stroke_px"] = [[1000 + i, 499] for i in range(9)]
    root = _root(space_svg(space))
    zoom = _zooms(root)[0]
    mark = next(r for r in _full(root).iter(NS + "rect") if r.get("class") == "zoom-mark")
    x, y, w, h = _rect(mark)
    assert (w, h) == (40.0, 40.0)
    assert x + w / 2 == pytest.approx(1004.0) and y + h / 2 == pytest.approx(500.0)  # y 499..501
    assert float(zoom.get("data-scale")) == pytest.approx(16.2)  # 0.6 * 1080 / 40, rounded down


def test_zoom_stays_deterministic_with_distinct_clip_ids():
    a, b = _space(), _space()
    b["stroke_px"][0] = [310.0, 355.0]
    svg_a, svg_b = space_svg(a), space_svg(b)
    assert svg_a == space_svg(copy.deepcopy(a))
    ids = [next(_root(svg).iter(NS + "clipPath")).get("id") for svg in (svg_a, svg_b)]
    assert ids[0] != ids[1] and all(re.fullmatch(r"zoom-clip-[0-9a-f]{12}", i) for i in ids)
    page = html_report(_report(), [edit_svg(_edit()), svg_b])
    found = re.findall(r'<clipPath id="([^"]+)"', page)
    assert len(found) == 2 and len(set(found)) == 2
    for clip_id in found:
        assert page.count(f'url(#{clip_id})') == 1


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


def test_brushed_part_of_the_chosen_path_is_banded():
    """A timing or smoothing brush's part shows as a band under the chosen path: one segment
    per pair of consecutive brushed vertices, none without a `brushed` list."""
    space = _space()
    space["brushed"] = [False, False, True, True, True, False, True, True, False]
    bands = _groups(_root(space_svg(space)), "brushed")
    assert len(bands) == 1
    lines = bands[0].findall(NS + "line")
    assert len(lines) == 3  # segments 2-3, 3-4 and 6-7
    path = space["candidates"][1]["points_px"]
    assert float(lines[0].get("x1")) == pytest.approx(path[2][0], abs=0.01)
    assert not _groups(_root(space_svg(_space())), "brushed")
