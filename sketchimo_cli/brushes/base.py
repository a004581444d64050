"""What a brush is (paper Sec. 6-7): which target vertices it brushes, its range rule, the
goals it gives the solve, its report figures and its picture layer.

The line brush asks for the stroke (eased in at the range's ends); re-timing, linearize and
smoothing brushes move the joint path's points in its sketch space (Eq. 23, Eq. 25) and ask
for those, projected (`PathBrush`). The solver meets every goal through the same E_S + E_D
terms. A brush is one module with one `Brush` subclass, listed in `brushes/__init__.py`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..motion.speed import joint_speed
from ..solve.result import OPTIONAL, BrushFigures
from .mask import brushed_mask

if TYPE_CHECKING:
    from ..report.edit_picture import EditPicture
    from ..sketch.plan import EditPlan
    from ..spec.model import BrushSpec

PATH_BRUSH_LEVEL = 6  # B-spline level of path brushes (a knot per frame)


@dataclass
class BrushGoals:
    """Per target vertex: the pixel goal and the depth goal (shown space)."""

    px: np.ndarray
    depth: np.ndarray
    points: np.ndarray | None = None   # the brushed path in the sketch space (non-line brushes)
    warnings: list[str] = field(default_factory=list)   # what the brush could not do as asked


@dataclass(kw_only=True)
class BrushParameters(BrushFigures):
    """The brush of an edit that did not run it (a twist): its kind and radius."""

    radius_px: float


@dataclass(kw_only=True)
class PathFigures(BrushFigures):
    """What a path brush did to the chosen path (report_v1.schema.json `path_brush`)."""

    weight: float | None = field(default=None, metadata=OPTIONAL)
    radius_px: float
    brushed_frames: list[int]
    speed_before: list[float]
    speed_after: list[float]
    mean_brushed_step_before: float
    mean_brushed_step_after: float
    max_distance_from_path: float


class Brush:
    """One brush kind, looked up by the spec's name (`brushes.brush(name)`)."""

    name: str = ""
    figures_type: type[BrushFigures] = BrushParameters
    """The dataclass `figures` returns (its fields: the brush's block of the report schema)."""
    paths_only: bool = True
    """Only joint and average paths can be brushed (no lines)."""
    speed_range: bool = False
    """Range rule: without an explicit range, grow it by joint speed (Eq. 24) instead of the
    view-dependent rule (Eq. 9-10)."""
    goals_in_3d: bool = True
    """Goals are 3D points: depth is weighted like screen position (else w_D keeps depth)."""
    damped_fit: bool = False
    """Fit the displacement map with the curvature penalty that damps a hand's jaggies."""

    def brushed(self, target_px: np.ndarray, stroke_px: np.ndarray,
                spec: BrushSpec) -> np.ndarray | None:
        """Which target vertices the stroke brushes (None: the whole target follows it)."""
        return brushed_mask(target_px, stroke_px, spec.radius_px)

    def stretches(self, spec: BrushSpec) -> bool:
        """Whether the brush changes the clip's length (solved by solve.stretch)."""
        return False

    def level(self, spec: BrushSpec) -> int:
        """The finest displacement-map level the solve goes to."""
        return PATH_BRUSH_LEVEL

    def goals(self, plan: EditPlan, fps: float) -> BrushGoals:
        """Where each chosen-target vertex should be shown after the edit."""
        raise NotImplementedError

    def residual_goal(self, plan: EditPlan, goals: BrushGoals) -> np.ndarray:
        """The pixels the edit's residual is measured against (n x 2)."""
        return goals.px

    def figures(self, plan: EditPlan, goals: BrushGoals, after_points: np.ndarray,
                frame_time: float) -> BrushFigures:
        """What the brush did: the edit's `brush` block of the report."""
        return self.spec_figures(plan.edit.brush)

    def spec_figures(self, spec: BrushSpec) -> BrushFigures:
        """The `brush` block of an edit that did not run the brush (a twist): its spec."""
        return BrushParameters(kind=spec.kind, radius_px=spec.radius_px)

    def picture_layer(self, picture: EditPicture) -> list[str]:
        """Extra SVG elements the brush draws (its figures: `picture.edit.brush`); none here."""
        return []


class PathBrush(Brush):
    """A brush that moves the brushed part of a joint path in its sketch space."""

    figures_type: type[BrushFigures] = PathFigures

    def moved_points(self, points: np.ndarray, brushed: np.ndarray,
                     spec: BrushSpec) -> np.ndarray:
        """The path's points (n x 3, sketch space) after the brush."""
        raise NotImplementedError

    def goals(self, plan: EditPlan, fps: float) -> BrushGoals:
        moved = self.moved_points(plan.target.points, plan.brushed, plan.edit.brush)
        px, depth = plan.camera.project(moved)
        return BrushGoals(px, depth, moved)

    def figures(self, plan: EditPlan, goals: BrushGoals, after_points: np.ndarray,
                frame_time: float) -> BrushFigures:
        return path_figures(plan, after_points, frame_time, self.figures_type)


def path_figures(plan: EditPlan, after_points: np.ndarray, frame_time: float,
                 figures_type: type[PathFigures] = PathFigures, **extra: Any) -> PathFigures:
    """Per-frame speeds before/after and the brushed steps of a path brush's edit, as
    `figures_type` (a `PathFigures` class) with the brush's own `extra` fields."""
    before = plan.target.points
    mask = plan.brushed
    speed_before = joint_speed(before, frame_time)
    speed_after = joint_speed(after_points, frame_time)
    seg = mask[:-1] & mask[1:]
    steps_before = np.linalg.norm(np.diff(before, axis=0), axis=1)
    steps_after = np.linalg.norm(np.diff(after_points, axis=0), axis=1)
    return figures_type(
        kind=plan.edit.brush.kind,
        weight=plan.edit.brush.weight,
        radius_px=plan.edit.brush.radius_px,
        brushed_frames=[int(f) for f in plan.target.frames[mask]],
        speed_before=speed_before.tolist(),
        speed_after=speed_after.tolist(),
        mean_brushed_step_before=float(steps_before[seg].mean()) if seg.any() else 0.0,
        mean_brushed_step_after=float(steps_after[seg].mean()) if seg.any() else 0.0,
        max_distance_from_path=float(_distance_to_polyline(after_points, before).max()),
        **extra)


def _distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Each point's distance to the nearest segment of a polyline."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    rel = points[:, None, :] - a[None]
    t = np.clip(np.einsum("pij,ij->pi", rel, ab) / denom, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)
