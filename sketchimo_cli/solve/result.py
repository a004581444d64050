"""What solving one edit returns: the edited motion, its typed figures (`EditFigures`, one
class per concept), its warnings and where the time went. The figures' field names are the
report's keys (report_v1.schema.json's `edit` entries); `report.report` turns them into JSON
once. A field marked OPTIONAL is left out of the JSON while it is None."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..motion.motion import Motion

OPTIONAL = {"optional": True}   # left out of the report while None
NOT_JSON = {"json": False}      # not a key of the edit's entry (the report places it)


@dataclass
class EditTimings:
    """Seconds spent compiling the solver's kernels, in IK and in fitting the maps."""

    compile_s: float = 0.0
    ik_s: float = 0.0
    fit_s: float = 0.0
    kernel: str | None = None   # compiled, or interpreted while compiling in the background

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


@dataclass
class MeanMax:
    """A mean and a largest value (pixels)."""

    mean: float
    max: float


@dataclass
class FixedVertices:
    """A line's joints the edit cannot move (its top joint and what hangs rigidly from it)
    and their largest distance from their stroke points (pixels): not gated."""

    joints: list[str]
    max: float


@dataclass
class Residuals:
    """Pixel distances of the target's vertices to the stroke or the brush's goals: `before`
    and `after` over the vertices the edit can move, `fixed` the others (lines only)."""

    before: MeanMax
    after: MeanMax
    per_vertex_after: list[float]
    fixed: FixedVertices | None = field(default=None, metadata=OPTIONAL)


@dataclass
class EasedEnds:
    """Distances to the stroke of the vertices in the eased range ends (pixels)."""

    vertices: int
    max: float
    mean: float


@dataclass
class TimingShift:
    """How far a path's frames moved along it: the largest change of a frame's normalised
    place along the path (fraction of its length), over the frames asked for in full and
    apart over the eased range ends (sketch.matching.timing_shift)."""

    full: float
    eased_ends: float


@dataclass
class ShapeMatch:
    """How well the edited path's shape matches the conditioned stroke (line brush, px)."""

    hausdorff: float
    mean: float
    frames: list[int]        # [first, last] of the frames compared
    eased_ends: EasedEnds
    timing: TimingShift | None = field(default=None, metadata=OPTIONAL)  # paths only
    coverage: float | None = field(default=None, metadata=OPTIONAL)    # paths only


@dataclass
class HookLengths:
    """Length dropped from the stroke's start and end as a hook (pixels)."""

    start: float
    end: float


@dataclass
class LineEnds:
    """A body line's stroke ends (as drawn) read continued (> 0) or trimmed (< 0) to what
    the line can show on screen: pixels, and of the line's on-screen length."""

    start_px: float
    end_px: float
    start_of_line: float
    end_of_line: float


@dataclass
class StrokeFigures:
    """The stroke as drawn and as conditioned, and how vertices were matched along it."""

    raw_px: list
    conditioned_px: list
    smooth_sigma_px: float
    jitter_px: float
    hook_removed_px: HookLengths
    correspondence: str
    line_ends: LineEnds | None = field(default=None, metadata=OPTIONAL)

    @classmethod
    def of(cls, conditioned, correspondence: str,
           line_ends: tuple[float, float] | None = None, line_px: float | None = None
           ) -> StrokeFigures:
        """From a `sketch.conditioning.Conditioned` stroke and the plan's method (and a body
        line's ends read, with the line's on-screen length: EditPlan.line_ends)."""
        ends = None
        if line_ends is not None and line_px:
            ends = LineEnds(line_ends[0], line_ends[1], line_ends[0] / line_px,
                            line_ends[1] / line_px)
        return cls(conditioned.raw.tolist(), conditioned.points.tolist(), conditioned.sigma_px,
                   conditioned.jitter_px, HookLengths(*conditioned.hooks_px), correspondence,
                   ends)


@dataclass
class DepthChange:
    """How far the target's depth moved: largest, and of the skeleton height."""

    max: float
    of_height: float
    mean_of_height: float | None = field(default=None, metadata=OPTIONAL)


@dataclass
class OfHeight:
    """A largest distance (file units) and its share of the skeleton height."""

    max: float
    of_height: float


@dataclass
class ContactRun:
    """A contact's joint and frames (inclusive)."""

    joint: str
    first: int
    last: int


CONTACT_STAY_TOL = 0.01
"""A contact stayed when its joint moved at most this share of the skeleton height from its
input position over its run (1 %: 1.8 cm on a 1.8 m figure, the solve's END_SLIP; a held
contact nothing pulls moves 0.1 % or less, a toe held by its foot's own turn under a body
line's drawn end up to about 0.6 %)."""


@dataclass
class ContactFigure:
    """A contact overlapping the range: whether the edit held it (constrained it), how far
    its joint drifted, and whether it stayed (drift within CONTACT_STAY_TOL of the height)."""

    joint: str
    first: int
    last: int
    held: bool
    drift: float
    drift_of_height: float
    stayed: bool = field(init=False)

    def __post_init__(self) -> None:
        self.stayed = bool(self.drift_of_height <= CONTACT_STAY_TOL)


@dataclass
class LimitFigures:
    """Frames where the edit pushed a limited joint past its limits, and the worst excess."""

    count: int
    max_excess_deg: float


@dataclass
class PerFrame:
    """Per frame of the range: the residual (paths) and the largest joint displacement."""

    frames: list[int]
    residual_px: list[float]
    displacement: list[float]


@dataclass
class SolverFigures:
    """How the solve went: status, success, iterations, levels, each level's path."""

    status: str
    success: bool
    iterations: int
    levels: int
    paths: list | None = field(default=None, metadata=OPTIONAL)
    stroke_refinement_levels: int | None = field(default=None, metadata=OPTIONAL)
    stroke_refined_frames: list | None = field(default=None, metadata=OPTIONAL)
    stroke_slides: int | None = field(default=None, metadata=OPTIONAL)


@dataclass
class TargetFigure:
    """A target or candidate kind and its joints (by name)."""

    kind: str
    joints: list[str]


@dataclass
class CandidateFigure:
    """A candidate target and its matching cost (Eq. 11)."""

    kind: str
    joints: list[str]
    cost: float


@dataclass
class PinError:
    """A pin's largest slip (file units, of height) and the frame where it is largest."""

    max: float
    of_height: float
    worst_frame: int


@dataclass(kw_only=True)
class PinFigure:
    """A pin of the edit and how well it held over its frames."""

    joint: str
    frames: list[int]
    at: list[float] | None
    orientation: bool
    weight: float
    error: PinError
    orientation_error_deg: float | None = field(default=None, metadata=OPTIONAL)
    met: bool
    px: list[float] | None = field(default=None, metadata=OPTIONAL)


@dataclass
class TwistFigures:
    """A twist edit: requested and measured angles, bone direction change, outside moves."""

    joint: str
    requested_deg: float
    from_stroke: bool
    measured_deg: float
    limited_frames: int
    bone_direction_change_deg: float
    outside_displacement: OfHeight
    px: list


@dataclass
class StretchFigures:
    """A time stretch: the clip's and the range's frames before and after, and the maps."""

    frames_before: int
    frames_after: int
    range_before: list[int]
    range_after: list[int]
    shift: int
    old_to_new: list[float]
    new_to_old: list[float]


@dataclass(kw_only=True)
class BrushFigures:
    """A brush's report block: its kind first; each brush module declares its subclass."""

    kind: str


@dataclass(kw_only=True)
class EditFigures:
    """One solved edit's figures (without the header the run report adds: edit, frame,
    camera, space, status, gate), in the report's key order. `brush` is the brush's own
    block (`Brush.figures`; None: the edit ran no brush, a twist) and `stretch` a time
    stretch's; the report merges both into the edit's brush entry."""

    target: TargetFigure
    candidates: list[CandidateFigure]
    chosen: int
    range: list[int]
    residual_px: Residuals
    shape_px: ShapeMatch | None = field(default=None, metadata=OPTIONAL)
    stroke: StrokeFigures | None = field(default=None, metadata=OPTIONAL)
    depth_change: DepthChange
    max_joint_displacement: OfHeight
    moving_joints: list[str]
    translated_joint: str | None
    held_contacts: list[ContactRun]
    contacts: list[ContactFigure] | None = field(default=None, metadata=OPTIONAL)
    contact_drift: OfHeight
    limit_violations: LimitFigures
    edited_px: list
    per_frame: PerFrame
    twist: TwistFigures | None = field(default=None, metadata=OPTIONAL)
    pins: list[PinFigure] | None = field(default=None, metadata=OPTIONAL)
    solver: SolverFigures
    brush: BrushFigures | None = field(default=None, metadata=NOT_JSON)
    stretch: StretchFigures | None = field(default=None, metadata=NOT_JSON)


@dataclass
class EditResult:
    """One solved edit: the edited motion, its figures, its warnings and timings."""

    motion: Motion
    figures: EditFigures
    warnings: list[str] = field(default_factory=list)
    timings: EditTimings = field(default_factory=EditTimings)
    fk: tuple[np.ndarray, np.ndarray] | None = None   # world FK of the edited motion
