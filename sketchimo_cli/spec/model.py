"""The stroke spec as typed objects: cameras, edits (selection, space, target, range, brush,
stroke) and settings. Built by spec.schema.load_spec from a validated YAML file."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from .camera import Camera

SPEC_VERSION = 1


@dataclass(frozen=True)
class Selection:
    """What the user picked: `chain` (two end joints), `single` (one joint),
    `average` or `relational` (a joint set)."""

    kind: str
    joints: tuple[str, ...]


@dataclass(frozen=True)
class SpaceSpec:
    """Sketch space: local frame joint (None = global) and dynamic warp factor alpha (0 = none)."""

    local: str | None = None
    dynamic: float = 0.0


@dataclass(frozen=True)
class TargetSpec:
    """`auto`, `body_line`, `joint_path` (with its joint), `average_path` or `relational_line`."""

    kind: str = "auto"
    joint: str | None = None


@dataclass(frozen=True)
class BrushSpec:
    """`line` (level = finest B-spline level h), `retime` (weight; keep_length False lets
    the range's length change: a time stretch), `linearize`, `smooth`, `exaggerate` (weight,
    sigma_s)."""

    kind: str = "line"
    level: int = 3
    weight: float = 1.0
    radius_px: float = 25.0
    keep_length: bool = True
    sigma_s: float = 0.25     # exaggerate: width of the low-pass Gaussian, seconds
    options: tuple[tuple[str, object], ...] = field(default=(), compare=False)
    """Every option as the spec gives it (sorted): a new brush reads its own with `option`
    (the schema has checked them), with no field added here."""

    def option(self, name: str, default=None):
        """The brush option `name` as given in the spec, else `default`."""
        return dict(self.options).get(name, default)


@dataclass(frozen=True)
class PinSpec:
    """A joint held during the solve: at its input world position (and, with `orientation`,
    its input world rotation) over `frames` (None = the edit's range, or the whole clip for a
    spec-wide pin), or at the world point `at`. `weight` scales the pin against w_C."""

    joint: str
    frames: tuple[int, int] | None = None
    at: tuple[float, float, float] | None = None
    orientation: bool = False
    weight: float = 10.0
    path: str = ""


@dataclass(frozen=True)
class TwistSpec:
    """Turn `joint` about its bone axis: by `degrees`, or (None) by the angle the edit's
    stroke sweeps around the limb; `radius` is the limb's radius as a share of its bone."""

    joint: str
    degrees: float | None = None
    radius: float = 0.15


@dataclass
class Settings:
    """Solver weights and editing-range parameters (see stroke_specs/README.md)."""

    w_pose: float = 0.01
    w_sketch: float = 100.0
    w_depth: float = 0.1
    w_constraint: float = 1.0
    w_root: float = 1.0
    eta_px: float = 400.0
    frames_per_height: float = 15.0
    max_frames: int = 120
    speed_threshold: float = 0.5
    profile: str | None = None
    contact_joints: list[str] | None = None
    stroke_smooth_px: float = 4.0       # settings.stroke.smooth_px (0 = no smoothing)
    stroke_hooks: bool = True           # settings.stroke.hooks (drop end hooks)
    stroke_line_length: str = "reconcile"  # settings.stroke.line_length (body lines)
    correspondence: str = "timing"      # settings.stroke.correspondence
    contact_params: dict = field(default_factory=dict)  # settings.contacts overrides
    unselected: str = "keep_world"      # settings.unselected: keep_world or follow


@dataclass
class EditSpec:
    """One edit, in spec order; `path` is its YAML path (edits[i]) for messages."""

    index: int
    camera: str
    frame: int
    select: Selection
    space: SpaceSpec
    target: TargetSpec
    frame_range: tuple[int, int] | None
    brush: BrushSpec
    stroke: np.ndarray | None
    path: str = ""
    line: int | None = None
    pins: tuple[PinSpec, ...] = ()
    twist: TwistSpec | None = None
    correspondence: str | None = None   # None: the settings' choice


@dataclass
class Spec:
    """A whole spec file; `lines` maps YAML paths like `edits[2].stroke[0]` to line numbers."""

    version: int
    cameras: dict[str, Camera]
    edits: list[EditSpec]
    settings: Settings
    source: str = "<spec>"
    lines: dict[str, int] = field(default_factory=dict)
    pins: tuple[PinSpec, ...] = ()

    @property
    def folder(self) -> str | None:
        """The folder of the spec file (relative paths inside it start there), or None for
        a spec read from stdin or text."""
        if self.source == "-" or self.source.startswith("<"):
            return None
        return os.path.dirname(self.source)

    @property
    def profile(self) -> str | None:
        """`settings.profile` as a built-in name or a path to read (`profile_reference`)."""
        if not self.settings.profile:
            return None
        from ..motion.profiles import profile_reference

        return profile_reference(self.settings.profile, self.folder)

    def line_of(self, path: str) -> int | None:
        """The line of a YAML path, or of its nearest enclosing path that has one."""
        while path:
            if path in self.lines:
                return self.lines[path]
            cut = max(path.rfind("."), path.rfind("["))
            path = path[:cut] if cut > 0 else ""
        return None
