"""Marks an edit's picture carries for what goes beyond the paper (issue 15): each pin as a
diamond where it holds its joint, labelled with its error, and a twist as the angle it turned
the bone by, drawn as an arc about the bone's middle."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from .svg import HELD, STROKE, Style, as_list, attr, finite, halo_text, num

if TYPE_CHECKING:
    from ..solve.result import PinFigure, TwistFigures

TWIST = "#8c2d9c"


def _point(raw: object) -> tuple[float, float] | None:
    values = as_list(raw)
    if len(values) != 2:
        return None
    x, y = finite(values[0]), finite(values[1])
    return (x, y) if x is not None and y is not None else None


def _label(x: float, y: float, r: float, words: str, colour: str, st: Style,
           placer=None) -> list[str]:
    """A mark's label beside its circle of radius r: where the placer finds room (none when
    it finds none), else to the upper right."""
    spot = placer.place(x, y, words, st.small, r + st.px(3)) if placer else \
        (x + r + st.px(3), y - r, "start")
    return [] if spot is None else [halo_text(spot[0], spot[1], words, st.small, colour, st,
                                              spot[2])]


def pin_marks(pins: list[PinFigure] | None, st: Style, placer=None) -> list[str]:
    """A diamond per pin at its projected point: green when met, red when missed, with its
    largest slip as a share of the skeleton height."""
    out: list[str] = []
    for pin in pins or []:
        p = _point(pin.px)
        if p is None:
            continue
        colour = HELD if pin.met else STROKE
        r = st.px(7.0)
        x, y = p
        diamond = f"{num(x)},{num(y - r)} {num(x + r)},{num(y)} {num(x)},{num(y + r)} " \
                  f"{num(x - r)},{num(y)}"
        err = finite(pin.error.of_height)
        words = f"pin {pin.joint}: " + (f"{100 * err:.3f}% of height" if err is not None else "?")
        out.append(f'<g class="pin" data-joint="{attr(pin.joint)}">')
        out.append(f'<polygon points="{diamond}" fill="none" stroke="#ffffff" '
                   f'stroke-width="{num(st.px(5))}"/>')
        out.append(f'<polygon points="{diamond}" fill="none" stroke="{colour}" '
                   f'stroke-width="{num(st.px(2.2))}"/>')
        out += _label(x, y, r, words, colour, st, placer)
        out.append("</g>")
    return out


def twist_mark(twist: TwistFigures | None, st: Style, placer=None) -> list[str]:
    """The twist's measured angle as an arc about the bone's middle (sweeping the angle from
    the bone's normal in the image) and a label."""
    if twist is None:
        return []
    ends = [_point(p) for p in twist.px]
    angle = finite(twist.measured_deg)
    if len(ends) != 2 or None in ends or angle is None:
        return []
    (x0, y0), (x1, y1) = ends  # type: ignore[misc]
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    length = math.hypot(x1 - x0, y1 - y0)
    r = st.px(16.0)
    base = math.atan2(y1 - y0, x1 - x0) + math.pi / 2 if length > 1e-9 else 0.0
    sweep = math.radians(max(-359.0, min(359.0, angle)))
    steps = max(2, int(abs(math.degrees(sweep)) / 5) + 1)
    turns = [base + sweep * k / steps for k in range(steps + 1)]
    arc = [(cx + r * math.cos(a), cy + r * math.sin(a)) for a in turns]
    pts = " ".join(f"{num(x)},{num(y)}" for x, y in arc)
    words = f"twist {twist.joint}: {angle:.1f}°"
    out = [f'<g class="twist" data-joint="{attr(twist.joint)}">',
           f'<line x1="{num(x0)}" y1="{num(y0)}" x2="{num(x1)}" y2="{num(y1)}" '
           f'stroke="{TWIST}" stroke-width="{num(st.px(2))}" stroke-dasharray="{num(st.px(4))}"/>',
           f'<polyline points="{pts}" fill="none" stroke="{TWIST}" '
           f'stroke-width="{num(st.px(2.5))}" stroke-linecap="round"/>',
           f'<circle cx="{num(arc[-1][0])}" cy="{num(arc[-1][1])}" r="{num(st.px(3))}" '
           f'fill="{TWIST}"/>']
    out += _label(cx, cy, r, words, TWIST, st, placer)
    out.append("</g>")
    return out
