"""The line brush (paper Sec. 6): the chosen target moves onto the stroke."""

from __future__ import annotations

from dataclasses import dataclass

from ..solve.displacement import EASE_MAX_S, ease_in_out
from ..solve.result import BrushFigures
from .base import Brush, BrushGoals


@dataclass(kw_only=True)
class LineFigures(BrushFigures):
    """A line brush's report block (`line_brush`): its finest B-spline level."""

    level: int


class LineBrush(Brush):
    """`line`: every target vertex goes to its stroke point, eased in at the range's ends;
    `level` is the finest B-spline level h of the displacement map."""

    name = "line"
    figures_type = LineFigures
    paths_only = False
    goals_in_3d = False
    damped_fit = True

    def brushed(self, target_px, stroke_px, spec):
        return None

    def level(self, spec):
        return spec.level

    def goals(self, plan, fps):
        target = plan.target
        first, last = plan.frame_range
        if plan.target_kind.static or last - first < 2:
            # a line at t_c, or a frame edited directly (no displacement map): as drawn
            return BrushGoals(plan.stroke_targets, target.depths)
        ease = ease_in_out(target.frames, first, last, longest=EASE_MAX_S * fps)[:, None]
        return BrushGoals(target.px + ease * (plan.stroke_targets - target.px), target.depths)

    def residual_goal(self, plan, goals):
        return plan.stroke_targets

    def spec_figures(self, spec):
        return LineFigures(kind="line", level=spec.level)
