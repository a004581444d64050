"""Legends and label placement for the report's pictures."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

from .svg import MONO, MONO_ADVANCE, PAGE, SANS_ADVANCE, TEXT, Box, Style, clip_text, num, text


@dataclass
class LegendLine:
    """One legend row: text, and optionally a swatch in a colour (dashed for relational)."""

    text: str
    swatch: str | None = None
    bold: bool = False
    dashed: bool = False
    colour: str = TEXT
    dot: bool = False


def legend_rows(lines: list[LegendLine], x0: float, y0: float, width: float,
                st: Style = PAGE) -> tuple[list[str], float]:
    """A legend block at (x0, y0) at most `width` wide: rows wrapped to fit, a swatch per
    row. Returns its lines and its height."""
    font = st.small
    swatch_w = 2.4 * font
    max_chars = max(12, int((width - swatch_w) / (MONO_ADVANCE * font)))
    rows: list[LegendLine] = []
    for ln in lines:  # long rows wrap onto indented continuation rows without a swatch
        pieces = textwrap.wrap(ln.text, max_chars, subsequent_indent="  ",
                               break_on_hyphens=False) or [""]
        for k, piece in enumerate(pieces[:4]):
            rows.append(LegendLine(clip_text(piece, max_chars), ln.swatch if k == 0 else None,
                                   ln.bold, ln.dashed, ln.colour, ln.dot and k == 0))
    line_h = 1.4 * font
    out = [f'<g class="legend" font-family="{MONO}" font-size="{num(font)}">']
    for i, ln in enumerate(rows):
        base = y0 + font + i * line_h
        sy = base - 0.33 * font
        if ln.swatch:
            dash = (f' stroke-dasharray="{num(0.35 * font)},{num(0.25 * font)}"'
                    if ln.dashed else "")
            out.append(f'<line x1="{num(x0)}" y1="{num(sy)}" '
                       f'x2="{num(x0 + swatch_w * 0.75)}" y2="{num(sy)}" '
                       f'stroke="{ln.swatch}" stroke-width="{num(0.3 * font)}" '
                       f'stroke-linecap="round"{dash}/>')
            if ln.dot:
                out.append(f'<circle cx="{num(x0 + swatch_w * 0.375)}" cy="{num(sy)}" '
                           f'r="{num(0.3 * font)}" fill="{ln.swatch}"/>')
        weight = ' font-weight="bold"' if ln.bold else ""
        out.append(f'<text x="{num(x0 + swatch_w)}" y="{num(base)}" '
                   f'fill="{ln.colour}"{weight}>{text(ln.text)}</text>')
    out.append("</g>")
    return out, line_h * len(rows)


class LabelPlacer:
    """Places short labels next to anchor points without overlapping each other: each label
    tries eight spots around its anchor, then rings further out, and takes the first free
    one (or is dropped)."""

    def __init__(self, st: Style):
        self.st = st
        self.taken: list[Box] = []

    def place(self, x: float, y: float, words: str, size: float,
              gap: float | None = None) -> tuple[float, float, str] | None:
        """The text position and anchor of a free spot near (x, y), or None."""
        w = len(words) * SANS_ADVANCE * size
        h = size
        gap = self.st.px(6.0) if gap is None else gap
        spots = []
        for k in (1.0, 2.5, 4.5):  # rings of spots, further out when the near ones are taken
            g = gap * k
            spots += [(x + g, y - g, "start"), (x + g, y + g + h, "start"),
                      (x - g, y - g, "end"), (x - g, y + g + h, "end"),
                      (x, y - g - gap, "middle"), (x, y + g + gap + h, "middle"),
                      (x + g + 1.5 * gap, y + h / 2, "start"),
                      (x - g - 1.5 * gap, y + h / 2, "end")]
        for tx, ty, anchor in spots:
            left = tx - (w if anchor == "end" else w / 2 if anchor == "middle" else 0.0)
            box = (left, ty - h, w, h * 1.15)
            if not any(_overlap(box, other) for other in self.taken):
                self.taken.append(box)
                return tx, ty, anchor
        return None


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]
