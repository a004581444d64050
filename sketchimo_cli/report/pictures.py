"""Pictures of sketch spaces and edits: SVG files and a self-contained HTML report.

SketchiMo is an interactive tool; in batch, these pictures stand in for its viewport so a
user can see what was sketched against what. `space_svg` shows one edit's sketch space as the
camera saw it: every candidate target (body lines, joint paths, average paths, relational
lines), the chosen one, the frame t_c and the stroke. As in the paper (Sec. 5.1), joint paths
are drawn thicker where the joint moves faster, so timing is visible in a still picture.
`edit_svg` shows the chosen target before and after the edit over the stroke, with a small
plot of the per-frame residual and joint displacement. `html_report` puts the figures and a
pass/fail summary of a whole run on one page.

With a real camera the target and the stroke often fill a small part of the image (a hand
path 150 px wide in 1920x1080), too small in a page-wide figure to see whether the edited
line lies on the stroke. Both pictures then add a zoom inset below or beside the full view:
the same drawing of that region magnified (line widths and marks kept at their full-view
size), labelled with its scale and frames, the region marked on the full view.

Inputs are plain JSON-like dicts (what `sketchimo space` and the edit report write), so this
module does not depend on the solver. Output is SVG text written directly (no dependencies),
deterministic: the same dict gives byte-identical text, numbers are printed with two decimals
(a zoom scale with one) and never in exponent notation. Pixel coordinates are used exactly as
given: origin top-left, y down, in the camera image of size `resolution`; canvas pixels
0..w x 0..h are that image (the full view), any inset lies outside it.
"""

from __future__ import annotations

import hashlib
import math
import textwrap
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from xml.sax.saxutils import escape

__all__ = ["space_svg", "edit_svg", "html_report"]

SVG_NS = "http://www.w3.org/2000/svg"

# Colours: the chosen/edited target is strong blue, the others a muted grey-blue, the stroke
# red (the paper's sketch colour); they stay distinguishable for common colour blindness
# because they also differ in lightness and width.
BACKGROUND = "#f6f6f3"
FRAME = "#7d7d7d"
BRUSHED = "#f0a020"   # the brushed part of a path (timing and smoothing brushes)
CHOSEN = "#1450a8"
MUTED = "#93a4b8"
MUTED_RING = "#5f738a"
STROKE = "#d62728"
DISPLACEMENT = "#1450a8"
TEXT = "#1e1e1e"

SANS = "DejaVu Sans, Helvetica, Arial, sans-serif"
MONO = "DejaVu Sans Mono, Menlo, Consolas, monospace"
MONO_ADVANCE = 0.61  # width of one monospace character per font size (legend box estimate)

PATH_KINDS = ("joint_path", "average_path")

Point = tuple[float, float]


# --------------------------------------------------------------------------------------------
# small formatting helpers


def _num(value: float, decimals: int = 2) -> str:
    """A number with fixed decimals, never in exponent notation and never '-0.00'."""
    text = f"{float(value):.{decimals}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def _dim(value: float) -> str:
    """An image dimension: an integer when it is one, else two decimals."""
    v = float(value)
    return str(int(v)) if v.is_integer() else _num(v)


def _attr(text: object) -> str:
    """Text made safe inside a double-quoted XML attribute."""
    return escape(str(text), {'"': "&quot;"})


def _text(text: object) -> str:
    """Text made safe as XML character data."""
    return escape(str(text))


def _finite(value: object) -> float | None:
    """A finite float, or None for anything else (None, NaN, inf, strings)."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _points(raw: object) -> list[Point | None]:
    """Pixel points from a JSON list of [x, y]; malformed or non-finite entries become None so
    vertex indices still line up with per-vertex lists (frames, speed)."""
    out: list[Point | None] = []
    for item in raw if isinstance(raw, (list, tuple)) else []:
        if isinstance(item, (list, tuple)) and len(item) >= 2:
            x, y = _finite(item[0]), _finite(item[1])
            out.append((x, y) if x is not None and y is not None else None)
        else:
            out.append(None)
    return out


def _runs(points: Sequence[Point | None]) -> list[list[Point]]:
    """Consecutive runs of valid points (a polyline is broken where a point is missing)."""
    runs: list[list[Point]] = [[]]
    for p in points:
        if p is None:
            if runs[-1]:
                runs.append([])
        else:
            runs[-1].append(p)
    return [r for r in runs if r]


def _pts_attr(points: Iterable[Point]) -> str:
    """The `points` attribute of a polyline/polygon."""
    return " ".join(f"{_num(x)},{_num(y)}" for x, y in points)


def _floats(raw: object, length: int) -> list[float | None] | None:
    """A per-vertex list of numbers of exactly `length` entries, or None when absent or of
    the wrong length (then it cannot be matched to the vertices)."""
    if not isinstance(raw, (list, tuple)) or len(raw) != length:
        return None
    return [_finite(v) for v in raw]


def _joints_label(joints: object) -> str:
    """Joint names of a candidate as one short label."""
    if isinstance(joints, (list, tuple)):
        return ",".join(str(j) for j in joints) or "-"
    return str(joints) if joints is not None else "-"


def _clip(text: str, max_chars: int) -> str:
    """Text cut to max_chars with an ellipsis (keeps the legend inside the image)."""
    if max_chars < 2 or len(text) <= max_chars:
        return text
    return text[: max_chars - 1] + "\u2026"


# --------------------------------------------------------------------------------------------
# sizes


@dataclass(frozen=True)
class _Style:
    """Sizes scaled with the image height: everything is specified for a 1080-pixel image and
    scaled, with a floor so a 640x360 image stays legible. `zoom` is the magnification of the
    coordinates a drawing is placed under (the zoom inset): every size is divided by it, so
    lines, dots, rings and labels come out as large as in the full view, not `zoom` times
    larger."""

    unit: float
    zoom: float = 1.0

    def px(self, value: float) -> float:
        """A size in full-view pixels as a size in the drawing's coordinates."""
        return value / self.zoom

    @property
    def font(self) -> float:
        """Body text size (px)."""
        return self.px(max(10.0, 19.0 * self.unit))

    @property
    def small(self) -> float:
        """Secondary text size (px)."""
        return self.px(max(9.0, 15.0 * self.unit))

    @property
    def line(self) -> float:
        """Width of plain polylines."""
        return self.px(max(1.2, 3.0 * self.unit))

    @property
    def speed_min(self) -> float:
        """Width of a path segment at the slowest speed."""
        return self.px(max(1.0, 1.5 * self.unit))

    @property
    def speed_max(self) -> float:
        """Width of a path segment at the fastest speed."""
        return self.px(max(3.5, 8.0 * self.unit))

    @property
    def dot(self) -> float:
        """Radius of joint dots on body lines."""
        return self.px(max(2.0, 4.5 * self.unit))

    @property
    def ring(self) -> float:
        """Radius of the t_c ring."""
        return self.px(max(5.0, 13.0 * self.unit))


def _style(height: float) -> _Style:
    return _Style(unit=min(max(height / 1080.0, 0.5), 4.0))


def _resolution(data: dict) -> tuple[float, float]:
    """The camera image size; without a usable `resolution`, the extent of all the drawn
    points plus a margin (so a picture is still produced)."""
    res = data.get("resolution")
    if isinstance(res, (list, tuple)) and len(res) >= 2:
        w, h = _finite(res[0]), _finite(res[1])
        if w is not None and h is not None and w > 0 and h > 0:
            return w, h
    pts = [p for p in _all_points(data) if p is not None]
    if not pts:
        return 1920.0, 1080.0
    return (math.ceil(max(max(x for x, _ in pts), 1.0) * 1.1),
            math.ceil(max(max(y for _, y in pts), 1.0) * 1.1))


def _all_points(data: dict) -> list[Point | None]:
    """Every drawn pixel point of a space/edit dict (for sizing and legend placement)."""
    pts: list[Point | None] = []
    for cand in _candidates(data):
        pts += _points(cand.get("points_px"))
    pts += _points(data.get("stroke_px"))
    pts += _points(data.get("edited_px"))
    return pts


def _dense(polylines: Iterable[Sequence[Point | None]], st: _Style) -> list[Point]:
    """The polylines' vertices plus points every few pixels along their edges, so a long
    edge with no vertex inside the legend box still counts as lying under it (at most 256
    samples an edge, so a wild off-image vertex cannot blow up the work)."""
    step = max(4.0, 10.0 * st.unit)
    out: list[Point] = []
    for line in polylines:
        for run in _runs(line):
            out.append(run[0])
            for a, b in zip(run[:-1], run[1:]):
                n = min(256, max(1, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / step)))
                out += [(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n)
                        for k in range(1, n + 1)]
    return out


def _candidates(data: dict) -> list[dict]:
    cands = data.get("candidates")
    return [c for c in cands if isinstance(c, dict)] if isinstance(cands, list) else []


def _chosen(data: dict) -> int | None:
    """Index of the chosen candidate, or None when missing or out of range."""
    chosen = data.get("chosen")
    n = len(_candidates(data))
    if isinstance(chosen, bool) or not isinstance(chosen, int) or not 0 <= chosen < n:
        return None
    return chosen


def _t_c(data: dict) -> int | None:
    frame = data.get("frame")
    return frame if isinstance(frame, int) and not isinstance(frame, bool) else None


def _frames_of(cand: dict, data: dict, n: int) -> list[int | None] | None:
    """The frame of each vertex: the candidate's `frames`, or for a path whose vertex count
    equals the range length, the range's frames (older `sketchimo space` output)."""
    frames = cand.get("frames")
    if isinstance(frames, (list, tuple)) and len(frames) == n:
        return [f if isinstance(f, int) and not isinstance(f, bool) else None for f in frames]
    rng = data.get("range")
    if (cand.get("kind") in PATH_KINDS and isinstance(rng, (list, tuple)) and len(rng) == 2
            and all(isinstance(r, int) for r in rng) and rng[1] - rng[0] + 1 == n):
        return list(range(rng[0], rng[1] + 1))
    return None


# --------------------------------------------------------------------------------------------
# drawing primitives (each returns SVG lines)


def _svg_open(width: float, height: float, title: str) -> list[str]:
    """The root element of a `width` x `height` canvas (the image, plus any panels)."""
    return [
        f'<svg xmlns="{SVG_NS}" width="{_dim(width)}" height="{_dim(height)}" '
        f'viewBox="0 0 {_dim(width)} {_dim(height)}" font-family="{SANS}">',
        f"<title>{_text(title)}</title>",
    ]


def _image_frame(width: float, height: float, st: _Style) -> list[str]:
    """The light background and the border of the camera image."""
    lw = max(1.0, 2.0 * st.unit)
    return [
        f'<rect class="background" x="0" y="0" width="{_dim(width)}" height="{_dim(height)}" '
        f'fill="{BACKGROUND}"/>',
        f'<rect class="image-frame" x="{_num(lw / 2)}" y="{_num(lw / 2)}" '
        f'width="{_num(width - lw)}" height="{_num(height - lw)}" fill="none" '
        f'stroke="{FRAME}" stroke-width="{_num(lw)}"/>',
    ]


def _segment_widths(speed: Sequence[float | None], lo: float, hi: float,
                    st: _Style) -> list[float]:
    """Stroke width of each segment from the mean speed of its two vertices, mapped linearly
    from [lo, hi] to [speed_min, speed_max] (the middle width when all speeds are equal)."""
    widths = []
    for a, b in zip(speed[:-1], speed[1:]):
        vals = [v for v in (a, b) if v is not None]
        if not vals:
            widths.append((st.speed_min + st.speed_max) / 2)
            continue
        s = sum(vals) / len(vals)
        f = 0.5 if hi - lo <= 1e-12 else min(max((s - lo) / (hi - lo), 0.0), 1.0)
        widths.append(st.speed_min + f * (st.speed_max - st.speed_min))
    return widths


def _speed_range(*speeds: Sequence[float | None] | None) -> tuple[float, float] | None:
    vals = [v for sp in speeds if sp for v in sp if v is not None]
    return (min(vals), max(vals)) if vals else None


def _polyline_body(kind: str, points: list[Point | None], speed: list[float | None] | None,
                   speed_lim: tuple[float, float] | None, colour: str, st: _Style,
                   strong: bool) -> list[str]:
    """The lines of one target: per-segment lines with speed widths for paths that have a
    speed, dashed polylines for relational lines, polylines with joint dots for body lines.
    Elements are opaque; a fade is the enclosing group's `opacity` (so the round caps of
    overlapping segments do not show as darker beads)."""
    out: list[str] = []
    if strong:  # a white halo under the strong target separates it from what lies beneath
        halo = ((st.speed_max if kind in PATH_KINDS and speed else st.line)
                + st.px(4.0 * st.unit + 2))
        for run in _runs(points):
            if len(run) >= 2:
                out.append(f'<polyline class="halo" points="{_pts_attr(run)}" fill="none" '
                           f'stroke="#ffffff" stroke-opacity="0.85" '
                           f'stroke-width="{_num(halo)}" stroke-linecap="round" '
                           f'stroke-linejoin="round"/>')
    if kind in PATH_KINDS and speed is not None and speed_lim is not None:
        widths = _segment_widths(speed, speed_lim[0], speed_lim[1], st)
        for i, w in enumerate(widths):
            a, b = points[i], points[i + 1]
            if a is None or b is None:
                continue
            out.append(f'<line class="seg" x1="{_num(a[0])}" y1="{_num(a[1])}" '
                       f'x2="{_num(b[0])}" y2="{_num(b[1])}" stroke="{colour}" '
                       f'stroke-width="{_num(w)}" '
                       f'stroke-linecap="round"/>')
        return out
    dash = ""
    if kind == "relational_line":
        dash = f' stroke-dasharray="{_num(4 * st.line)},{_num(2.5 * st.line)}"'
    width = st.line * (1.3 if strong else 1.0)
    if kind in PATH_KINDS:
        width = (st.speed_min + st.speed_max) / 2
    for run in _runs(points):
        if len(run) >= 2:
            out.append(f'<polyline class="line" points="{_pts_attr(run)}" fill="none" '
                       f'stroke="{colour}" stroke-width="{_num(width)}" stroke-linecap="round" '
                       f'stroke-linejoin="round"{dash}/>')
    if kind in ("body_line", "relational_line"):
        r = st.dot * (1.2 if strong else 1.0)
        for p in points:
            if p is not None:
                out.append(f'<circle class="joint" cx="{_num(p[0])}" cy="{_num(p[1])}" '
                           f'r="{_num(r)}" fill="{colour}" '
                           f'stroke="#ffffff" stroke-width="{_num(st.px(max(0.8, st.unit)))}"/>')
    elif len([p for p in points if p is not None]) == 1:  # a one-vertex path: a dot
        p = next(p for p in points if p is not None)
        out.append(f'<circle class="joint" cx="{_num(p[0])}" cy="{_num(p[1])}" '
                   f'r="{_num(st.dot)}" fill="{colour}"/>')
    return out


def _tc_marker(points: list[Point | None], frames: list[int | None] | None, t_c: int | None,
               bounds: tuple[float, float, float, float], st: _Style,
               strong: bool) -> list[str]:
    """A ring at the vertex whose frame is t_c and the label "t_c = N" beside it, placed
    inside `bounds` (x0, y0, x1, y1: the image, or the zoomed region), flipped left/down
    near its right/top border."""
    if t_c is None or frames is None:
        return []
    idx = next((i for i, f in enumerate(frames) if f == t_c and points[i] is not None), None)
    if idx is None:
        return []
    x, y = points[idx]  # type: ignore[misc]
    r = st.ring * (1.0 if strong else 0.8)
    colour = TEXT if strong else MUTED_RING
    font = st.font if strong else st.small
    label = f"t_c = {t_c}"
    gap = r + st.px(3.0 * st.unit)
    text_w = len(label) * 0.6 * font
    anchor, tx = "start", x + gap
    if tx + text_w > bounds[2] - st.px(4):
        anchor, tx = "end", x - gap
    ty = y - gap
    if ty - font < bounds[1] + st.px(4):
        ty = y + gap + font
    weight = "bold" if strong else "normal"
    lw = st.px(max(1.5, (3.0 if strong else 2.0) * st.unit))
    return [
        f'<g class="tc" data-frame="{t_c}" data-vertex="{idx}">',
        f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(r)}" fill="none" stroke="#ffffff" '
        f'stroke-width="{_num(lw + st.px(3 * st.unit))}"/>',
        f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(r)}" fill="none" stroke="{colour}" '
        f'stroke-width="{_num(lw)}"/>',
        f'<text x="{_num(tx)}" y="{_num(ty)}" font-size="{_num(font)}" font-weight="{weight}" '
        f'text-anchor="{anchor}" fill="{colour}" stroke="#ffffff" '
        f'stroke-width="{_num(st.px(3 * st.unit + 1))}" paint-order="stroke" '
        f'stroke-linejoin="round">{_text(label)}</text>',
        "</g>",
    ]


def _stroke(points: list[Point | None], st: _Style, width_scale: float = 1.0) -> list[str]:
    """The user's stroke: a red polyline with a dot at its start and an arrowhead at its
    end, so its direction is visible."""
    valid = [p for p in points if p is not None]
    lw = st.px(max(1.5, 3.5 * st.unit)) * width_scale
    out = [f'<g class="stroke" stroke="{STROKE}" fill="none">']
    for run in _runs(points):
        if len(run) >= 2:
            out.append(f'<polyline points="{_pts_attr(run)}" stroke-width="{_num(lw)}" '
                       f'stroke-linecap="round" stroke-linejoin="round"/>')
    if valid:
        sx, sy = valid[0]
        out.append(f'<circle class="start" cx="{_num(sx)}" cy="{_num(sy)}" '
                   f'r="{_num(st.px(max(3.0, 7.0 * st.unit)))}" fill="{STROKE}" stroke="#ffffff" '
                   f'stroke-width="{_num(st.px(max(1.0, 1.5 * st.unit)))}"/>')
    if len(valid) >= 2:
        tip = valid[-1]
        base = next((p for p in reversed(valid[:-1])
                     if math.hypot(p[0] - tip[0], p[1] - tip[1]) > 1e-6), None)
        if base is not None:
            dx, dy = tip[0] - base[0], tip[1] - base[1]
            norm = math.hypot(dx, dy)
            ux, uy = dx / norm, dy / norm
            size = st.px(max(6.0, 16.0 * st.unit))
            bx, by = tip[0] - ux * size, tip[1] - uy * size
            left = (bx - uy * size * 0.5, by + ux * size * 0.5)
            right = (bx + uy * size * 0.5, by - ux * size * 0.5)
            out.append(f'<polygon class="arrow" points="{_pts_attr([tip, left, right])}" '
                       f'fill="{STROKE}" stroke="none"/>')
    out.append("</g>")
    return out


@dataclass
class _LegendLine:
    """One legend row: text, and optionally a swatch in a colour (dashed for relational)."""

    text: str
    swatch: str | None = None
    bold: bool = False
    dashed: bool = False
    colour: str = TEXT


def _legend(lines: list[_LegendLine], width: float, height: float, st: _Style,
            avoid: Sequence[Point], top: float = 0.0) -> list[str]:
    """A caption box in the image corner that covers the fewest drawn points (ties go to
    top-left, top-right, bottom-left, bottom-right), text cut to fit 60% of the width."""
    font = st.small
    pad = 0.7 * font
    swatch_w = 2.2 * font
    max_chars = max(8, int((width * 0.6 - 2 * pad - swatch_w) / (MONO_ADVANCE * font)))
    rows: list[_LegendLine] = []
    for ln in lines:  # long rows wrap onto indented continuation rows without a swatch
        pieces = textwrap.wrap(ln.text, max_chars, subsequent_indent="  ",
                               break_on_hyphens=False) or [""]
        for k, piece in enumerate(pieces[:4]):
            rows.append(_LegendLine(_clip(piece, max_chars), ln.swatch if k == 0 else None,
                                    ln.bold, ln.dashed, ln.colour))
    lines = rows
    texts = [ln.text for ln in rows]
    line_h = 1.35 * font
    box_w = 2 * pad + swatch_w + max(len(t) for t in texts) * MONO_ADVANCE * font
    box_h = 2 * pad + line_h * len(lines) - (line_h - font) + 0.2 * font
    margin = max(6.0, 14.0 * st.unit)
    corners = [(margin, top + margin), (width - margin - box_w, top + margin),
               (margin, height - margin - box_h), (width - margin - box_w, height - margin - box_h)]
    pts = list(avoid)

    def covered(corner: Point) -> int:
        x0, y0 = corner
        return sum(1 for x, y in pts
                   if x0 - margin <= x <= x0 + box_w + margin
                   and y0 - margin <= y <= y0 + box_h + margin)

    x0, y0 = min(corners, key=covered)  # min() keeps the first of equals: deterministic
    out = [f'<g class="legend" font-family="{MONO}" font-size="{_num(font)}">',
           f'<rect x="{_num(x0)}" y="{_num(y0)}" width="{_num(box_w)}" height="{_num(box_h)}" '
           f'rx="{_num(4 * st.unit)}" fill="#ffffff" fill-opacity="0.88" stroke="#b8b8b8" '
           f'stroke-width="{_num(max(1.0, st.unit))}"/>']
    for i, (ln, text) in enumerate(zip(lines, texts)):
        base = y0 + pad + font + i * line_h
        if ln.swatch:
            sy = base - 0.33 * font
            dash = (f' stroke-dasharray="{_num(0.35 * font)},{_num(0.25 * font)}"'
                    if ln.dashed else "")
            out.append(f'<line x1="{_num(x0 + pad)}" y1="{_num(sy)}" '
                       f'x2="{_num(x0 + pad + swatch_w * 0.75)}" y2="{_num(sy)}" '
                       f'stroke="{ln.swatch}" stroke-width="{_num(max(2.0, 0.3 * font))}" '
                       f'stroke-linecap="round"{dash}/>')
        weight = ' font-weight="bold"' if ln.bold else ""
        out.append(f'<text x="{_num(x0 + pad + swatch_w)}" y="{_num(base)}" '
                   f'fill="{ln.colour}"{weight}>{_text(text)}</text>')
    out.append("</g>")
    return out


def _space_label(data: dict) -> str:
    """The sketch space as text: kind, its frame joint and the dynamic warping factor."""
    space = data.get("space") if isinstance(data.get("space"), dict) else {}
    kind = str(space.get("kind", "?"))
    parts = []
    if space.get("frame_joint"):
        parts.append(f"frame {space['frame_joint']}")
    dyn = _finite(space.get("dynamic"))
    if dyn:
        parts.append(f"dynamic {_num(dyn)}")
    return f"space {kind}" + (f" ({', '.join(parts)})" if parts else "")


def _range_label(data: dict) -> str:
    rng = data.get("range")
    if isinstance(rng, (list, tuple)) and len(rng) == 2:
        try:
            count = int(rng[1]) - int(rng[0]) + 1
            return f"range {rng[0]}-{rng[1]} ({count} frames)"
        except (TypeError, ValueError):
            pass
    return "range ?"


def _header_lines(data: dict, what: str) -> list[_LegendLine]:
    t_c = _t_c(data)
    return [
        _LegendLine(f"{what} {data.get('edit', '?')} | camera {data.get('camera', '?')} | "
                    f"t_c = {t_c if t_c is not None else '?'}", bold=True),
        _LegendLine(f"{_space_label(data)} | {_range_label(data)}"),
    ]


def _cand_label(i: int, cand: dict, chosen: bool) -> str:
    cost = _finite(cand.get("cost"))
    text = (f"[{i}] {cand.get('kind', '?')} cost {_num(cost) if cost is not None else '-'}"
            f"{' reversed' if cand.get('reversed') else ''}{' (chosen)' if chosen else ''}: "
            f"{_joints_label(cand.get('joints'))}")
    return text


def _speed_note(speed_lim: tuple[float, float] | None) -> str:
    if speed_lim is None:
        return ""
    return f", speed {_num(speed_lim[0])}-{_num(speed_lim[1])} units/s"


# --------------------------------------------------------------------------------------------
# the zoom inset

# The inset is drawn when the box around the chosen target and the stroke (and the edited
# target) is under ZOOM_COVER of the image width and of its height: then the full view shows
# it too small to judge whether the edited line lies on the stroke.
ZOOM_COVER = 0.4
ZOOM_PAD = 0.15  # margin around that box, as a fraction of its longer side
ZOOM_MIN_SIDE = 40.0  # the zoomed region is at least this many image pixels on each side
ZOOM_PANEL = 0.6  # the panel is at most this fraction of the image width (and height, below)
ZOOM_MARK = "#3a3a3a"
OFF_IMAGE = "#e2e2de"  # inside the panel but outside the camera image

Box = tuple[float, float, float, float]  # x0, y0, width, height


@dataclass(frozen=True)
class _Zoom:
    """Where the inset goes: the zoomed `box` of the image (image pixels), its `scale`, the
    `panel` it is drawn into and the `block` of the canvas holding label and panel (both in
    canvas pixels; "below" adds rows under the image, "beside" columns right of it)."""

    box: Box
    scale: float
    placement: str
    panel: Box
    block: Box
    title: str
    region: str

    @property
    def extra_w(self) -> float:
        return self.block[2] if self.placement == "beside" else 0.0

    @property
    def extra_h(self) -> float:
        return self.block[3] if self.placement == "below" else 0.0


def _zoom_box(polylines: Iterable[Sequence[Point | None]], width: float,
              height: float) -> Box | None:
    """The region to magnify: the bounding box of the points (clamped to the image), padded
    by ZOOM_PAD of its longer side, at least ZOOM_MIN_SIDE on each side and moved inside the
    image where it fits; None when no point is in the image or the points' box covers
    ZOOM_COVER or more of the image width or height (then the full view is enough)."""
    pts = [p for line in polylines for p in line if p is not None]
    if not any(0 <= x <= width and 0 <= y <= height for x, y in pts):
        return None
    xs = [min(max(x, 0.0), width) for x, _ in pts]
    ys = [min(max(y, 0.0), height) for _, y in pts]
    cw, ch = max(xs) - min(xs), max(ys) - min(ys)
    if cw >= ZOOM_COVER * width or ch >= ZOOM_COVER * height:
        return None
    pad = ZOOM_PAD * max(cw, ch)
    bw, bh = max(cw + 2 * pad, ZOOM_MIN_SIDE), max(ch + 2 * pad, ZOOM_MIN_SIDE)
    x0 = (min(xs) + max(xs)) / 2 - bw / 2
    y0 = (min(ys) + max(ys)) / 2 - bh / 2
    if bw <= width:
        x0 = min(max(x0, 0.0), width - bw)
    if bh <= height:
        y0 = min(max(y0, 0.0), height - bh)
    return x0, y0, bw, bh


def _frames_text(data: dict) -> str:
    rng = data.get("range")
    if (isinstance(rng, (list, tuple)) and len(rng) == 2
            and all(isinstance(r, int) and not isinstance(r, bool) for r in rng)):
        return f": frames {rng[0]}-{rng[1]}"
    return ""


def _zoom_layout(data: dict, box: Box | None, width: float, height: float,
                 st: _Style) -> _Zoom | None:
    """The inset's place and scale: below the image (panel at most ZOOM_PANEL of the image
    width and height) or beside it (at most ZOOM_PANEL of the width, the image height),
    whichever shows the zoomed region larger once the whole SVG is fitted to a page width;
    ties go below. The scale is rounded down to one decimal (it is printed in the label);
    None when there is no box or the scale would not exceed 1."""
    if box is None:
        return None
    bx, by, bw, bh = box
    gap = max(8.0, 20.0 * st.unit)
    font, small = st.font, st.small
    title = "zoom x00.0" + _frames_text(data)
    region = f"image x {_num(bx, 0)}-{_num(bx + bw, 0)}, y {_num(by, 0)}-{_num(by + bh, 0)} px"
    label_h = font + 1.6 * small
    label_w = max(len(title) * font, len(region) * small) * MONO_ADVANCE
    s_below = min(ZOOM_PANEL * width / bw, ZOOM_PANEL * height / bh)
    s_beside = min(ZOOM_PANEL * width / bw, (height - 2 * gap - label_h) / bh)
    col_w = max(bw * s_beside, label_w) + 2 * gap
    beside = s_beside > 0 and s_beside / (width + col_w) > s_below / width
    scale = math.floor((s_beside if beside else s_below) * 10 + 1e-9) / 10
    if scale <= 1.0:
        return None
    pw, ph = bw * scale, bh * scale
    if beside:
        col_w = max(pw, label_w) + 2 * gap
        block = (width, 0.0, col_w, height)
    else:
        block = (0.0, height, width, 2 * gap + label_h + ph)
    panel = (block[0] + gap, block[1] + gap + label_h, pw, ph)
    return _Zoom(box, scale, "beside" if beside else "below", panel, block,
                 f"zoom x{_num(scale, 1)}{_frames_text(data)}", region)


def _zoom_mark(zoom: _Zoom | None, st: _Style) -> list[str]:
    """The thin dashed rectangle on the full view around the zoomed region."""
    if zoom is None:
        return []
    x, y, w, h = zoom.box
    lw = max(1.0, 1.5 * st.unit)
    return [f'<rect class="zoom-mark" x="{_num(x)}" y="{_num(y)}" width="{_num(w)}" '
            f'height="{_num(h)}" fill="none" stroke="{ZOOM_MARK}" stroke-width="{_num(lw)}" '
            f'stroke-dasharray="{_num(4 * lw)},{_num(2.5 * lw)}"/>']


def _zoom_panel(zoom: _Zoom, scene: list[str], width: float, height: float,
                st: _Style) -> list[str]:
    """The inset: its label, and `scene` (drawn in image pixels with sizes divided by the
    scale) placed by translate/scale onto the panel and clipped to it. The clip path's id
    is a digest of what it clips, so several pictures inlined in one HTML page do not share
    an id unless they are identical."""
    bx, by, bw, bh = zoom.box
    px, py, pw, ph = zoom.panel
    s = zoom.scale
    font, small = st.font, st.small
    gap = max(8.0, 20.0 * st.unit)
    lw = max(1.0, 1.5 * st.unit)
    geometry = f"{_num(px)},{_num(py)},{_num(pw)},{_num(ph)},{_num(s, 1)}"
    digest = hashlib.sha256("\n".join([geometry, *scene]).encode("utf-8")).hexdigest()[:12]
    clip_id = f"zoom-clip-{digest}"
    lx, ly = zoom.block[0] + gap, zoom.block[1] + gap + font
    return [
        f'<g class="zoom" data-scale="{_num(s, 1)}" data-placement="{zoom.placement}" '
        f'data-box="{_num(bx)} {_num(by)} {_num(bw)} {_num(bh)}">',
        f'<rect class="zoom-block" x="{_num(zoom.block[0])}" y="{_num(zoom.block[1])}" '
        f'width="{_num(zoom.block[2])}" height="{_num(zoom.block[3])}" fill="#ffffff"/>',
        f'<text class="zoom-label" x="{_num(lx)}" y="{_num(ly)}" font-family="{MONO}" '
        f'font-size="{_num(font)}" font-weight="bold" fill="{TEXT}">{_text(zoom.title)}</text>',
        f'<text class="zoom-region" x="{_num(lx)}" y="{_num(ly + 1.4 * small)}" '
        f'font-family="{MONO}" font-size="{_num(small)}" fill="{TEXT}">'
        f"{_text(zoom.region)}</text>",
        f'<clipPath id="{clip_id}" clipPathUnits="userSpaceOnUse"><rect x="{_num(px)}" '
        f'y="{_num(py)}" width="{_num(pw)}" height="{_num(ph)}"/></clipPath>',
        f'<g class="zoom-view" clip-path="url(#{clip_id})">',
        f'<rect x="{_num(px)}" y="{_num(py)}" width="{_num(pw)}" height="{_num(ph)}" '
        f'fill="{OFF_IMAGE}"/>',
        f'<g class="zoom-content" transform="translate({_num(px - bx * s)} {_num(py - by * s)}) '
        f'scale({_num(s, 1)})">',
        f'<rect class="background" x="0" y="0" width="{_dim(width)}" height="{_dim(height)}" '
        f'fill="{BACKGROUND}"/>',
        *scene,
        "</g>",
        "</g>",
        f'<rect class="zoom-frame" x="{_num(px)}" y="{_num(py)}" width="{_num(pw)}" '
        f'height="{_num(ph)}" fill="none" stroke="{ZOOM_MARK}" stroke-width="{_num(lw)}"/>',
        "</g>",
    ]


# --------------------------------------------------------------------------------------------
# public pictures


def _space_scene(space: dict, bounds: tuple[float, float, float, float],
                 st: _Style) -> tuple[list[str], list[str]]:
    """What `space_svg` draws of a space, in image pixels: the candidates (the chosen one
    last), the correspondence ties and the t_c rings; and, apart, the stroke (drawn over
    the legend in the full view). `bounds` (x0, y0, x1, y1) keeps the t_c labels inside."""
    t_c = _t_c(space)
    cands = _candidates(space)
    chosen = _chosen(space)
    rings: list[str] = []
    order = [i for i in range(len(cands)) if i != chosen] + ([chosen] if chosen is not None
                                                               else [])
    out: list[str] = []
    for i in order:
        cand = cands[i]
        kind = str(cand.get("kind", ""))
        pts = _points(cand.get("points_px"))
        speed = _floats(cand.get("speed"), len(pts))
        lim = _speed_range(speed)
        strong = i == chosen
        colour = CHOSEN if strong else MUTED
        out.append(f'<g class="candidate" data-index="{i}" data-kind="{_attr(kind)}" '
                   f'data-joints="{_attr(_joints_label(cand.get("joints")))}" '
                   f'data-chosen="{"true" if strong else "false"}" stroke="{colour}">')
        out += _polyline_body(kind, pts, speed, lim, colour, st, strong)
        out.append("</g>")
        if kind in PATH_KINDS:
            ring = _tc_marker(pts, _frames_of(cand, space, len(pts)), t_c, bounds, st, strong)
            rings = rings + ring if strong else ring + rings  # the chosen ring last
    out = _brushed(space, cands, chosen, st) + out
    out += _correspondence(space, cands, chosen, st)
    out += rings
    return out, _stroke(_points(space.get("stroke_px")), st)


def _brushed(space: dict, cands: list[dict], chosen: int | None, st: _Style) -> list[str]:
    """Under the candidates: a wide translucent band over the chosen path's brushed
    segments (re-timing, linearize and smoothing brushes act only there)."""
    mask = space.get("brushed")
    if chosen is None or not isinstance(mask, list):
        return []
    pts = _points(cands[chosen].get("points_px"))
    if len(mask) != len(pts):
        return []
    width = st.px(26.0 * st.unit)
    out = [f'<g class="brushed" stroke="{BRUSHED}" stroke-opacity="0.55" '
           f'stroke-width="{_num(width)}" stroke-linecap="round" fill="none">']
    for i in range(len(pts) - 1):
        if mask[i] and mask[i + 1] and pts[i] is not None and pts[i + 1] is not None:
            (x0, y0), (x1, y1) = pts[i], pts[i + 1]
            out.append(f'<line x1="{_num(x0)}" y1="{_num(y0)}" x2="{_num(x1)}" '
                       f'y2="{_num(y1)}"/>')
    out.append("</g>")
    return out if len(out) > 2 else []


def _space_legend(space: dict) -> list[_LegendLine]:
    cands = _candidates(space)
    chosen = _chosen(space)
    legend = _header_lines(space, "edit")
    for i, cand in enumerate(cands):
        kind = str(cand.get("kind", ""))
        lim = _speed_range(_floats(cand.get("speed"), len(_points(cand.get("points_px")))))
        legend.append(_LegendLine(_cand_label(i, cand, i == chosen) + _speed_note(lim),
                                  swatch=CHOSEN if i == chosen else MUTED, bold=i == chosen,
                                  dashed=kind == "relational_line"))
    if not cands:
        legend.append(_LegendLine("no candidates"))
    legend.append(_LegendLine("stroke (dot = start, arrow = end); path width ~ joint speed",
                              swatch=STROKE))
    return legend


def space_svg(space: dict) -> str:
    """One edit's sketch space as the camera saw it, as SVG text.

    The full view is the camera image (`resolution`, canvas pixels 0..w x 0..h are image
    pixels as given), a group `<g class="full-view">`. Every candidate is a group
    `<g class="candidate">` drawn in a muted grey-blue, the chosen one in strong blue over a
    white halo and last of them; body lines carry joint dots, relational lines are dashed,
    joint and average paths are per-segment lines whose width grows with the joint's speed
    (1.5..8 px at 1080 px over that path's own min..max speed), so the timing the paper
    shows by thickness is visible here too. Path candidates get a ring at their t_c vertex
    labelled "t_c = N". A legend in the emptiest corner names edit, camera, space, range and
    each candidate's kind, joints and cost. The stroke (red, dot at its start, arrow at its
    end) is drawn last in the full view, on top of everything.

    When the chosen target and the stroke lie in a small part of the image (under 40% of
    its width and of its height), a zoom inset `<g class="zoom">` follows the full view,
    below or right of it (the canvas grows; the full view keeps its coordinates): the same
    drawing of that region, padded, magnified with aspect kept and clipped to the panel, with
    line widths and marks at their full-view size, labelled "zoom xS: frames A-B"; a thin
    dashed rectangle `zoom-mark` on the full view marks the region.
    """
    width, height = _resolution(space)
    st = _style(height)
    cands = _candidates(space)
    chosen = _chosen(space)
    focus = [_points(space.get("stroke_px"))]
    if chosen is not None:
        focus.append(_points(cands[chosen].get("points_px")))
    zoom = _zoom_layout(space, _zoom_box(focus, width, height), width, height, st)
    extra_w = zoom.extra_w if zoom else 0.0
    extra_h = zoom.extra_h if zoom else 0.0
    out = _svg_open(width + extra_w, height + extra_h,
                    f"sketch space of edit {space.get('edit', '?')}")
    out.append('<g class="full-view">')
    out += _image_frame(width, height, st)
    out += _zoom_mark(zoom, st)
    under, stroke = _space_scene(space, (0.0, 0.0, width, height), st)
    out += under
    # the legend avoids the stroke and the chosen target four times as hard as the others
    muted = [_points(c.get("points_px")) for i, c in enumerate(cands) if i != chosen]
    out += _legend(_space_legend(space), width, height, st,
                   _dense(muted, st) + _dense(focus, st) * 4)
    out += stroke
    out.append("</g>")
    if zoom is not None:
        bx, by, bw, bh = zoom.box
        z_under, z_stroke = _space_scene(space, (bx, by, bx + bw, by + bh),
                                         _Style(st.unit, zoom.scale))
        out += _zoom_panel(zoom, z_under + z_stroke, width, height, st)
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _correspondence(space: dict, cands: list[dict], chosen: int | None,
                    st: _Style) -> list[str]:
    """Thin dotted ties from the chosen target's vertices to their stroke points (c_i)."""
    corr = space.get("correspondence")
    if chosen is None or not isinstance(corr, list):
        return []
    pts = _points(cands[chosen].get("points_px"))
    out = [f'<g class="correspondence" stroke="{TEXT}" stroke-opacity="0.35" '
           f'stroke-width="{_num(st.px(max(0.8, 1.2 * st.unit)))}" '
           f'stroke-dasharray="{_num(st.px(3 * st.unit + 1))},{_num(st.px(3 * st.unit + 1))}">']
    for item in corr:
        if not isinstance(item, dict):
            continue
        v = item.get("vertex")
        c = _points([item.get("stroke_px")])[0]
        if not isinstance(v, int) or not 0 <= v < len(pts) or pts[v] is None or c is None:
            continue
        a = pts[v]
        out.append(f'<line x1="{_num(a[0])}" y1="{_num(a[1])}" x2="{_num(c[0])}" '  # type: ignore[index]
                   f'y2="{_num(c[1])}"/>')
    out.append("</g>")
    return out if len(out) > 2 else []


def _edit_scene(edit: dict, bounds: tuple[float, float, float, float],
                st: _Style) -> list[str]:
    """What `edit_svg` draws of an edit over the image, in image pixels: the original target
    (muted), the edited one (strong), the stroke over both and the t_c rings. `bounds`
    (x0, y0, x1, y1) keeps the t_c labels inside."""
    t_c = _t_c(edit)
    cands = _candidates(edit)
    chosen = _chosen(edit)
    cand = cands[chosen] if chosen is not None else {}
    kind = str(cand.get("kind", ""))
    original = _points(cand.get("points_px"))
    edited = _points(edit.get("edited_px"))
    frames = _frames_of(cand, edit, len(original))
    speed = _floats(cand.get("speed"), len(original))
    edited_speed = _floats(edit.get("edited_speed"), len(edited))
    lim = _speed_range(speed, edited_speed)
    out = [f'<g class="original" data-kind="{_attr(kind)}" stroke="{MUTED}" opacity="0.75">']
    out += _polyline_body(kind, original, speed, lim, MUTED, st, strong=False)
    out.append("</g>")
    out.append(f'<g class="edited" data-kind="{_attr(kind)}" stroke="{CHOSEN}">')
    out += _polyline_body(kind, edited, edited_speed, lim, CHOSEN, st, strong=True)
    out.append("</g>")
    # a thin stroke over the edited target: where the edit met it, a red line runs inside
    # the blue one; where it did not, the two visibly part
    out += _stroke(_points(edit.get("stroke_px")), st, width_scale=0.6)
    if kind in PATH_KINDS:
        out += _tc_marker(original, frames, t_c, bounds, st, strong=False)
        edited_frames = frames if frames is not None and len(edited) == len(original) else None
        out += _tc_marker(edited, edited_frames, t_c, bounds, st, strong=True)
    return out


def edit_svg(edit: dict) -> str:
    """One edit as SVG text: the camera view with the original chosen target (muted), the
    stroke (translucent red) and the edited target (strong, on top; paths thicker where
    faster, from `edited_speed`, on one speed scale shared with the original so re-timing
    shows as a change of width), t_c marked on both; below the image a panel with a caption
    of the residual before/after (mean/max, px) and a line plot over the range of the
    per-frame stroke residual (px, left axis, red) and the maximum joint displacement (file
    units, right axis, blue), with axis labels, t_c and min/max annotations.

    The canvas pixels 0..w x 0..h are the image, a group `<g class="full-view">`. When the
    original and edited targets and the stroke lie in a small part of the image, a zoom
    inset as in `space_svg` (the same drawing magnified, "zoom xS: frames A-B", the region
    marked on the full view) lies between the image and the plot or right of the image;
    otherwise the plot is right below the image.
    """
    width, height = _resolution(edit)
    st = _style(height)
    cands = _candidates(edit)
    chosen = _chosen(edit)
    cand = cands[chosen] if chosen is not None else {}
    kind = str(cand.get("kind", ""))
    original = _points(cand.get("points_px"))
    edited = _points(edit.get("edited_px"))
    stroke = _points(edit.get("stroke_px"))
    speed = _floats(cand.get("speed"), len(original))
    edited_speed = _floats(edit.get("edited_speed"), len(edited))
    zoom = _zoom_layout(edit, _zoom_box([original, edited, stroke], width, height), width,
                        height, st)
    extra_w = zoom.extra_w if zoom else 0.0
    extra_h = zoom.extra_h if zoom else 0.0
    panel_h = math.ceil(max(0.4 * height, 18.0 * st.font))
    out = _svg_open(width + extra_w, height + extra_h + panel_h,
                    f"edit {edit.get('edit', '?')}")
    out.append('<g class="full-view">')
    out += _image_frame(width, height, st)
    out += _zoom_mark(zoom, st)
    out += _edit_scene(edit, (0.0, 0.0, width, height), st)

    joints = f"{kind or '?'} {_joints_label(cand.get('joints'))}"
    legend = _header_lines(edit, "edit")
    legend += [_LegendLine(f"original {joints}{_speed_note(_speed_range(speed))}", swatch=MUTED,
                           dashed=kind == "relational_line"),
               _LegendLine(f"edited {joints}{_speed_note(_speed_range(edited_speed))}",
                           swatch=CHOSEN, bold=True, dashed=kind == "relational_line"),
               _LegendLine("stroke (dot = start, arrow = end)"
                           + ("; path width ~ joint speed, one scale" if kind in PATH_KINDS
                              else ""), swatch=STROKE)]
    out += _legend(legend, width, height, st,
                   _dense([original], st) + _dense([edited, stroke], st) * 4)
    out.append("</g>")
    if zoom is not None:
        bx, by, bw, bh = zoom.box
        scene = _edit_scene(edit, (bx, by, bx + bw, by + bh), _Style(st.unit, zoom.scale))
        out += _zoom_panel(zoom, scene, width, height, st)
    out += _plot_panel(edit, width, height + extra_h, panel_h, st)
    out.append("</svg>")
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------------------
# the per-frame plot


def _nice_step(span: float, count: int) -> float:
    """A 1/2/2.5/5 x 10^k step giving about `count` intervals over `span`."""
    raw = span / max(count, 1)
    if raw <= 0:
        return 1.0
    mag = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * mag >= raw * (1 - 1e-9):
            return m * mag
    return 10.0 * mag


def _tick_text(value: float, step: float) -> str:
    decimals = 0 if step >= 1 and float(step).is_integer() else (1 if step >= 0.1 else 2)
    return _num(value, decimals)


def _residual_caption(edit: dict) -> str:
    res = edit.get("residual_px") if isinstance(edit.get("residual_px"), dict) else {}

    def pair(key: str) -> str:
        part = res.get(key) if isinstance(res.get(key), dict) else {}
        mean, mx = _finite(part.get("mean")), _finite(part.get("max"))
        return (f"mean {_num(mean) if mean is not None else '-'} / "
                f"max {_num(mx) if mx is not None else '-'} px")

    return f"stroke residual  before: {pair('before')}   after: {pair('after')}"


def _plot_panel(edit: dict, width: float, top: float, panel_h: float, st: _Style) -> list[str]:
    """The panel below the image: a caption line with the residual before/after, one key row
    per series (with its min/max and their frames), and the two-series per-frame plot."""
    font, small = st.font, st.small
    out = [f'<g class="plot" font-size="{_num(small)}">',
           f'<rect x="0" y="{_dim(top)}" width="{_dim(width)}" height="{_dim(panel_h)}" '
           f'fill="#ffffff"/>',
           f'<line x1="0" y1="{_dim(top)}" x2="{_dim(width)}" y2="{_dim(top)}" '
           f'stroke="{FRAME}" stroke-width="{_num(max(1.0, 2.0 * st.unit))}"/>',
           f'<text class="caption" x="{_num(1.0 * font)}" y="{_num(top + 1.6 * font)}" '
           f'font-size="{_num(font)}" font-weight="bold" fill="{TEXT}">'
           f"{_text(_residual_caption(edit))}</text>"]
    per = edit.get("per_frame") if isinstance(edit.get("per_frame"), dict) else {}
    fr_raw = per.get("frames") if isinstance(per.get("frames"), list) else []
    frames = [_finite(f) for f in fr_raw]
    resid = _floats(per.get("residual_px"), len(frames)) or []
    disp = _floats(per.get("displacement"), len(frames)) or []
    xs = [f for f in frames if f is not None]
    if not xs or not (any(v is not None for v in resid) or any(v is not None for v in disp)):
        out.append(f'<text x="{_num(font)}" y="{_num(top + 3.4 * font)}" fill="{TEXT}">'
                   "no per-frame figures</text>")
        out.append("</g>")
        return out

    left, right = 6.5 * font, width - 6.5 * font
    y_top, y_bot = top + 5.2 * font, top + panel_h - 3.0 * font
    x_lo, x_hi = min(xs), max(xs)
    rng = edit.get("range")
    if isinstance(rng, (list, tuple)) and len(rng) == 2:
        lo, hi = _finite(rng[0]), _finite(rng[1])
        if lo is not None and hi is not None:
            x_lo, x_hi = min(x_lo, lo), max(x_hi, hi)
    if x_hi - x_lo < 1e-9:
        x_lo, x_hi = x_lo - 0.5, x_hi + 0.5

    def px(f: float) -> float:
        return left + (f - x_lo) / (x_hi - x_lo) * (right - left)

    axis_w = _num(max(1.0, 1.5 * st.unit))
    out.append(f'<rect class="plot-area" x="{_num(left)}" y="{_num(y_top)}" '
               f'width="{_num(right - left)}" height="{_num(y_bot - y_top)}" fill="#fbfbfb" '
               f'stroke="#9a9a9a" stroke-width="{axis_w}"/>')
    step = max(1.0, round(_nice_step(x_hi - x_lo, 8)))
    k = math.ceil(x_lo / step - 1e-9)
    while k * step <= x_hi + 1e-9:
        f = k * step
        out.append(f'<line x1="{_num(px(f))}" y1="{_num(y_bot)}" x2="{_num(px(f))}" '
                   f'y2="{_num(y_bot + 0.4 * small)}" stroke="#555555" stroke-width="{axis_w}"/>')
        out.append(f'<text x="{_num(px(f))}" y="{_num(y_bot + 1.4 * small)}" '
                   f'text-anchor="middle" fill="{TEXT}">{_tick_text(f, step)}</text>')
        k += 1
    out.append(f'<text class="axis-label" x="{_num((left + right) / 2)}" '
               f'y="{_num(y_bot + 2.7 * small)}" text-anchor="middle" fill="{TEXT}">frame</text>')
    t_c = _t_c(edit)
    if t_c is not None and x_lo <= t_c <= x_hi:
        out.append(f'<line class="tc" x1="{_num(px(t_c))}" y1="{_num(y_top)}" '
                   f'x2="{_num(px(t_c))}" y2="{_num(y_bot)}" stroke="#444444" '
                   f'stroke-width="{axis_w}" stroke-dasharray="{_num(small * 0.4)},'
                   f'{_num(small * 0.3)}"/>')
        out.append(f'<text x="{_num(px(t_c))}" y="{_num(y_top - 0.35 * small)}" '
                   f'text-anchor="middle" fill="#444444">t_c = {t_c}</text>')
    rows = [top + 2.9 * font, top + 4.0 * font]
    out += _series(frames, resid, "residual", "px", STROKE, "left", px, left, right,
                   y_top, y_bot, rows[0], st, "stroke residual (px)", "residual (px)")
    out += _series(frames, disp, "displacement", "", DISPLACEMENT, "right", px, left, right,
                   y_top, y_bot, rows[1], st, "max joint displacement (file units)",
                   "displacement")
    out.append("</g>")
    return out


def _series(frames: list[float | None], values: list[float | None], name: str, unit: str,
            colour: str, side: str, px, left: float, right: float, y_top: float,
            y_bot: float, key_y: float, st: _Style, label: str, short: str) -> list[str]:
    """One plotted series on its own axis (left or right side, from 0 to a nice maximum):
    axis ticks, the rotated axis label (`short` when `label` is longer than the axis), the
    line with dots, rings at its min and max, and a key row above the plot naming it with
    the min/max values and their frames."""
    pairs = [(f, v) for f, v in zip(frames, values) if f is not None and v is not None]
    if not pairs:
        return []
    small = st.small
    v_max = max(v for _, v in pairs)
    v_min = min(v for _, v in pairs)
    lo = min(0.0, v_min)
    step = _nice_step(max(v_max - lo, 1e-9), 4)
    hi = lo + step * max(1, math.ceil((v_max - lo) / step - 1e-9))

    def py(v: float) -> float:
        return y_bot - (v - lo) / (hi - lo) * (y_bot - y_top)

    axis_x = left if side == "left" else right
    tick_dir = -1 if side == "left" else 1
    anchor = "end" if side == "left" else "start"
    axis_w = _num(max(1.0, 1.5 * st.unit))
    line_w = _num(max(1.5, 2.5 * st.unit))
    dash = "" if side == "left" else (f' stroke-dasharray="{_num(small * 0.6)},'
                                      f'{_num(small * 0.3)}"')
    out = [f'<g class="series" data-series="{name}">',
           f'<line x1="{_num(axis_x)}" y1="{_num(y_top)}" x2="{_num(axis_x)}" y2="{_num(y_bot)}" '
           f'stroke="{colour}" stroke-width="{line_w}"/>']
    n_ticks = round((hi - lo) / step)
    for i in range(n_ticks + 1):
        v = lo + i * step
        y = py(v)
        out.append(f'<line x1="{_num(axis_x)}" y1="{_num(y)}" '
                   f'x2="{_num(axis_x + tick_dir * 0.4 * small)}" y2="{_num(y)}" '
                   f'stroke="{colour}" stroke-width="{axis_w}"/>')
        out.append(f'<text x="{_num(axis_x + tick_dir * 0.7 * small)}" '
                   f'y="{_num(y + 0.35 * small)}" text-anchor="{anchor}" fill="{colour}">'
                   f"{_tick_text(v, step)}</text>")
    lx = axis_x + tick_dir * 4.6 * small
    ly = (y_top + y_bot) / 2
    rot = -90 if side == "left" else 90
    axis_label = label if len(label) * 0.58 * small <= y_bot - y_top else short
    out.append(f'<text class="axis-label" x="{_num(lx)}" y="{_num(ly)}" text-anchor="middle" '
               f'transform="rotate({rot} {_num(lx)} {_num(ly)})" fill="{colour}">'
               f"{_text(axis_label)}</text>")
    pts = [(px(f), py(v)) for f, v in pairs]
    if len(pts) >= 2:
        out.append(f'<polyline points="{_pts_attr(pts)}" fill="none" stroke="{colour}" '
                   f'stroke-width="{line_w}" stroke-linejoin="round"{dash}/>')
    r = max(1.5, 3.0 * st.unit)
    for x, y in pts:
        out.append(f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(r)}" fill="{colour}"/>')
    i_max = max(range(len(pairs)), key=lambda i: pairs[i][1])  # first of equals
    i_min = min(range(len(pairs)), key=lambda i: pairs[i][1])
    suffix = f" {unit}" if unit else ""
    notes = []
    for which, i in (("min", i_min), ("max", i_max)):
        f, v = pairs[i]
        x, y = pts[i]
        notes.append(f"{which} {_num(v)}{suffix} @ frame {_num(f, 0)}")
        out.append(f'<circle class="{which}" cx="{_num(x)}" cy="{_num(y)}" r="{_num(r * 2.2)}" '
                   f'fill="none" stroke="{colour}" stroke-width="{line_w}"/>')
    key_x = left
    out.append(f'<line x1="{_num(key_x)}" y1="{_num(key_y - 0.33 * small)}" '
               f'x2="{_num(key_x + 2.0 * small)}" y2="{_num(key_y - 0.33 * small)}" '
               f'stroke="{colour}" stroke-width="{line_w}"{dash}/>')
    out.append(f'<text class="annotation" x="{_num(key_x + 2.6 * small)}" y="{_num(key_y)}" '
               f'fill="{colour}">{_text(label)} ({side} axis): {_text(", ".join(notes))}'
               f"</text>")
    out.append("</g>")
    return out


# --------------------------------------------------------------------------------------------
# the HTML report


_CSS = """
body { font-family: DejaVu Sans, Helvetica, Arial, sans-serif; margin: 24px; color: #1e1e1e;
       background: #ffffff; }
h1 { font-size: 22px; margin: 0 0 12px 0; }
h2 { font-size: 18px; margin: 28px 0 8px 0; }
table { border-collapse: collapse; margin: 8px 0 16px 0; font-size: 14px; }
th, td { border: 1px solid #c8c8c8; padding: 4px 8px; text-align: left; vertical-align: top; }
th { background: #efefef; }
td.num { text-align: right; font-family: DejaVu Sans Mono, Menlo, Consolas, monospace; }
tr.fail td { background: #fde3e3; }
td.fail { color: #c0141c; font-weight: bold; }
td.pass { color: #17742b; font-weight: bold; }
dl.inputs { display: grid; grid-template-columns: max-content auto; gap: 2px 14px;
            font-size: 14px; }
dl.inputs dt { font-weight: bold; }
dl.inputs dd { margin: 0; font-family: DejaVu Sans Mono, Menlo, Consolas, monospace;
               word-break: break-all; }
.figure svg { max-width: 100%; height: auto; border: 1px solid #d0d0d0; }
table.figures td:first-child { font-weight: bold; white-space: nowrap; }
"""

_SKIP_FIGURES = ("per_vertex_after",)


def _residual_figures(edit: dict) -> tuple[list[float | None], float | None]:
    """[before mean, before max, after mean, after max] and the after max (for pass/fail)."""
    res = edit.get("residual_px") if isinstance(edit.get("residual_px"), dict) else {}
    vals: list[float | None] = []
    for key in ("before", "after"):
        part = res.get(key) if isinstance(res.get(key), dict) else {}
        vals += [_finite(part.get("mean")), _finite(part.get("max"))]
    return vals, vals[3]


def _compact(value: object, depth: int = 0) -> str:
    """A short readable text for a figure of any JSON shape (floats with two decimals, long
    numeric lists summarised)."""
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "-"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _num(value) if math.isfinite(value) else str(value)
    if isinstance(value, dict):
        if not value:
            return "-"
        inner = ", ".join(f"{k}: {_compact(v, depth + 1)}" for k, v in value.items()
                          if k not in _SKIP_FIGURES)
        return f"{{{inner}}}" if depth else inner
    if isinstance(value, (list, tuple)):
        if not value:
            return "none"
        nums = [_finite(v) for v in value if not isinstance(v, bool)]
        if len(value) > 8 and all(v is not None for v in nums) and len(nums) == len(value):
            return f"{len(value)} values, {_num(min(nums))}..{_num(max(nums))}"  # type: ignore[type-var]
        items = [_compact(v, depth + 1) for v in value[:8]]
        more = f", ... ({len(value)} in all)" if len(value) > 8 else ""
        flat = all(not isinstance(v, (dict, list, tuple)) for v in value)
        joined = (", " if flat else "; ").join(items) + more
        return joined if depth == 0 else f"[{joined}]"
    return str(value)


def _target_text(edit: dict) -> str:
    target = edit.get("target") if isinstance(edit.get("target"), dict) else {}
    return f"{target.get('kind', '?')} {_joints_label(target.get('joints'))}"


def html_report(report: dict, edit_svgs: list[str]) -> str:
    """One self-contained HTML page for a run: a header with the tool version and the input
    files with their sha256, a summary table (one row per edit: target, range, residual
    before/after mean/max, solver status, pass/fail against `max_residual_px` (default 3),
    fails in red), then per edit its SVG inline and a table of its other figures.

    No scripts and no external resources (styles inline, SVG inline), so the page can be
    archived or mailed on its own. `edit_svgs[i]` belongs to `report["edits"][i]`.
    """
    threshold = _finite(report.get("max_residual_px"))
    threshold = 3.0 if threshold is None else threshold
    tool = report.get("tool") if isinstance(report.get("tool"), dict) else {}
    inputs = report.get("inputs") if isinstance(report.get("inputs"), dict) else {}
    edits = [e for e in report.get("edits", []) if isinstance(e, dict)] \
        if isinstance(report.get("edits"), list) else []
    clip = inputs.get("clip")
    title = f"SketchiMo edit report{': ' + str(clip) if clip else ''}"
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8"/>',
           f"<title>{_text(title)}</title>", f"<style>{_CSS}</style>", "</head>", "<body>",
           f"<h1>{_text(title)}</h1>", '<dl class="inputs">']
    rows = [("tool version", tool.get("version")), ("clip", clip),
            ("clip sha256", inputs.get("clip_sha256")), ("spec", inputs.get("spec")),
            ("spec sha256", inputs.get("spec_sha256")),
            ("max residual", f"{_num(threshold)} px")]
    for key, value in rows:
        if value is not None and value != "":
            out.append(f"<dt>{_text(key)}</dt><dd>{_text(value)}</dd>")
    out.append("</dl>")

    n_fail = 0
    table = ['<table class="summary">', "<thead><tr><th>edit</th><th>target</th>"
             "<th>range</th><th>before mean px</th><th>before max px</th>"
             "<th>after mean px</th><th>after max px</th><th>solver</th><th>result</th>"
             "</tr></thead>", "<tbody>"]
    for i, edit in enumerate(edits):
        vals, after_max = _residual_figures(edit)
        ok = after_max is not None and after_max <= threshold
        n_fail += 0 if ok else 1
        solver = edit.get("solver") if isinstance(edit.get("solver"), dict) else {}
        rng = edit.get("range")
        rng_text = (f"{rng[0]}-{rng[1]}" if isinstance(rng, (list, tuple)) and len(rng) == 2
                    else "?")
        index = edit.get("edit", edit.get("index", i))
        cells = "".join(f'<td class="num">{_num(v) if v is not None else "-"}</td>'
                        for v in vals)
        verdict = "pass" if ok else "fail"
        table.append(f'<tr class="{verdict}"><td><a href="#edit-{i}">{_text(index)}</a></td>'
                     f"<td>{_text(_target_text(edit))}</td><td>{_text(rng_text)}</td>{cells}"
                     f"<td>{_text(solver.get('status', '?'))}</td>"
                     f'<td class="{verdict}">{verdict.upper()}</td></tr>')
    table += ["</tbody>", "</table>"]
    out.append(f"<p>{len(edits)} edit{'s' if len(edits) != 1 else ''}, {n_fail} failing "
               f"(after max residual above {_num(threshold)} px).</p>")
    out += table

    for i in range(max(len(edits), len(edit_svgs))):
        edit = edits[i] if i < len(edits) else {}
        index = edit.get("edit", edit.get("index", i))
        out.append(f'<section id="edit-{i}">')
        out.append(f"<h2>Edit {_text(index)}: {_text(_target_text(edit))}, frames "
                   f"{_text(_range_label(edit).removeprefix('range '))}</h2>")
        svg = edit_svgs[i] if i < len(edit_svgs) else ""
        if svg.lstrip().startswith("<?xml"):  # an XML declaration is not valid inside HTML
            svg = svg.split("?>", 1)[1]
        out.append(f'<div class="figure">{svg.strip()}</div>' if svg.strip()
                   else "<p>no figure</p>")
        if edit:
            out.append('<table class="figures"><tbody>')
            for key, value in edit.items():
                if key in _SKIP_FIGURES:
                    continue
                out.append(f"<tr><td>{_text(key)}</td><td>{_text(_compact(value))}</td></tr>")
            out.append("</tbody></table>")
        out.append("</section>")
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"
