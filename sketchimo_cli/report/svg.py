"""SVG primitives shared by the report's pictures: number formatting, colours, sizes, joint
paths and lines, the stroke, the t_c ring, legends and label placement.

Everything returns SVG text lines and is deterministic: numbers are printed with fixed
decimals and never in exponent notation. Input points come from JSON-like dicts, so malformed
or non-finite entries are tolerated (they break a polyline instead of failing the picture).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING
from xml.sax.saxutils import escape

from ..targets import TARGET_KINDS

if TYPE_CHECKING:
    from .labels import LabelPlacer

SVG_NS = "http://www.w3.org/2000/svg"

# Colours: the chosen/edited target is strong blue, the input a muted grey-blue, the stroke
# red (the paper's sketch colour); they also differ in lightness and width, so they stay
# apart for common colour blindness.
BACKGROUND = "#f6f6f3"
FRAME = "#7d7d7d"
BRUSHED = "#f0a020"   # the brushed part of a path (timing and smoothing brushes)
CHOSEN = "#1450a8"
MUTED = "#93a4b8"
MUTED_RING = "#5f738a"
STROKE = "#d62728"
CONDITIONED = "#8c2d9c"  # the conditioned stroke, when the report carries one
DISPLACEMENT = "#1450a8"
INPUT_POSE = "#8a8a8a"
EDITED_POSE = "#1450a8"
GROUND = "#6b5a3a"
HELD = "#17742b"
TEXT = "#1e1e1e"

SANS = "DejaVu Sans, Helvetica, Arial, sans-serif"
MONO = "DejaVu Sans Mono, Menlo, Consolas, monospace"
MONO_ADVANCE = 0.61  # width of one monospace character per font size (legend box estimate)
SANS_ADVANCE = 0.58  # average width of a sans-serif character per font size

PATH_KINDS = tuple(name for name, kind in TARGET_KINDS.items() if kind.is_path)
"""The target kinds drawn as paths over time (from the registry, targets/)."""

Point = tuple[float, float]
Box = tuple[float, float, float, float]  # x0, y0, width, height


# --------------------------------------------------------------------------------------------
# formatting


def num(value: float, decimals: int = 2) -> str:
    """A number with fixed decimals, never in exponent notation and never '-0.00'."""
    text = f"{float(value):.{decimals}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]
    return text


def dim(value: float) -> str:
    """An image dimension: an integer when it is one, else two decimals."""
    v = float(value)
    return str(int(v)) if v.is_integer() else num(v)


def attr(text: object) -> str:
    """Text made safe inside a double-quoted XML attribute."""
    return escape(str(text), {'"': "&quot;"})


def text(value: object) -> str:
    """Text made safe as XML character data."""
    return escape(str(value))


def finite(value: object) -> float | None:
    """A finite float, or None for anything else (None, NaN, inf, strings)."""
    if isinstance(value, bool):
        return None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def points(raw: object) -> list[Point | None]:
    """Pixel points from a JSON list of [x, y]; malformed or non-finite entries become None so
    vertex indices still line up with per-vertex lists (frames, speed)."""
    out: list[Point | None] = []
    for item in raw if isinstance(raw, (list, tuple)) else []:
        if isinstance(item, (list, tuple)) and len(item) >= 2:
            x, y = finite(item[0]), finite(item[1])
            out.append((x, y) if x is not None and y is not None else None)
        else:
            out.append(None)
    return out


def runs(pts: Sequence[Point | None]) -> list[list[Point]]:
    """Consecutive runs of valid points (a polyline is broken where a point is missing)."""
    out: list[list[Point]] = [[]]
    for p in pts:
        if p is None:
            if out[-1]:
                out.append([])
        else:
            out[-1].append(p)
    return [r for r in out if r]


def pts_attr(pts: Iterable[Point]) -> str:
    """The `points` attribute of a polyline/polygon."""
    return " ".join(f"{num(x)},{num(y)}" for x, y in pts)


def floats(raw: object, length: int) -> list[float | None] | None:
    """A per-vertex list of numbers of exactly `length` entries, or None when absent or of
    the wrong length (then it cannot be matched to the vertices)."""
    if not isinstance(raw, (list, tuple)) or len(raw) != length:
        return None
    return [finite(v) for v in raw]


def joints_label(joints: object) -> str:
    """Joint names of a candidate as one short label."""
    if isinstance(joints, (list, tuple)):
        return ",".join(str(j) for j in joints) or "-"
    return str(joints) if joints is not None else "-"


def clip_text(value: str, max_chars: int) -> str:
    """Text cut to max_chars with an ellipsis."""
    if max_chars < 2 or len(value) <= max_chars:
        return value
    return value[: max_chars - 1] + "\u2026"


def as_dict(value: object) -> dict:
    return value if isinstance(value, dict) else {}


def as_list(value: object) -> list:
    return value if isinstance(value, list) else []


def frame_of(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


# --------------------------------------------------------------------------------------------
# sizes


@dataclass(frozen=True)
class Style:
    """Sizes on the page, in display pixels. `zoom` is the magnification of the coordinates
    a drawing is placed under (a camera view scaled onto the page): every size is divided by
    it, so lines, dots and labels come out at their page size whatever the magnification.
    Text is never under 12 px on the page."""

    zoom: float = 1.0

    def px(self, value: float) -> float:
        """A size in page pixels as a size in the drawing's coordinates."""
        return value / self.zoom

    @property
    def font(self) -> float:
        return self.px(15.0)

    @property
    def small(self) -> float:
        return self.px(12.5)

    @property
    def line(self) -> float:
        return self.px(2.4)

    @property
    def speed_min(self) -> float:
        return self.px(1.5)

    @property
    def speed_max(self) -> float:
        return self.px(7.0)

    @property
    def dot(self) -> float:
        return self.px(3.6)

    @property
    def ring(self) -> float:
        return self.px(10.0)


PAGE = Style()


def svg_open(width: float, height: float, title: str) -> list[str]:
    """The root element of a `width` x `height` canvas (page pixels)."""
    return [
        f'<svg xmlns="{SVG_NS}" width="{dim(width)}" height="{dim(height)}" '
        f'viewBox="0 0 {dim(width)} {dim(height)}" font-family="{SANS}">',
        f"<title>{text(title)}</title>",
    ]


# --------------------------------------------------------------------------------------------
# targets and strokes


def _segment_widths(speed: Sequence[float | None], lo: float, hi: float,
                    st: Style) -> list[float]:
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


def speed_range(*speeds: Sequence[float | None] | None) -> tuple[float, float] | None:
    vals = [v for sp in speeds if sp for v in sp if v is not None]
    return (min(vals), max(vals)) if vals else None


def polyline_body(kind: str, pts: list[Point | None], speed: list[float | None] | None,
                  speed_lim: tuple[float, float] | None, colour: str, st: Style,
                  strong: bool) -> list[str]:
    """The lines of one target: per-segment lines with speed widths for paths that have a
    speed, dashed polylines for relational lines, polylines with joint dots for body lines.
    Elements are opaque; a fade is the enclosing group's `opacity`."""
    out: list[str] = []
    if strong:  # a white halo under the strong target separates it from what lies beneath
        halo = (st.speed_max if kind in PATH_KINDS and speed else st.line) + st.px(5.0)
        for run in runs(pts):
            if len(run) >= 2:
                out.append(f'<polyline class="halo" points="{pts_attr(run)}" fill="none" '
                           f'stroke="#ffffff" stroke-opacity="0.85" '
                           f'stroke-width="{num(halo)}" stroke-linecap="round" '
                           f'stroke-linejoin="round"/>')
    if kind in PATH_KINDS and speed is not None and speed_lim is not None:
        widths = _segment_widths(speed, speed_lim[0], speed_lim[1], st)
        for i, w in enumerate(widths):
            a, b = pts[i], pts[i + 1]
            if a is None or b is None:
                continue
            out.append(f'<line class="seg" x1="{num(a[0])}" y1="{num(a[1])}" '
                       f'x2="{num(b[0])}" y2="{num(b[1])}" stroke="{colour}" '
                       f'stroke-width="{num(w)}" stroke-linecap="round"/>')
        return out
    dash = ""
    if kind == "relational_line":
        dash = f' stroke-dasharray="{num(4 * st.line)},{num(2.5 * st.line)}"'
    width = st.line * (1.3 if strong else 1.0)
    if kind in PATH_KINDS:
        width = (st.speed_min + st.speed_max) / 2
    for run in runs(pts):
        if len(run) >= 2:
            out.append(f'<polyline class="line" points="{pts_attr(run)}" fill="none" '
                       f'stroke="{colour}" stroke-width="{num(width)}" stroke-linecap="round" '
                       f'stroke-linejoin="round"{dash}/>')
    if kind not in PATH_KINDS:   # a line: a dot on every joint
        r = st.dot * (1.2 if strong else 1.0)
        for p in pts:
            if p is not None:
                out.append(f'<circle class="joint" cx="{num(p[0])}" cy="{num(p[1])}" '
                           f'r="{num(r)}" fill="{colour}" stroke="#ffffff" '
                           f'stroke-width="{num(st.px(1.0))}"/>')
    elif len([p for p in pts if p is not None]) == 1:  # a one-vertex path: a dot
        p = next(p for p in pts if p is not None)
        out.append(f'<circle class="joint" cx="{num(p[0])}" cy="{num(p[1])}" '
                   f'r="{num(st.dot)}" fill="{colour}"/>')
    return out


def frame_ticks(pts: list[Point | None], colour: str, st: Style, cls: str,
                bars: bool = False) -> list[str]:
    """A mark at every frame's vertex of a path, so their spacing shows the speed: a dot on
    the path, or (`bars`) a short bar standing off its left side, so the input's marks stay
    visible beside the edited path's dots where the two paths coincide."""
    out = [f'<g class="frame-ticks {cls}" fill="{colour}" stroke="{colour}">']
    for i, p in enumerate(pts):
        if p is None:
            continue
        if not bars:
            out.append(f'<circle cx="{num(p[0])}" cy="{num(p[1])}" r="{num(st.px(2.6))}" '
                       f'stroke="#ffffff" stroke-width="{num(st.px(0.8))}"/>')
            continue
        a = next((q for q in reversed(pts[:i]) if q is not None), p)
        b = next((q for q in pts[i + 1:] if q is not None), p)
        dx, dy = b[0] - a[0], b[1] - a[1]
        norm = math.hypot(dx, dy)
        nx, ny = (dy / norm, -dx / norm) if norm > 1e-9 else (0.0, -1.0)
        near, far = st.px(4.0), st.px(11.0)
        out.append(f'<line x1="{num(p[0] + nx * near)}" y1="{num(p[1] + ny * near)}" '
                   f'x2="{num(p[0] + nx * far)}" y2="{num(p[1] + ny * far)}" '
                   f'stroke-width="{num(st.px(1.6))}"/>')
    out.append("</g>")
    return out if len(out) > 2 else []


def tc_marker(pts: list[Point | None], frames: list[int | None] | None, t_c: int | None,
              bounds: Box, st: Style, strong: bool, label: str | None = None,
              placer: LabelPlacer | None = None) -> list[str]:
    """A ring at the vertex whose frame is t_c and a label beside it (flipped inside
    `bounds`, x0, y0, w, h, or where `placer` finds room); `label` None means "t_c = N",
    "" means no label."""
    if t_c is None or frames is None:
        return []
    idx = next((i for i, f in enumerate(frames) if f == t_c and pts[i] is not None), None)
    if idx is None:
        return []
    x, y = pts[idx]  # type: ignore[misc]
    r = st.ring * (1.0 if strong else 0.8)
    colour = TEXT if strong else MUTED_RING
    lw = st.px(2.5 if strong else 1.8)
    out = [f'<g class="tc" data-frame="{t_c}" data-vertex="{idx}">',
           f'<circle cx="{num(x)}" cy="{num(y)}" r="{num(r)}" fill="none" stroke="#ffffff" '
           f'stroke-width="{num(lw + st.px(3))}"/>',
           f'<circle cx="{num(x)}" cy="{num(y)}" r="{num(r)}" fill="none" stroke="{colour}" '
           f'stroke-width="{num(lw)}"/>']
    words = f"t_c = {t_c}" if label is None else label
    if words:
        font = st.font if strong else st.small
        gap = r + st.px(3.0)
        anchor, tx = "start", x + gap
        if tx + len(words) * SANS_ADVANCE * font > bounds[0] + bounds[2]:
            anchor, tx = "end", x - gap
        ty = y - gap
        if ty - font < bounds[1]:
            ty = y + gap + font
        spot = placer.place(x, y, words, font, gap) if placer else (tx, ty, anchor)
        if spot is not None:
            out.append(halo_text(spot[0], spot[1], words, font, colour, st, spot[2],
                                 bold=strong))
    out.append("</g>")
    return out


def halo_text(x: float, y: float, words: str, size: float, colour: str, st: Style,
              anchor: str = "start", bold: bool = False, cls: str = "label") -> str:
    """Text with a white outline so it stays readable over lines."""
    weight = ' font-weight="bold"' if bold else ""
    return (f'<text class="{cls}" x="{num(x)}" y="{num(y)}" font-size="{num(size)}"{weight} '
            f'text-anchor="{anchor}" fill="{colour}" stroke="#ffffff" '
            f'stroke-width="{num(st.px(3.5))}" paint-order="stroke" stroke-linejoin="round">'
            f"{text(words)}</text>")


def split_run(run: list[Point], head: float, tail: float
              ) -> tuple[list[Point], list[Point], list[Point]]:
    """A polyline cut into its first `head` and last `tail` of arc length and the part
    between (each end part empty when its length is 0)."""
    cum = [0.0]
    for a, b in zip(run, run[1:]):
        cum.append(cum[-1] + math.hypot(b[0] - a[0], b[1] - a[1]))
    total = cum[-1]
    head, tail = max(0.0, min(head, total)), max(0.0, min(tail, total))
    tail = min(tail, total - head)

    def at(s: float) -> Point:
        for i in range(1, len(run)):
            if cum[i] >= s:
                span = cum[i] - cum[i - 1]
                w = (s - cum[i - 1]) / span if span > 0 else 0.0
                a, b = run[i - 1], run[i]
                return (a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]))
        return run[-1]

    def part(lo: float, hi: float) -> list[Point]:
        return [at(lo)] + [p for p, c in zip(run, cum) if lo < c < hi] + [at(hi)]

    first = part(0.0, head) if head > 0 else []
    last = part(total - tail, total) if tail > 0 else []
    return first, part(head, total - tail), last


def stroke_lines(pts: list[Point | None], st: Style, width_scale: float = 1.0,
                 colour: str = STROKE, cls: str = "stroke",
                 dashed_ends: tuple[float, float] = (0.0, 0.0)) -> list[str]:
    """A stroke: a polyline with a dot at its start and an arrowhead at its end, so its
    direction is visible. `dashed_ends`: the arc length (px) of its start and its end drawn
    dashed (a body line's stroke continued past its drawn ends, report stroke.line_ends)."""
    valid = [p for p in pts if p is not None]
    lw = st.px(3.0) * width_scale
    out = [f'<g class="{cls}" stroke="{colour}" fill="none">']
    all_runs = runs(pts)
    for i, run in enumerate(all_runs):
        if len(run) < 2:
            continue
        head = dashed_ends[0] if i == 0 else 0.0
        tail = dashed_ends[1] if i == len(all_runs) - 1 else 0.0
        if head > 0 or tail > 0:
            first, run, last = split_run(run, head, tail)
            for piece in (first, last):
                if piece:
                    out.append(f'<polyline class="continued" points="{pts_attr(piece)}" '
                               f'stroke-width="{num(lw)}" stroke-dasharray='
                               f'"{num(st.px(4.0))} {num(st.px(3.0))}"/>')
        out.append(f'<polyline points="{pts_attr(run)}" stroke-width="{num(lw)}" '
                   f'stroke-linecap="round" stroke-linejoin="round"/>')
    if valid:
        sx, sy = valid[0]
        out.append(f'<circle class="start" cx="{num(sx)}" cy="{num(sy)}" '
                   f'r="{num(st.px(5.5))}" fill="{colour}" stroke="#ffffff" '
                   f'stroke-width="{num(st.px(1.2))}"/>')
    if len(valid) >= 2:
        tip = valid[-1]
        base = next((p for p in reversed(valid[:-1])
                     if math.hypot(p[0] - tip[0], p[1] - tip[1]) > 1e-6), None)
        if base is not None:
            dx, dy = tip[0] - base[0], tip[1] - base[1]
            norm = math.hypot(dx, dy)
            ux, uy = dx / norm, dy / norm
            size = st.px(13.0)
            bx, by = tip[0] - ux * size, tip[1] - uy * size
            left = (bx - uy * size * 0.5, by + ux * size * 0.5)
            right = (bx + uy * size * 0.5, by - ux * size * 0.5)
            out.append(f'<polygon class="arrow" points="{pts_attr([tip, left, right])}" '
                       f'fill="{colour}" stroke="none"/>')
    out.append("</g>")
    return out


# --------------------------------------------------------------------------------------------
# axes


def nice_step(span: float, count: int) -> float:
    """A 1/2/2.5/5 x 10^k step giving about `count` intervals over `span`."""
    raw = span / max(count, 1)
    if raw <= 0 or not math.isfinite(raw):
        return 1.0
    mag = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * mag >= raw * (1 - 1e-9):
            return m * mag
    return 10.0 * mag


def tick_text(value: float, step: float) -> str:
    """A tick label with just the decimals its step needs (0.0025 steps print 4), so ticks
    of a small range never all read the same."""
    decimals = 0
    while decimals < 8 and abs(step * 10 ** decimals - round(step * 10 ** decimals)) > 1e-6:
        decimals += 1
    return num(value, decimals)


def fit_box(boxes: Iterable[Box | None], pad: float, min_side: float) -> Box | None:
    """The union of boxes, padded by `pad` of its longer side, at least `min_side` wide and
    high (centred)."""
    real = [b for b in boxes if b is not None]
    if not real:
        return None
    x0 = min(b[0] for b in real)
    y0 = min(b[1] for b in real)
    x1 = max(b[0] + b[2] for b in real)
    y1 = max(b[1] + b[3] for b in real)
    p = pad * max(x1 - x0, y1 - y0)
    w, h = max(x1 - x0 + 2 * p, min_side), max(y1 - y0 + 2 * p, min_side)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return cx - w / 2, cy - h / 2, w, h


def bounds_of(pts: Iterable[Point | None]) -> Box | None:
    """The bounding box of the valid points, or None."""
    real = [p for p in pts if p is not None]
    if not real:
        return None
    xs = [p[0] for p in real]
    ys = [p[1] for p in real]
    return min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)
