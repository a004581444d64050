"""Strokes from an SVG drawing: a `space --svg` template drawn on, or a plain SVG over a render.

Parsing is svgelements' (every transform, viewBox and unit applied); this module picks the
stroke, maps it to the camera's pixel frame and flattens curves to polylines within
FLATTEN_TOL_PX. The stroke is the one path (or polyline/line) on the layer `strokes`
(Inkscape label or id) or with class `sketchimo-stroke`; in a plain SVG with neither, the
one path there is. Its direction is the order it was drawn in.
The pixel frame is the template's recorded image box, else the first <image> element's box,
else the viewBox; it maps onto the camera image [0, w] x [0, h].
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..fileio import read_input
from .template import INKSCAPE_NS, STROKE_CLASS, STROKE_LAYER, TEMPLATE_NS, TEMPLATE_VERSION

FLATTEN_TOL_PX = 0.25
_INNER_TOL = 0.1              # subdivide to this, so the bound holds with margin
_MAX_DEPTH = 18
_MARK = "data-sketchimo-stroke"
SVG_NS = "http://www.w3.org/2000/svg"
_SHAPES = {"path", "polyline", "polygon", "line"}


@dataclass
class Drawing:
    """What an SVG drawing holds: its strokes (camera pixels), template metadata if any."""

    strokes: list[np.ndarray]
    names: list[str]
    template: dict | None
    frame_from: str          # "template", "image" or "viewBox"


def _svgelements():
    """The svgelements module (an optional extra), or one clear line saying how to get it."""
    try:
        import svgelements
    except ImportError:
        raise InputError("capture svg", "needs the svgelements package: pip install "
                         "'sketchimo-cli[capture]'") from None
    return svgelements


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _is_stroke_layer(el: ET.Element) -> bool:
    label = el.get(f"{{{INKSCAPE_NS}}}label")
    return _local(el.tag) == "g" and (label == STROKE_LAYER or el.get("id") == STROKE_LAYER)


def _mark_strokes(root: ET.Element) -> tuple[int, dict | None]:
    """Mark the stroke shapes (attribute _MARK = their order) and read the template JSON."""
    template = None
    for el in root.iter(f"{{{TEMPLATE_NS}}}template"):
        try:
            template = json.loads(el.text or "")
        except json.JSONDecodeError as exc:
            raise ValueError(f"sketchimo template metadata is not valid JSON ({exc})") from None
        version = template.get("sketchimo_template") if isinstance(template, dict) else None
        if version != TEMPLATE_VERSION:
            raise ValueError(f"sketchimo template format {version!r} is not the one this "
                             f"sketchimo reads ({TEMPLATE_VERSION})")
        break
    count = 0

    stack = [(root, False)]  # in document order, iteratively (any nesting depth)
    while stack:
        el, inside = stack.pop()
        inside = inside or _is_stroke_layer(el)
        if _local(el.tag) in _SHAPES and (inside or STROKE_CLASS in (el.get("class") or "")
                                          .split()):
            el.set(_MARK, str(count))
            count += 1
        stack.extend((child, inside) for child in reversed(el))
    if count == 0 and template is None:  # a plain drawing: its one path is the stroke
        for el in root.iter():
            if _local(el.tag) in _SHAPES:
                el.set(_MARK, str(count))
                count += 1
    return count, template


def _affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The 2D affine map (3x3) taking three source points onto three destination points."""
    a = np.hstack([src, np.ones((3, 1))])
    m = np.linalg.solve(a, dst)  # 3x2
    out = np.eye(3)
    out[:2, :] = m.T
    return out


def _frame_points(x: float, y: float, w: float, h: float, matrix) -> np.ndarray:
    """Top-left, top-right and bottom-left corners of a box, through an svgelements Matrix."""
    se = _svgelements()
    corners = [se.Point(x, y), se.Point(x + w, y), se.Point(x, y + h)]
    pts = [matrix.point_in_matrix_space(c) for c in corners]
    return np.array([[p.x, p.y] for p in pts], dtype=float)


def _flatten_segment(seg, to_px, tol: float) -> list[np.ndarray]:
    """Points after the start of one curved segment, within tol of it (pixel frame)."""
    out: list[np.ndarray] = []

    def at(t: float) -> np.ndarray:
        p = seg.point(t)
        q = to_px(p.x, p.y)
        if not np.all(np.isfinite(q)):
            raise ValueError("a curve point is not a finite number")
        return q

    def split(t0: float, t1: float, p0: np.ndarray, p1: np.ndarray, depth: int) -> None:
        chord = p1 - p0
        length = float(np.hypot(*chord))
        worst = 0.0
        for f in (0.25, 0.5, 0.75):
            q = at(t0 + f * (t1 - t0)) - p0
            if length > 1e-12:
                d = abs(chord[0] * q[1] - chord[1] * q[0]) / length
                d = max(d, float(np.hypot(*q)) if np.dot(q, chord) < 0 else 0.0)
                d = max(d, float(np.hypot(*(q - chord))) if np.dot(q, chord) > length ** 2
                        else 0.0)
            else:
                d = float(np.hypot(*q))
            worst = max(worst, d)
        if depth >= _MAX_DEPTH or (depth >= 1 and worst <= tol):
            out.append(p1)
            return
        tm = 0.5 * (t0 + t1)
        pm = at(tm)
        split(t0, tm, p0, pm, depth + 1)
        split(tm, t1, pm, p1, depth + 1)

    split(0.0, 1.0, at(0.0), at(1.0), 0)
    return out


def _subpaths(shape, to_px) -> list[np.ndarray]:
    """The shape's subpaths as polylines in the pixel frame."""
    se = _svgelements()
    path = shape if isinstance(shape, se.Path) else se.Path(shape)
    runs: list[list[np.ndarray]] = []
    for seg in path.segments():
        if isinstance(seg, se.Move):
            runs.append([to_px(seg.end.x, seg.end.y)])
            continue
        if not runs:
            runs.append([to_px(seg.start.x, seg.start.y)])
        if isinstance(seg, (se.Line, se.Close)):
            if seg.end is not None:
                runs[-1].append(to_px(seg.end.x, seg.end.y))
        else:
            runs[-1].extend(_flatten_segment(seg, to_px, _INNER_TOL))
    out = []
    for run in runs:
        pts = np.array(run, dtype=float)
        if not np.all(np.isfinite(pts)):  # (read as repeated points below: dropped)
            raise ValueError("a point is not a finite number (too large for the pixel frame?)")
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(pts, axis=0)) > 1e-9, axis=1)
        pts = pts[keep]
        if len(pts) >= 2:
            out.append(pts)
    return out


def read_drawing(path: str | os.PathLike, resolution: tuple[int, int] | None = None,
                 data: bytes | None = None) -> Drawing:
    """Read the strokes of an SVG drawing in camera pixels.

    `resolution` is the camera image (w, h) for a plain SVG; a template carries its own.
    `data`: the file's bytes when the caller has read them ('-' is stdin, read once).
    Raises InputError (one line) for an unreadable file or one without a usable stroke.
    """
    source = os.fspath(path)
    if data is None:
        data = read_input(source, "an SVG drawing")
    try:
        return _read_drawing(source, data, resolution)
    except RecursionError:  # svgelements and ElementTree's writer recurse per level
        raise InputError(source, "elements nested too deeply to read") from None
    except ArithmeticError as exc:  # svgelements on a viewBox or size of zero
        raise InputError(source, f"cannot read the SVG geometry ({exc}: a viewBox, image "
                         "or size of zero?)") from None


def _read_drawing(source: str, data: bytes, resolution: tuple[int, int] | None) -> Drawing:
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise InputError(source, f"not a readable SVG (XML error: {exc})",
                         exc.position[0] if exc.position else None) from None
    if _local(root.tag) != "svg":
        raise InputError(source, f"not an SVG drawing (root element <{_local(root.tag)}>)")
    try:
        count, template = _mark_strokes(root)
    except ValueError as exc:
        raise InputError(source, str(exc)) from None
    if count == 0:
        raise InputError(source, f"no stroke: draw a path on the layer '{STROKE_LAYER}' (or "
                         f"give it class=\"{STROKE_CLASS}\")")
    se = _svgelements()
    try:
        svg = se.SVG.parse(io.BytesIO(ET.tostring(root)), reify=True)
    except RecursionError:
        raise
    except Exception as exc:  # svgelements raises many kinds on malformed geometry
        raise InputError(source, f"cannot read the SVG geometry: {exc}") from None
    viewport = se.Matrix(svg.viewbox_transform) if svg.viewbox_transform else se.Matrix()
    if template is not None:
        try:
            w, h = (int(v) for v in template["resolution"])
            fx, fy, fw, fh = (float(v) for v in template["pixel_frame"])
            if not (isinstance(template["spec_edit"], dict)
                    and isinstance(template["camera"], dict)):
                raise TypeError
        except (KeyError, TypeError, ValueError):
            raise InputError(source, "the sketchimo template metadata is damaged (it needs "
                             "resolution, pixel_frame, spec_edit and camera)") from None
        corners, frame_from = _frame_points(fx, fy, fw, fh, viewport), "template"
    else:
        if resolution is None:
            raise InputError(source, "a plain SVG needs a camera: give --into BASE.yaml "
                             "--edit N (and --camera NAME)")
        w, h = resolution
        image = next((e for e in svg.elements() if isinstance(e, se.Image)), None)
        if image is not None and image.width and image.height:
            corners = _frame_points(image.x or 0.0, image.y or 0.0, image.width,
                                    image.height, image.transform)
            frame_from = "image"
        elif svg.viewbox is not None and svg.viewbox.width:
            vb = svg.viewbox
            corners = _frame_points(vb.x, vb.y, vb.width, vb.height, viewport)
            frame_from = "viewBox"
        else:
            corners = _frame_points(0.0, 0.0, float(svg.width), float(svg.height),
                                    se.Matrix())
            frame_from = "viewBox"
    try:
        to_frame = _affine(corners, np.array([[0.0, 0.0], [w, 0.0], [0.0, h]]))
    except np.linalg.LinAlgError:
        raise InputError(source, "the pixel frame (image or viewBox) has no area") from None

    def to_px(x: float, y: float) -> np.ndarray:
        return (to_frame @ np.array([x, y, 1.0]))[:2]

    marked = sorted((int(e.values[_MARK]), e) for e in svg.elements()
                    if isinstance(e, se.Shape) and _MARK in e.values)
    strokes, names = [], []
    for number, (_, shape) in enumerate(marked, 1):
        label = f"'{shape.id}'" if shape.id else f"number {number}"
        try:
            runs = _subpaths(shape, to_px)
        except (ValueError, ArithmeticError, TypeError, AttributeError) as exc:
            raise InputError(source, f"cannot read stroke {label}: {exc}") from None
        for k, pts in enumerate(runs):
            strokes.append(pts)
            names.append(f"{shape.id or _local(str(shape.values.get('tag', 'path')))}"
                         + (f"[{k}]" if k else ""))
    if not strokes:
        raise InputError(source, "the stroke has fewer than 2 distinct points")
    return Drawing(strokes, names, template, frame_from)


def _one_stroke(drawing: Drawing, source: str) -> np.ndarray:
    if len(drawing.strokes) > 1:
        raise InputError(source, f"{len(drawing.strokes)} strokes ({', '.join(drawing.names)})"
                         f": a capture takes one; delete the others or move them off the "
                         f"'{STROKE_LAYER}' layer")
    return drawing.strokes[0]


def _same_camera(a: dict, b: dict) -> bool:
    try:
        return _cameras_match(a, b)
    except (KeyError, TypeError, ValueError):
        return False


def _cameras_match(a: dict, b: dict) -> bool:
    if a.get("resolution") != b.get("resolution") or a.get("projection") != b.get("projection"):
        return False
    ma, mb = np.asarray(a["world_from_camera"]), np.asarray(b["world_from_camera"])
    ka = [a["intrinsics"][k] for k in ("fx", "fy", "cx", "cy")]
    kb = [b["intrinsics"][k] for k in ("fx", "fy", "cx", "cy")]
    return bool(np.allclose(ma, mb, rtol=0, atol=1e-6 * (1 + np.abs(ma).max()))
                and np.allclose(ka, kb, rtol=1e-9, atol=1e-9))


def svg_spec(drawing_path: str | os.PathLike, into: str | os.PathLike | None = None,
             edit: int | None = None, camera: str | None = None) -> dict:
    """The spec document of a drawing: a template's own edit with the drawn stroke, or
    (`into`) the base spec with edit `edit`'s stroke replaced (and its camera set to
    `camera` when given). Raises InputError for what does not fit."""
    from .specdoc import capture_block, stroke_list
    from .template import camera_spec

    source = os.fspath(drawing_path)
    if into is None and (edit is not None or camera is not None):
        raise InputError("--edit", "--edit and --camera go with --into BASE.yaml")
    data = read_input(source, "an SVG drawing")  # once: '-' (stdin) or a pipe reads once
    sha = hashlib.sha256(data).hexdigest()
    if into is None:
        drawing = read_drawing(source, data=data)
        meta = drawing.template
        if meta is None:
            raise InputError(source, "a plain SVG needs a camera: give --into BASE.yaml "
                             "--edit N (and --camera NAME)")
        stroke = _one_stroke(drawing, source)
        raw_edit = dict(meta["spec_edit"])
        if not isinstance(raw_edit.get("camera"), str):
            raise InputError(source, "the sketchimo template metadata is damaged (its edit "
                             "names no camera)")
        raw_edit["stroke"] = stroke_list(stroke)
        return {"sketchimo": 1,
                "capture": capture_block("svg", source, source_sha256=sha,
                                         clip_sha256=meta.get("clip_sha256"),
                                         template_edit=meta.get("edit")),
                "cameras": {raw_edit["camera"]: meta["camera"]}, "edits": [raw_edit]}
    from ..errors import SpecError
    from ..spec.schema import parse_spec
    from ..spec.yaml_lines import decode_text, read_yaml

    base_data = read_input(into, "a stroke spec", SpecError)
    base = parse_spec(base_data, os.fspath(into))
    if edit is None:
        raise InputError("--edit", "--into needs --edit N: the edit whose stroke is drawn")
    if not 0 <= edit < len(base.edits):
        raise InputError("--edit", f"edit {edit} does not exist ({into} has "
                         f"{len(base.edits)} edits)")
    doc = read_yaml(decode_text(base_data, os.fspath(into)), os.fspath(into))[0]
    raw_edit = doc["edits"][edit]
    name = camera if camera is not None else raw_edit["camera"]
    if name not in base.cameras:
        raise InputError("--camera", f"no camera '{name}' in {into} (defined: "
                         f"{', '.join(base.cameras) or 'none'})")
    cam = base.cameras[name]
    drawing = read_drawing(source, (cam.width, cam.height), data)
    if drawing.template is not None and not _same_camera(drawing.template["camera"],
                                                         camera_spec(cam)):
        raise InputError(source, f"the template's camera is not camera '{name}' of {into}: "
                         "its stroke would be read in the wrong pixels")
    raw_edit["camera"] = name
    raw_edit["stroke"] = stroke_list(_one_stroke(drawing, source))
    block = capture_block("svg", source, source_sha256=sha, base=os.fspath(into),
                          edit=edit, pixel_frame=drawing.frame_from)
    out = {"sketchimo": doc["sketchimo"], "capture": block}
    out.update({k: v for k, v in doc.items() if k not in ("sketchimo", "capture")})
    return out
