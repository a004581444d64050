"""Linearize brush (paper Sec. 7.2): the brushed frames of a joint path at constant speed."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..motion.frames import true_runs
from ..sketch.matching import arc_parameters, sample_at
from .base import PathBrush, PathFigures
from .mask import check_mask, check_points


def linearize_parameters(points: np.ndarray, brushed: np.ndarray) -> np.ndarray:
    """Arc-length parameters with the frames of each brushed run evenly spread in arc length.

    The "linearize" brush (Sec. 7.2): within each maximal run of brushed vertices the run's
    first and last parameters stay as they are and the interior vertices are spaced evenly
    between them (constant speed over the run); every other parameter is unchanged, so the
    rest of the range keeps its timing exactly and nothing outside the run moves.
    """
    pts = check_points(points)
    mask = check_mask(brushed, len(pts))
    params = arc_parameters(pts)
    for first, last in true_runs(mask):
        if last - first >= 2:
            params[first:last + 1] = np.linspace(params[first], params[last], last - first + 1)
    return params


@dataclass(kw_only=True)
class LinearizeFigures(PathFigures):
    """A linearize brush's report block (`linearize_brush`): a path brush's, without weight."""


class LinearizeBrush(PathBrush):
    """`linearize`: each brushed run spread evenly in arc length; it has no weight."""

    name = "linearize"
    speed_range = True
    figures_type = LinearizeFigures

    def moved_points(self, points, brushed, spec):
        return sample_at(points, linearize_parameters(points, brushed))

    def figures(self, plan, goals, after_points, frame_time):
        return replace(super().figures(plan, goals, after_points, frame_time), weight=None)
