"""Small line plots over frames (page pixels): the per-frame stroke residual, the joint
displacement and, for timing brushes, the speed before and after with the brushed frames
shaded. Axis ticks are nice numbers with the decimals their step needs; text is 12 px or
more and labels are spaced so they do not collide."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .svg import (
    BRUSHED,
    MONO_ADVANCE,
    TEXT,
    attr,
    finite,
    nice_step,
    num,
    pts_attr,
    text,
    tick_text,
)

PLOT_W = 480.0
PLOT_H = 210.0
FONT = 12.5


@dataclass
class Series:
    """One plotted line: values per frame (None where missing)."""

    name: str
    frames: list[float | None]
    values: list[float | None]
    colour: str
    dashed: bool = False

    def pairs(self) -> list[tuple[float, float]]:
        return [(f, v) for f, v in zip(self.frames, self.values)
                if f is not None and v is not None]


@dataclass
class Plot:
    """A plot: its title, y label, series, frames to shade and the t_c line."""

    title: str
    y_label: str
    series: list[Series]
    t_c: int | None = None
    shaded: list[int] = field(default_factory=list)
    shade_label: str = ""
    x_range: tuple[float, float] | None = None


def plot_svg(plot: Plot, x0: float, y0: float, width: float = PLOT_W,
             height: float = PLOT_H) -> list[str]:
    """The plot's SVG lines in a `width` x `height` block at (x0, y0)."""
    cls = attr(plot.title.split(" (")[0].replace(" ", "-"))
    out = [f'<g class="plot {cls}" font-size="{num(FONT)}">',
           f'<text class="plot-title" x="{num(x0)}" y="{num(y0 + FONT)}" font-weight="bold" '
           f'fill="{TEXT}">{text(plot.title)}</text>']
    pairs = [p for s in plot.series for p in s.pairs()]
    if not pairs:
        out.append(f'<text x="{num(x0)}" y="{num(y0 + 3 * FONT)}" fill="{TEXT}">'
                   "no per-frame figures</text></g>")
        return out
    keys_h = 1.5 * FONT * len(plot.series)
    left, right = x0 + 5.2 * FONT, x0 + width - FONT
    top, bottom = y0 + 2.0 * FONT + keys_h, y0 + height - 2.6 * FONT
    xs = [f for f, _ in pairs]
    x_lo, x_hi = plot.x_range if plot.x_range else (min(xs), max(xs))
    if x_hi - x_lo < 1e-9:
        x_lo, x_hi = x_lo - 0.5, x_hi + 0.5
    v_lo = min(0.0, min(v for _, v in pairs))
    v_hi = max(v for _, v in pairs)
    step = nice_step(max(v_hi - v_lo, 1e-9), 4)
    hi = v_lo + step * max(1, math.ceil((v_hi - v_lo) / step - 1e-9))

    def px(f: float) -> float:
        return left + (f - x_lo) / (x_hi - x_lo) * (right - left)

    def py(v: float) -> float:
        return bottom - (v - v_lo) / (hi - v_lo) * (bottom - top)

    out.append(f'<rect class="plot-area" x="{num(left)}" y="{num(top)}" '
               f'width="{num(right - left)}" height="{num(bottom - top)}" fill="#fbfbfb" '
               f'stroke="#9a9a9a"/>')
    if plot.shaded:
        out.append(f'<g class="shaded" fill="{BRUSHED}" fill-opacity="0.28">')
        half = 0.5 * (right - left) / max(x_hi - x_lo, 1.0)
        for a, b in _spans(sorted(set(plot.shaded))):
            xa, xb = max(left, px(a) - half), min(right, px(b) + half)
            out.append(f'<rect x="{num(xa)}" y="{num(top)}" width="{num(xb - xa)}" '
                       f'height="{num(bottom - top)}"/>')
        out.append("</g>")
    # x ticks: integers, spaced at least 4 label widths apart
    label_w = (len(str(int(x_hi))) + 1) * MONO_ADVANCE * FONT
    count = max(2, int((right - left) / (2.5 * label_w)))
    xstep = max(1.0, math.ceil(nice_step(x_hi - x_lo, count)))
    k = math.ceil(x_lo / xstep - 1e-9)
    while k * xstep <= x_hi + 1e-9:
        f = k * xstep
        out.append(f'<line x1="{num(px(f))}" y1="{num(bottom)}" x2="{num(px(f))}" '
                   f'y2="{num(bottom + 4)}" stroke="#555555"/>')
        out.append(f'<text x="{num(px(f))}" y="{num(bottom + 1.3 * FONT)}" '
                   f'text-anchor="middle" fill="{TEXT}">{tick_text(f, xstep)}</text>')
        k += 1
    out.append(f'<text class="axis-label" x="{num(right)}" y="{num(bottom + 2.4 * FONT)}" '
               f'text-anchor="end" fill="{TEXT}">frame</text>')
    for i in range(round((hi - v_lo) / step) + 1):
        v = v_lo + i * step
        out.append(f'<line x1="{num(left - 4)}" y1="{num(py(v))}" x2="{num(left)}" '
                   f'y2="{num(py(v))}" stroke="#555555"/>')
        out.append(f'<text class="y-tick" x="{num(left - 6)}" y="{num(py(v) + 0.35 * FONT)}" '
                   f'text-anchor="end" fill="{TEXT}">{tick_text(v, step)}</text>')
    ly = (top + bottom) / 2
    lx = x0 + 0.9 * FONT
    out.append(f'<text class="axis-label" x="{num(lx)}" y="{num(ly)}" text-anchor="middle" '
               f'transform="rotate(-90 {num(lx)} {num(ly)})" fill="{TEXT}">'
               f"{text(plot.y_label)}</text>")
    if plot.t_c is not None and x_lo <= plot.t_c <= x_hi:
        out.append(f'<line class="tc" x1="{num(px(plot.t_c))}" y1="{num(top)}" '
                   f'x2="{num(px(plot.t_c))}" y2="{num(bottom)}" stroke="#444444" '
                   f'stroke-dasharray="5,4"/>')
        anchor = "end" if px(plot.t_c) > (left + right) / 2 else "start"
        dx = -4 if anchor == "end" else 4
        out.append(f'<text class="tc-label" x="{num(px(plot.t_c) + dx)}" '
                   f'y="{num(top + 1.1 * FONT)}" text-anchor="{anchor}" fill="#444444">'
                   f"t_c = {plot.t_c}</text>")
    for row, s in enumerate(plot.series):
        out += _series(s, px, py, x0, y0 + 2.0 * FONT + (row + 0.8) * 1.5 * FONT)
    if plot.shade_label:
        out.append(f'<text x="{num(right)}" y="{num(y0 + FONT)}" text-anchor="end" '
                   f'fill="#9a6000">{text(plot.shade_label)}</text>')
    out.append("</g>")
    return out


def _series(s: Series, px, py, key_x: float, key_y: float) -> list[str]:
    """The line with a dot per frame, and a key row naming it with its min and max."""
    pairs = s.pairs()
    if not pairs:
        return []
    dash = ' stroke-dasharray="6,4"' if s.dashed else ""
    pts = [(px(f), py(v)) for f, v in pairs]
    out = [f'<g class="series" data-series="{attr(s.name)}">']
    if len(pts) >= 2:
        out.append(f'<polyline points="{pts_attr(pts)}" fill="none" stroke="{s.colour}" '
                   f'stroke-width="2" stroke-linejoin="round"{dash}/>')
    out += [f'<circle cx="{num(x)}" cy="{num(y)}" r="2.2" fill="{s.colour}"/>' for x, y in pts]
    i_max = max(range(len(pairs)), key=lambda i: pairs[i][1])
    i_min = min(range(len(pairs)), key=lambda i: pairs[i][1])
    out.append(f'<line x1="{num(key_x)}" y1="{num(key_y - 4)}" x2="{num(key_x + 24)}" '
               f'y2="{num(key_y - 4)}" stroke="{s.colour}" stroke-width="2.5"{dash}/>')
    lo, hi = pairs[i_min], pairs[i_max]
    out.append(f'<text class="annotation" x="{num(key_x + 30)}" y="{num(key_y)}" '
               f'fill="{s.colour}">{text(s.name)}: min {_short(lo[1])} @ {num(lo[0], 0)}, '
               f"max {_short(hi[1])} @ {num(hi[0], 0)}</text>")
    out.append("</g>")
    return out


def _short(value: float) -> str:
    """A value with three significant digits (0.000123 stays readable)."""
    v = finite(value)
    if v is None:
        return "-"
    if v == 0 or abs(v) >= 100:
        return num(v, 0 if abs(v) >= 100 else 2)
    decimals = max(2, 2 - math.floor(math.log10(abs(v))))
    return num(v, min(decimals, 8))


def _spans(frames: list[int]) -> list[tuple[int, int]]:
    out: list[tuple[int, int]] = []
    for f in frames:
        if out and f == out[-1][1] + 1:
            out[-1] = (out[-1][0], f)
        else:
            out.append((f, f))
    return out
